"""What knowledge of the vehicle is worth to the closed loop (a benchmark, not a test): the flights of
a ``mav-replan montecarlo --ceiling`` run that did not attain their ceiling, flown again with the
guidance told more and more of what the ceiling is told.

    .venv/bin/python benchmarks/knowledge_oracle.py RUN_DIR [--variants engine1 loads engine2 no_reserve]
        [--workers 2] [--out DIR] [--json benchmarks/results/knowledge_oracle.json]

RUN_DIR is a run's folder (``DIR/closed-random-default``). The variants are cumulative:

- ``engine1``: stage 1's thrust and Isp as the flight's engine has them;
- ``loads``: and the lift-off mass error and both propellant loads;
- ``engine2``: and stage 2's thrust and Isp;
- ``no_reserve``: and no propellant reserve (``reserve_sigma`` and ``keep_a_reserve_sigma`` 0).

"Told" means vehicle.yaml's numbers replaced by the flight's in the configuration the flight is
flown with (guidance, detector and the truth simulator alike) and the flight's dispersion of them
set to none, so the truth vehicle is the same one. The fault, the atmosphere and the navigation
and IMU errors stay unknown, as in flight. Each flight is judged against the run's ceiling; a
flight's orbit changes from run to run by the replans' timings too (a rerun of the same guidance
moves a few), so small counts are within that spread. Each variant's flights are kept in
``--out`` as they finish: a rerun flies only the variants not yet there.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from dataclasses import replace
from pathlib import Path

from variant_flights import achieved, kept_flights  # benchmarks/, on the path as the script's folder

from mav_replan_ros.core.config.params import Config, default_config_dir, load_config
from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import Dispersion, dispersion_settings
from mav_replan_ros.core.flight.replanner import Replanner
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from mav_replan_ros.runtime.threads import pin_threads
from mav_replan_ros.studies.montecarlo import flight_draws, flight_record, read_rows

VARIANTS = ("engine1", "loads", "engine2", "no_reserve")


def told(cfg: Config, disp: Dispersion, variant: str) -> tuple[Config, Dispersion]:
    """(the configuration told the flight's draws up to ``variant``, the dispersion left to fly)."""
    upto = VARIANTS.index(variant)
    v = cfg.vehicle
    s1, s2 = v.stage1, v.stage2
    s1 = replace(s1, thrust=disp.thrust(cfg, 1), isp=disp.isp(cfg, 1))
    thrust, isp = (1.0, disp.thrust_scale[1]), (1.0, disp.isp_scale[1])
    if upto >= 1:
        s1 = replace(s1, dry_mass=s1.dry_mass + disp.liftoff_mass_delta_kg, propellant=s1.propellant * disp.prop1_scale)
        s2 = replace(s2, propellant=s2.propellant * disp.prop2_scale)
        disp = replace(disp, liftoff_mass_delta_kg=0.0, prop1_scale=1.0, prop2_scale=1.0)
    if upto >= 2:
        s2 = replace(s2, thrust=disp.thrust(cfg, 2), isp=disp.isp(cfg, 2))
        thrust, isp = (1.0, 1.0), (1.0, 1.0)
    cfg = replace(cfg, vehicle=replace(v, stage1=s1, stage2=s2))
    if upto >= 3:
        g = cfg.guidance
        est = replace(g.estimate, reserve_sigma=0.0, keep_a_reserve_sigma=0.0)
        cfg = replace(cfg, guidance=replace(g, estimate=est))
    return cfg, replace(disp, thrust_scale=thrust, isp_scale=isp)


def fly(job: tuple[str, str, int, list[int]]) -> list[dict]:
    """Worker: fly the flights ``indices`` of (``faults``, ``seed``) told up to ``variant``."""
    variant, faults, seed, indices = job
    pin_threads()
    base = load_config(default_config_dir())
    settings = dispersion_settings(base, "default")
    warm = make_warm_start(ONBOARD_WARM_START)
    out = []
    for i in indices:
        disp, fault, noise_seed = flight_draws(base, [seed, i], faults, settings)
        cfg, disp = told(base, disp, variant)
        sc = Scenario(fault=fault, dispersion=disp, guidance="closed", seed=noise_seed)
        out.append(flight_record(cfg, int(i), run_scenario(cfg, sc, Replanner(cfg, warm_start=warm))))
    return out


def summary(base: dict[int, dict], flights: list[dict]) -> dict:
    """A variant's flights against the run's: ceiling attained, decided orbits reached, types, moves."""
    decided = [f for f in flights if f["orbit_type"] != "D"]
    moves = collections.Counter(
        f"{base[f['index']]['ceiling_type']}: {achieved(base[f['index']])} -> {achieved(f)}"
        for f in flights
        if achieved(f) != achieved(base[f["index"]])
    )
    return {
        "flights": len(flights),
        "ceiling_attained": sum(achieved(f) == base[f["index"]]["ceiling_type"] for f in flights),
        "decided_reached": [sum(f["reached"] for f in decided), len(decided)],
        "types": dict(sorted(collections.Counter(f["orbit_type"] for f in flights).items())),
        "moves": dict(moves.most_common()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a --ceiling run's folder")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("/tmp/mav_results/knowledge_oracle"))
    ap.add_argument("--json", type=Path, help="write the summaries here")
    a = ap.parse_args(argv)
    try:
        manifest = json.loads((a.run / "manifest.json").read_text())
        base = {f["index"]: f for f in (json.loads(r["flight"]) for r in read_rows(a.run))}
    except (OSError, ValueError, KeyError) as exc:
        print(f"knowledge_oracle: error: {a.run} is not a readable Monte Carlo run: {exc}", file=sys.stderr)
        return 2
    if not manifest.get("ceiling") or manifest.get("dispersions_hash") is not None:
        print(f"knowledge_oracle: error: {a.run} is not a --ceiling run with the default dispersions", file=sys.stderr)
        return 2
    missed = sorted(i for i, f in base.items() if f["ceiling_type"] and achieved(f) != f["ceiling_type"])
    a.out.mkdir(parents=True, exist_ok=True)
    result = {
        "command": " ".join(["benchmarks/knowledge_oracle.py", *(argv or sys.argv[1:])]),
        "run": str(a.run),
        "run_flights": len(base),
        "with_ceiling": sum(1 for f in base.values() if f["ceiling_type"]),
        "not_attained": len(missed),
        "variants": {},
    }
    for variant in a.variants:
        path = a.out / f"{manifest['faults']}-{variant}.json"
        n = 4 * a.workers
        jobs = [(variant, manifest["faults"], int(manifest["seed"]), missed[k::n]) for k in range(n)]
        result["variants"][variant] = summary(base, kept_flights(path, variant, missed, fly, jobs, a.workers))
        print(variant, json.dumps(result["variants"][variant]), flush=True)
    if a.json:
        a.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
