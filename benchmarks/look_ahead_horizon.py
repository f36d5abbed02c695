"""Why a slower flight computer loses orbits (a benchmark, not a test): the flights whose outcome
differs between a K = 1 and a K Monte Carlo run, flown again with this computer's compute and K's
look-ahead, so that the two causes a slower computer brings are flown apart.

    .venv/bin/python benchmarks/look_ahead_horizon.py K1_RUN_DIR K_RUN_DIR [--config DIR] [--workers 2]
        [--out DIR] [--json benchmarks/results/look_ahead_horizon.json]

Both run folders are ``mav-replan montecarlo --ceiling`` runs of the same seed and faults
(``DIR/closed-random-default`` and ``DIR/closed-random-default-k30``); ``--config`` is the
configuration they were flown with (default: the repository's). A slower computer (1) plans
further ahead (the look-ahead is margin x K x the expected compute, :mod:`..core.flight.latency`)
and (2) puts each plan in force K x its compute later. The variants, each flying the changed
flights once:

- ``k1``: K = 1 as configured; ``k``: K as configured;
- ``k1_ahead``: K = 1 with both look-ahead margins (periodic and fault) x K: K's look-ahead, this
  computer's delays;
- ``k1_ahead_periodic`` and ``k1_ahead_fault``: one of the two margins x K.

Each flight is judged against the K = 1 run's ceiling (achieved type, D for a decided orbit
missed). A flight's outcome moves from run to run with the replans' timings, so the K = 1 and K
rows are the reference for what the others move. Each variant's flights are kept in ``--out``
(per variant and configuration) once flown: a rerun flies only the variants not yet there.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

from variant_flights import achieved, kept_flights  # benchmarks/, on the path as the script's folder

from mav_replan_ros.core.config.params import Config, default_config_dir, load_config
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import dispersion_settings
from mav_replan_ros.core.flight.replanner import Replanner
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from mav_replan_ros.runtime.threads import pin_threads
from mav_replan_ros.studies.dataset import config_hash
from mav_replan_ros.studies.montecarlo import flight_draws, flight_record, read_rows

# variant: (compute scale is the run's K, periodic margin x K, fault margin x K)
VARIANTS = {
    "k1": (False, False, False),
    "k": (True, False, False),
    "k1_ahead": (False, True, True),
    "k1_ahead_periodic": (False, True, False),
    "k1_ahead_fault": (False, False, True),
}


def with_margins(cfg: Config, k: float, periodic: bool, fault: bool) -> Config:
    """The configuration with the periodic and/or the fault look-ahead margin multiplied by k."""
    la = cfg.guidance.look_ahead
    la = replace(
        la,
        margin_periodic=la.margin_periodic * (k if periodic else 1.0),
        margin_fault=la.margin_fault * (k if fault else 1.0),
    )
    return replace(cfg, guidance=replace(cfg.guidance, look_ahead=la))


def fly(job: tuple[str, str, float, str, int, list[int]]) -> list[dict]:
    """Worker: fly the flights ``indices`` of (``faults``, ``seed``) as ``variant`` for the run's K."""
    config_dir, variant, k, faults, seed, indices = job
    scaled, periodic, fault = VARIANTS[variant]
    pin_threads()
    cfg = with_margins(load_config(config_dir), k, periodic, fault)
    settings = dispersion_settings(cfg, "default")
    rp = Replanner(cfg, warm_start=make_warm_start(ONBOARD_WARM_START))
    out = []
    for i in indices:
        disp, flt, noise_seed = flight_draws(cfg, [seed, i], faults, settings)
        scale = k if scaled else 1.0
        sc = Scenario(fault=flt, dispersion=disp, guidance="closed", seed=noise_seed, compute_scale=scale)
        out.append(flight_record(cfg, int(i), run_scenario(cfg, sc, rp)))
    return out


