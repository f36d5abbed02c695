"""The resolution of the MCPI discretisation chosen by measurement (a benchmark, not a test):
cold SJTR on the same random faults at several node counts N (and Picard
tolerances), each plan verified by the package's independent re-integration.

    .venv/bin/python benchmarks/resolution_study.py --n 1000 --seed 2 --out benchmarks/out/resolution
        [--nodes 20 30 40 50 100] [--picard-tol 1e-10 [--picard-at N]] [--workers 2] [--time-budget-s 60]
        [--upto K] [--json benchmarks/results/resolution_study.json]

The faults are those of ``mav-replan evaluate --n N --seed S`` (``studies.sampling``). The
configuration (``--config``, default the package's ``config/``) is copied once, on the first run,
to OUT/configs/source/ and from there to OUT/configs/<variant>/ with only ``nodes`` (and
``picard.tol``) changed, so every variant solves with the same snapshot; ``time_budget_s`` is
raised to ``--time-budget-s`` (a wall-time cap that ends a solve on a loaded machine says nothing
about N; the iteration cap stays). Each variant is a resumable run of ``studies.dataset.run_sharded`` (Dask,
one single-threaded solver process per worker) in OUT/<variant>/; a rerun with the same
arguments computes only the missing shards.

A variant passes when, on every fault, the orbit type equals that of the reference (N = 100, the
configured Picard tolerance) and the plan is converged and verified (prediction and
re-integration agree within solver.yaml ``verification``) wherever the reference's is: a fault
that no N solves (a cold guess that does not propagate) says nothing about N. Also reported: the max / median
re-integration error (position, velocity, plane), the mean iterations and solve time, and the
predicted terminal state and final mass against the reference's.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from resolution_summary import render, summarise  # benchmarks/, on the path as the script's folder

from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.studies.dataset import read_dataset, run_sharded
from mav_replan_ros.studies.sampling import sample_faults

REFERENCE_NODES = 100
MAX_ATTEMPTS = 3


def resolution_shard(config_dir, indices, faults) -> list[dict]:
    """Cold replan + verification of faults [(t_fail, eta)] (runs in a Dask worker)."""
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.planning.reintegration import FlightStopped
    from mav_replan_ros.core.planning.replan import replan
    from mav_replan_ros.studies.workers import _solvers

    cfg, solver = _solvers(config_dir)  # one solver per process and configuration, BLAS pinned to 1 thread
    out = []
    for i, (t, e) in zip(indices, faults):
        # A wall-time bound (the solver's time_budget_s, the re-integration's budget) that ends a
        # solve on a loaded machine says nothing about N: such a fault is solved again (counted).
        for attempt in range(1, MAX_ATTEMPTS + 1):
            try:
                plan = replan(cfg, fault_from_nominal(cfg, float(t), float(e)), solver=solver)
            except FlightStopped as exc:
                if exc.status != "time_budget" or attempt == MAX_ATTEMPTS:
                    raise
                continue
            v = plan.verification
            if (
                not (plan.status == "time_budget" or (v is not None and "time budget" in v.reason))
                or attempt == MAX_ATTEMPTS
            ):
                break
        nan = float("nan")
        out.append(
            {
                "index": int(i),
                "t_fail_s": float(t),
                "eta": float(e),
                "attempts": attempt,
                "orbit_type": plan.orbit_type,
                "status": plan.status,
                "method": plan.method,
                "converged": bool(plan.converged),
                "verified": bool(plan.verified),
                "iterations": int(plan.iterations),
                "solve_s": float(plan.solve_time),
                "verify_s": float(v.time) if v is not None else nan,
                "pos_err_m": float(v.position_error) if v is not None else nan,
                "vel_err_mps": float(v.velocity_error) if v is not None else nan,
                "plane_err_deg": math.degrees(max(v.inclination_error, v.raan_error)) if v is not None else nan,
                "verify_reason": v.reason if v is not None else "no trajectory",
                "final_mass_kg": float(plan.final_mass),
                "pred_rx_m": float(plan.final[0]),
                "pred_ry_m": float(plan.final[1]),
                "pred_rz_m": float(plan.final[2]),
                "pred_vx_mps": float(plan.final[3]),
                "pred_vy_mps": float(plan.final[4]),
                "pred_vz_mps": float(plan.final[5]),
                "max_u_norm_err": float(plan.extra.get("max_thrust_direction_norm_error", nan)),
            }
        )
    return out


def variant_name(nodes: int, picard_tol: float | None) -> str:
    return f"N{nodes}" + (f"-ptol{picard_tol:.0e}" if picard_tol is not None else "")


def make_config(src: Path, dst: Path, nodes: int, picard_tol: float | None, time_budget_s: float | None) -> Path:
    """A copy of every file of ``src`` with ``nodes`` (and ``picard.tol``, ``time_budget_s``) replaced; checked by
    loading."""
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    p = dst / "solver.yaml"
    text, k = re.subn(r"(?m)^nodes:\s*\d+", f"nodes: {nodes}", p.read_text())
    if k != 1:
        raise SystemExit(f"{p}: no unique 'nodes:' line")
    if picard_tol is not None:
        text, k = re.subn(r"(?m)^(picard:\s*\n\s+tol:\s*)\S+", rf"\g<1>{picard_tol:.1e}", text)
        if k != 1:
            raise SystemExit(f"{p}: no 'picard: tol:' entry")
    if time_budget_s is not None:
        text, k = re.subn(r"(?m)^time_budget_s:\s*\S+", f"time_budget_s: {time_budget_s:g}", text)
        if k != 1:
            raise SystemExit(f"{p}: no 'time_budget_s:' line")
    p.write_text(text)
    cfg = load_config(dst)
    assert cfg.solver.nodes == nodes, (cfg.solver.nodes, nodes)
    if picard_tol is not None:
        assert cfg.solver.picard_tol == picard_tol, (cfg.solver.picard_tol, picard_tol)
    return dst


def load(out: Path) -> dict[str, np.ndarray]:
    t = read_dataset(out).to_pydict()
    order = np.argsort(t["index"])
    return {k: np.asarray(v)[order] for k, v in t.items()}


def _code_version() -> dict:
    """The commit of the code that ran and whether the tree had uncommitted changes (None outside git)."""
    import subprocess

    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = bool(
            subprocess.run(
                ["git", "status", "--porcelain", "--untracked-files=no"],
                cwd=ROOT,
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
        )
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "uncommitted_changes": None}
    return {"commit": head, "uncommitted_changes": dirty}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument(
        "--out", type=Path, required=True, help="scratch: configurations and Parquet shards per variant (resumable)"
    )
    ap.add_argument("--config", type=Path, default=None, help="configuration to copy (default: the package's config/)")
    ap.add_argument("--nodes", type=int, nargs="+", default=[20, 30, 40, 50, 100])
    ap.add_argument(
        "--picard-tol", type=float, nargs="*", default=[], help="also these picard.tol values at --picard-at"
    )
    ap.add_argument(
        "--picard-at",
        type=int,
        default=None,
        help="N for the Picard-tolerance variants (default: the smallest passing N)",
    )
    ap.add_argument(
        "--time-budget-s",
        type=float,
        default=60.0,
        help="solver.yaml time_budget_s in the copies (the wall-time cap ends solves on a loaded machine, which says "
        "nothing about N; the iteration cap stays); 0: keep the configured one",
    )
    ap.add_argument(
        "--upto",
        type=int,
        default=None,
        help="solve only faults [0, UPTO) of the n-fault draw (a multiple of --shard-size); a later run without it "
        "completes the rest",
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--shard-size", type=int, default=25)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "resolution_study.json")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.time_budget_s == 0:
        a.time_budget_s = None

    src = Path(a.config) if a.config else default_config_dir()
    nodes = sorted(set(a.nodes) | {REFERENCE_NODES})
    # one snapshot of the configuration for every variant, kept for reruns (a changed config/ needs another --out)
    snapshot = a.out / "configs" / "source"
    if not snapshot.exists():
        shutil.copytree(src, snapshot)
    else:
        print(f"using the configuration snapshot {snapshot} of the first run", file=sys.stderr)
    base = load_config(snapshot)
    faults = sample_faults(base, a.n, a.seed).tolist()
    upto = a.n if a.upto is None else a.upto
    if not (0 < upto <= a.n and (upto % a.shard_size == 0 or upto == a.n)):
        raise SystemExit("--upto must be in (0, n] and a multiple of --shard-size")
    load0 = os.getloadavg()

    def run(n_nodes: int, ptol: float | None) -> dict:
        name = variant_name(n_nodes, ptol)
        cdir = make_config(snapshot, a.out / "configs" / name, n_nodes, ptol, a.time_budget_s)
        t0 = time.perf_counter()
        # faults [0, upto) of the n-fault draw: the same shards as the full run, which a rerun without --upto completes
        stats = run_sharded(
            resolution_shard,
            {},
            upto,
            a.seed,
            a.out / name,
            a.workers,
            None,
            a.shard_size,
            cdir,
            not a.no_progress,
            f"{name}",
            manifest_extra={
                "n": a.n,
                "study": "resolution",
                "nodes": n_nodes,
                "picard_tol": ptol,
                "time_budget_s": a.time_budget_s,
            },
            inputs=faults[:upto],
        )
        print(
            f"{name}: {stats['solved']} solved, {stats['already_done']} shards already done, "
            f"{time.perf_counter() - t0:.0f} s",
            file=sys.stderr,
        )
        return load(a.out / name)

    data = {}
    for n_nodes in [REFERENCE_NODES] + [k for k in nodes if k != REFERENCE_NODES]:
        data[variant_name(n_nodes, None)] = run(n_nodes, None)
    ref = data[variant_name(REFERENCE_NODES, None)]
    tol = base.solver.verification
    summary = {
        name: summarise(d, ref, tol) | {"nodes": int(name[1:].split("-")[0]), "picard_tol": base.solver.picard_tol}
        for name, d in sorted(data.items(), key=lambda kv: int(kv[0][1:]))
    }
    passing = [s["nodes"] for s in summary.values() if s["passes"]]
    chosen = min(passing) if passing else None

    if a.picard_tol:
        at = a.picard_at or chosen
        if at is None:
            print("no N passes: Picard-tolerance variants skipped", file=sys.stderr)
        else:
            for ptol in a.picard_tol:
                name = variant_name(at, ptol)
                summary[name] = summarise(run(at, ptol), ref, tol) | {"nodes": at, "picard_tol": ptol}

    result = {
        "study": "resolution of the MCPI discretisation: cold SJTR, the same faults at each N",
        "command": "python benchmarks/resolution_study.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "faults": {
            "n": a.n,
            "seed": a.seed,
            "solved_upto": upto,
            "sampler": "studies.sampling.sample_faults (= mav-replan evaluate --n N --seed S)",
        },
        "reference": variant_name(REFERENCE_NODES, None),
        "configured": {
            "nodes": base.solver.nodes,
            "picard_tol": base.solver.picard_tol,
            "verification": {
                "method": getattr(tol, "method", "DOP853"),
                "rtol": tol.rtol,
                "position_tol_m": tol.position_tol,
                "velocity_tol_mps": tol.velocity_tol,
                "angle_tol_deg": math.degrees(tol.angle_tol),
            },
        },
        "study_overrides": {"time_budget_s": a.time_budget_s},
        "pass_rule": (
            "orbit type equal to the reference's on every fault, and converged and verified on every fault the "
            "reference is"
        ),
        "smallest_passing_nodes": chosen,
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_start_end": [round(load0[0], 2), round(os.getloadavg()[0], 2)],
            "python": platform.python_version(),
            "arch": platform.machine(),
            "workers": a.workers,
        },
        "date": time.strftime("%Y-%m-%d"),
        "code": _code_version(),
        "variants": summary,
    }
    a.json.parent.mkdir(parents=True, exist_ok=True)
    a.json.write_text(json.dumps(result, indent=1))
    print(render(summary))
    print(f"smallest passing N: {chosen}   ({a.json})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
