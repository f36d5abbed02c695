"""The neighbour warm start's learning curve (a benchmark, not a test).

    .venv/bin/python benchmarks/warmstart_learning_curve.py --data datasets/sjtr-6k-disp-seed1 \
        --sizes 1000,3000,6000 --n 300 --seed 2 --state-dispersion 300,3,0.5 --out /tmp/curve \
        [--shipped] [--workers 2] [--json benchmarks/results/warmstart_learning_curve.json]

For each size K, a neighbour table is trained (``mav-replan train``) on the dataset's first K
faults (its first K/shard-size shards) and ``mav-replan evaluate`` solves the same ``--n``
faults of ``--seed`` (a seed the dataset does not use), their states dispersed by
``--state-dispersion``, warm-started from it, besides one cold solve of each fault. ``--shipped``
adds the table in ``mav_replan_ros/data`` as a row. Everything lands under ``--out`` and resumes
(evaluate's shards, the trained tables); the rows print as they finish.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.planning.warmstart import DEFAULT_NEIGHBOURS
from mav_replan_ros.studies.dataset import shard_path
from mav_replan_ros.studies.evaluate import evaluate
from mav_replan_ros.studies.training import train


def subset(data: Path, size: int, out: Path) -> Path:
    """A directory of links to the dataset's first ``size`` faults' shards."""
    manifest = json.loads((data / "manifest.json").read_text())
    k = -(-size // int(manifest["shard_size"]))
    d = out / f"data-{size}"
    d.mkdir(parents=True, exist_ok=True)
    for i in range(k):
        src, dst = shard_path(data, i), shard_path(d, i)
        if not src.exists():
            raise SystemExit(f"{data} has no shard {i}: the dataset is smaller than {size}")
        if not dst.exists():
            os.symlink(src.resolve(), dst)
    return d


def row(name: str, s: dict) -> dict:
    return {
        "table": name,
        "faults": s["faults"],
        "median_iterations": s["median_iterations"],
        "mean_iterations": s["mean_iterations"],
        "latency_p50_ms": 1e3 * s["latency_p50_s"],
        "latency_p99_ms": 1e3 * s["latency_p99_s"],
        "converged": s["converged"],
        "verified": s["verified"],
        "warm_used": s["warm_used"],
        "types": s["types"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--sizes", default="1000,3000,6000")
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--state-dispersion", default="300,3,0.5")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--shipped", action="store_true", help="also evaluate the shipped table")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    sd = tuple(float(x) for x in a.state_dispersion.split(","))
    tables = [("shipped", DEFAULT_NEIGHBOURS)] if a.shipped else []
    for size in (int(s) for s in a.sizes.split(",")):
        nb = a.out / f"neighbours-{size}.npz"
        if not nb.exists():
            train(subset(a.data, size, a.out), a.out / f"network-{size}.npz", neighbours_out=nb, progress=False)
        tables.append((str(size), nb))
    _, cold = evaluate(a.n, a.seed, a.out / "eval-cold", variants=("cold",), workers=a.workers, state_dispersion=sd)
    rows = [row("cold", cold["cold"])]
    print(
        f"{'table':>8} {'median it':>9} {'mean it':>7} {'p50 ms':>7} {'p99 ms':>7} {'conv':>5} {'verif':>5} "
        f"{'warm':>5}  A/B/C/D"
    )
    for name, nb in [("cold", None)] + tables:
        if nb is not None:
            _, s = evaluate(
                a.n,
                a.seed,
                a.out / f"eval-{name}",
                variants=("neighbour",),
                neighbours=nb,
                workers=a.workers,
                state_dispersion=sd,
            )
            rows.append(row(name, s["neighbour"]))
        r = rows[-1]
        print(
            f"{r['table']:>8} {r['median_iterations']:>9.1f} {r['mean_iterations']:>7.2f} {r['latency_p50_ms']:>7.1f} "
            f"{r['latency_p99_ms']:>7.1f} {r['converged']:>5.3f} {r['verified']:>5.3f} {r['warm_used']:>5.2f}  "
            f"{'/'.join(str(r['types'][k]) for k in 'ABCD')}",
            flush=True,
        )
    if a.json:
        a.json.write_text(
            json.dumps(
                {
                    "command": " ".join(sys.argv),
                    "machine": f"{os.cpu_count()} CPUs, {platform.machine()}, Python {platform.python_version()}",
                    "data": str(a.data),
                    "state_dispersion": sd,
                    "rows": rows,
                },
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