def changed(base: dict[int, dict], other: dict[int, dict]) -> tuple[list[int], list[int]]:
    """(the flights that attain the base run's ceiling in the base run and not in the other, the
    reverse)."""
    common = sorted(i for i in base.keys() & other.keys() if base[i]["ceiling_type"])

    def attains(f: dict, i: int) -> bool:
        return achieved(f) == base[i]["ceiling_type"]

    lost = [i for i in common if attains(base[i], i) and not attains(other[i], i)]
    gained = [i for i in common if not attains(base[i], i) and attains(other[i], i)]
    return lost, gained


def summary(base: dict[int, dict], flights: list[dict], lost: list[int], gained: list[int]) -> dict:
    """A variant's flights judged against the base run's ceilings, on the lost and gained sets."""
    by = {f["index"]: f for f in flights}

    def attained(ids: list[int]) -> int:
        return sum(achieved(by[i]) == base[i]["ceiling_type"] for i in ids if i in by)

    return {
        "attained_of_lost": attained(lost),
        "attained_of_gained": attained(gained),
        "attained": attained(lost) + attained(gained),
        "flights": len(flights),
        "late_plans": sum(int(f.get("late", 0)) for f in flights),
    }


def _read(run: Path) -> tuple[dict, dict[int, dict]]:
    manifest = json.loads((run / "manifest.json").read_text())
    return manifest, {f["index"]: f for f in (json.loads(r["flight"]) for r in read_rows(run))}


def _commit() -> str:
    try:
        git = ["git", "rev-parse", "--short", "HEAD"]
        return subprocess.run(git, check=False, capture_output=True, text=True).stdout.strip()
    except OSError:
        return ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("k1_run", type=Path, help="the K = 1 --ceiling run's folder")
    ap.add_argument("k_run", type=Path, help="the K run's folder (same seed and faults)")
    ap.add_argument("--config", help="the configuration folder the runs were flown with")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("/tmp/mav_results/look_ahead_horizon"))
    ap.add_argument("--json", type=Path, help="write the summaries here")
    a = ap.parse_args(argv)
    if a.workers < 1:
        ap.error(f"--workers must be at least 1, got {a.workers}")
    config_dir = Path(a.config) if a.config else default_config_dir()
    try:
        cfg = load_config(config_dir)
        (m1, base), (mk, other) = _read(a.k1_run), _read(a.k_run)
        k, seed, faults = float(mk.get("compute_scale", 1.0)), int(m1["seed"]), str(m1["faults"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError, InputError) as exc:
        print(f"look_ahead_horizon: error: {exc}", file=sys.stderr)
        return 2
    same = all(m1.get(key) == mk.get(key) for key in ("seed", "faults", "guidance", "dispersions_hash"))
    closed = m1.get("guidance") == "closed" and m1.get("dispersions_hash") is None
    if not (m1.get("ceiling") and same and closed and float(m1.get("compute_scale", 1.0)) == 1.0 and k > 1.0):
        want = "a closed-loop K = 1 --ceiling run and a K > 1 run of its seed and faults, default dispersions"
        print(f"look_ahead_horizon: error: want {want}", file=sys.stderr)
        return 2
    digest = config_hash(config_dir)
    if digest not in (m1.get("config_hash"), mk.get("config_hash")):
        print(f"look_ahead_horizon: note: {config_dir} is neither run's configuration (--config)", file=sys.stderr)
    lost, gained = changed(base, other)
    ids = sorted(lost + gained)
    a.out.mkdir(parents=True, exist_ok=True)
    result = {
        "command": " ".join(["benchmarks/look_ahead_horizon.py", *(argv if argv is not None else sys.argv[1:])]),
        "commit": _commit(),
        "k": k,
        "runs": [str(a.k1_run), str(a.k_run)],
        "look_ahead": asdict(cfg.guidance.look_ahead),
        "lost": lost,
        "gained": gained,
        "variants": {},
    }
    for variant in a.variants:
        path = a.out / f"k{k:g}-{variant}-{digest}.json"
        n = 3 * a.workers
        jobs = [(str(config_dir), variant, k, faults, seed, ids[j::n]) for j in range(n)]
        flights = kept_flights(path, variant, ids, fly, jobs, a.workers)
        result["variants"][variant] = summary(base, flights, lost, gained)
        print(variant, json.dumps(result["variants"][variant]), flush=True)
    if a.json:
        a.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
