"""The first guess of a replan on a new fault estimate (a benchmark, not a test): the plan in force
as planned against the plan in force stretched to the new mass flows
(:func:`mav_replan_ros.core.planning.previous_plan.guess_from_phases`).

    .venv/bin/python benchmarks/fault_replan_guess.py [--n 80] [--seed 1]
        [--json benchmarks/results/fault_replan_guess.json]

Flights 0..n-1 of the seed's faulted Monte Carlo (``studies.montecarlo.flight_draws``) are flown
closed loop by the ROS-free loop; every replan warm from the plan in force whose thrust fractions
differ from that plan's (a new fault estimate) is kept, and each is solved again from the same
state and plan, once with each guess. Per stage of the fault: SCP iterations (median, p90, max),
compute time, plans verified, and how often the two agree on the orbit type. Run on an otherwise
idle machine.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.core.flight import replanner as policy
from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import dispersion_settings
from mav_replan_ros.core.planning.previous_plan import guess_from_plan
from mav_replan_ros.core.planning.warmstart import ONBOARD_WARM_START, make_warm_start
from mav_replan_ros.runtime.threads import pin_threads
from mav_replan_ros.studies.montecarlo import flight_draws

GUESSES = {"as planned": False, "stretched": True}


class Capturing(policy.Replanner):
    """The onboard replanner, keeping (fault state, plan in force) of each fault replan."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.kept: list[tuple] = []

    def plan(self, fault, previous=None, **kwargs):
        if previous is not None and (fault.eta, fault.eta2) != (previous.fault.eta, previous.fault.eta2):
            self.kept.append((fault, previous))
        return super().plan(fault, previous, **kwargs)


def solve_each(cfg, kept: list[tuple]) -> list[dict]:
    """Each kept replan solved with each guess: its stage, then per guess the iterations, compute
    [ms], verified and orbit type."""
    rp = policy.Replanner(cfg)
    rows = []
    for fault, previous in kept:
        row = {"stage": 2 if fault.eta2 != previous.fault.eta2 else 1}
        for name, stretch in GUESSES.items():
            policy.guess_from_plan = functools.partial(guess_from_plan, stretch=stretch)
            t0 = time.perf_counter()
            p = rp.plan(fault, previous)
            row[name] = {
                "iterations": int(p.iterations),
                "ms": 1e3 * (time.perf_counter() - t0),
                "verified": bool(p.verified),
                "type": p.orbit_type,
            }
        rows.append(row)
    policy.guess_from_plan = guess_from_plan
    return rows


def table(rows: list[dict]) -> list[dict]:
    out = []
    for stage in (1, 2):
        sel = [r for r in rows if r["stage"] == stage]
        for name in GUESSES:
            if not sel:
                continue
            it = np.array([r[name]["iterations"] for r in sel])
            ms = np.array([r[name]["ms"] for r in sel])
            out.append(
                {
                    "stage": stage,
                    "guess": name,
                    "replans": len(sel),
                    "iterations_p50": float(np.median(it)),
                    "iterations_p90": float(np.percentile(it, 90)),
                    "iterations_max": int(it.max()),
                    "compute_p50_ms": float(np.median(ms)),
                    "compute_p90_ms": float(np.percentile(ms, 90)),
                    "verified": sum(r[name]["verified"] for r in sel),
                    "same_type": sum(r[name]["type"] == r["as planned"]["type"] for r in sel),
                }
            )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=80)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", default="benchmarks/results/fault_replan_guess.json")
    a = ap.parse_args()
    pin_threads()
    cfg = load_config()
    settings = dispersion_settings(cfg, "default")
    rp = Capturing(cfg, warm_start=make_warm_start(ONBOARD_WARM_START))
    t0 = time.perf_counter()
    for i in range(a.n):
        disp, fault, noise_seed = flight_draws(cfg, [a.seed, i], "random", settings)
        run_scenario(cfg, Scenario(fault=fault, dispersion=disp, guidance="closed", seed=noise_seed), rp)
        print(f"flight {i + 1}/{a.n}: {len(rp.kept)} fault replans kept", file=sys.stderr, end="\r")
    print(file=sys.stderr)
    rows = table(solve_each(cfg, rp.kept))
    print(f"{'stage':>5} {'guess':>10} {'replans':>7} {'it p50/p90/max':>15} {'ms p50/p90':>12} {'verified':>8}")
    for r in rows:
        print(
            f"{r['stage']:>5} {r['guess']:>10} {r['replans']:>7} {r['iterations_p50']:>5.1f} "
            f"{r['iterations_p90']:>4.1f} {r['iterations_max']:>4d} {r['compute_p50_ms']:>6.1f} "
            f"{r['compute_p90_ms']:>5.1f} {r['verified']:>8d}"
        )
    out = {
        "command": f"benchmarks/fault_replan_guess.py --n {a.n} --seed {a.seed}",
        "wall_s": time.perf_counter() - t0,
        "rows": rows,
    }
    Path(a.json).write_text(json.dumps(out, indent=1))
    print(f"{a.n} flights in {out['wall_s']:.0f} s; {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
