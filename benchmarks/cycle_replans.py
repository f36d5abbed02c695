"""The guidance cycle's replans by their start (a benchmark, not a test): how
many iterations and how long a replan takes warm-started from the plan in force, against the
first replan after a fault (the onboard warm-start table, or the cold start where the table cannot
serve: an estimated eta outside its range, a coast or stage-2 state) or without one (the nominal
ascent), per flight phase of the state it starts from. A replan that fails keeps the plan in
force, so a flight whose first fault replan fails asks again from the cold start.

    .venv/bin/python benchmarks/cycle_replans.py [--n 20] [--seed 1] [--faults random|none]
        [--json benchmarks/results/cycle_replans.json]

Flight i is the Monte Carlo's flight i of the seed (``studies.montecarlo.flight_draws``: the same
dispersion, fault and noise), flown closed loop by the ROS-free loop with measured latency, one
replanner for all flights, as one Monte Carlo worker flies them. Run on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import dispersion_settings
from mav_replan_ros.core.flight.replanner import Replanner, faulted
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from mav_replan_ros.runtime.threads import pin_threads
from mav_replan_ros.studies.montecarlo import flight_draws


class Recording(Replanner):
    """The onboard replanner, keeping (start, phase, iterations, latency, verified) of each plan."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.log: list[dict] = []

    def plan(self, fault, previous=None, **kwargs):
        t0 = time.perf_counter()
        p = super().plan(fault, previous, **kwargs)
        used = p.extra.get("warm_start", {}).get("used", False)
        if previous is not None:
            start = "plan in force"
        elif not faulted(fault):
            start = "nominal ascent"
        else:  # the first replan on a fault: the table, or the cold start where it cannot serve
            start = "warm-start table" if used else "cold start"
        self.log.append(
            {
                "start": start,
                "phase": fault.phase,
                "iterations": int(p.iterations),
                "latency_ms": 1e3 * (time.perf_counter() - t0),
                "verified": bool(p.verified),
            }
        )
        return p


def table(log: list[dict]) -> list[dict]:
    groups = defaultdict(list)
    for r in log:
        groups[(r["start"], r["phase"])].append(r)
    rows = []
    for (start, phase), rs in sorted(groups.items()):
        it, lat = np.array([r["iterations"] for r in rs]), np.array([r["latency_ms"] for r in rs])
        rows.append(
            {
                "start": start,
                "phase": phase,
                "replans": len(rs),
                "iterations_median": float(np.median(it)),
                "iterations_mean": float(it.mean()),
                "latency_p50_ms": float(np.median(lat)),
                "latency_p99_ms": float(np.percentile(lat, 99)),
                "verified": float(np.mean([r["verified"] for r in rs])),
            }
        )
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--faults", choices=("random", "none"), default="random")
    ap.add_argument("--json", default="benchmarks/results/cycle_replans.json")
    a = ap.parse_args()
    pin_threads()
    cfg = load_config()
    settings = dispersion_settings(cfg, "default")
    rp = Recording(cfg, warm_start=make_warm_start(ONBOARD_WARM_START))
    rp.warm_up()  # the flights' first look-aheads; not a flight's replans
    rp.log.clear()
    t0 = time.perf_counter()
    for i in range(a.n):
        disp, fault, noise_seed = flight_draws(cfg, [a.seed, i], a.faults, settings)
        run_scenario(cfg, Scenario(fault=fault, dispersion=disp, guidance="closed", seed=noise_seed), rp)
        print(f"flight {i + 1}/{a.n}: {len(rp.log)} replans so far", file=sys.stderr, end="\r")
    rows = table(rp.log)
    print(f"\n{'start':>16} {'phase':>7} {'replans':>7} {'it med/mean':>12} {'latency p50/p99 ms':>19} {'verified':>8}")
    for r in rows:
        print(
            f"{r['start']:>16} {r['phase']:>7} {r['replans']:>7} {r['iterations_median']:>5.1f} / "
            f"{r['iterations_mean']:<5.1f} "
            f"{r['latency_p50_ms']:>8.1f} / {r['latency_p99_ms']:<8.1f} {100 * r['verified']:>7.1f}%"
        )
    out = {
        "command": f"benchmarks/cycle_replans.py --n {a.n} --seed {a.seed} --faults {a.faults}",
        "wall_s": time.perf_counter() - t0,
        "rows": rows,
    }
    Path(a.json).write_text(json.dumps(out, indent=1))
    print(f"{a.n} flights in {out['wall_s']:.0f} s; {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
