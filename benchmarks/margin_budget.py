"""The vehicle's propellant margin for the target orbit (A) against each truth-model dispersion.

For every dispersion of ``config/dispersions.yaml`` at -1 sigma and +1 sigma alone, the nominal
no-fault ascent is re-solved (SJTR from the pad, warm from the nominal and polished to its optimum, see
``core/planning/nominal.solve_nominal``) with the planner *told* the dispersed vehicle and
atmosphere: an omniscient guidance. Its final mass less the stage-2 floor is the most
propellant any guidance could have left at the target orbit. The table gives each dispersion's
cost in kg per sigma (the half difference of the two solves), their root sum of squares, and the
share of flights the margin covers under a normal model: an upper bound on how many no-fault
dispersed flights can reach A, whatever the guidance (navigation and IMU errors excluded: they
cost no propellant to an omniscient guidance).

    .venv/bin/python benchmarks/margin_budget.py [--isp-sigma S] [--json FILE]
    .venv/bin/python benchmarks/margin_budget.py --flights RUN.json [--json FILE]

``--isp-sigma`` replaces both stages' Isp sigma (a what-if; the default is the file's).

``--flights`` takes the output of ``mav-replan montecarlo --faults none --json`` and re-solves the
nominal once per flight with the planner told all of that flight's draws (``told_config``; the
density's altitude perturbation folded into its scale by the nominal's drag-loss weighting, where
its effect lies at 10-40 km): each flight's own margin, no normal model. A flight whose warm
re-solve is no verified A is re-solved from the six cold starts, and if that fails too, P4 (the
target orbit hard, the final mass maximised, no floor) says by how much it misses: its final mass
below the floor means A takes more propellant than the vehicle has, at P4's optimum (a local
one: like every SCP answer, not a proof). It counts the flights that can reach A (margin above
``MARGIN_EPS_KG``), cross-tabulates them with what the closed loop did, and gives the guidance's
loss (told margin less the propellant left at cut-off) on the flights that reached A; the told
re-solves converge to within about 0.01 kg, so that loss can come out a little negative.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.core.flight.dispersions import dispersion_at, dispersion_from_dict, told_config
from mav_replan_ros.core.planning.baseline import GeneralReplanner
from mav_replan_ros.core.planning.nominal import solve_nominal
from mav_replan_ros.core.planning.nominal_file import launch_state
from mav_replan_ros.core.planning.plan import result_to_plan
from mav_replan_ros.core.planning.previous_plan import guess_from_plan
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.studies.ceiling import drag_weights, told_for, told_solve


def dispersed(cfg, name: str, z: float):
    """``cfg`` told one dispersion ``name`` (a draw of ``dispersions.dispersion_at``) at ``z``
    sigma alone, the way the truth model flies it (``told_config``)."""
    return told_config(cfg, dispersion_at(cfg, {name: z}))


# A told re-solve's margin above this [kg] can reach A; at or below it (margins of ~1e-11 kg:
# the plan burns to the floor) it cannot, with nothing to spare.
MARGIN_EPS_KG = 1e-6


def p4_final_mass(told, base) -> float | None:
    """P4 for the told vehicle (the target orbit hard, the final mass maximised, no final-mass
    floor; warm from ``base``): its verified final mass [kg], below the floor when A takes more
    propellant than the vehicle has (at P4's optimum); None if it does not verify."""
    fs = launch_state(told)
    solver = GeneralReplanner(told).solvers["P4"]  # built as the baseline builds it
    plan = result_to_plan(told, solver.solve(fs, guess=guess_from_plan(base, PhaseSetup.build(told, fs), solver.ops)))
    return float(plan.verification.final[6]) if plan.verification is not None and plan.verification.ok else None


def flight_row(cfg, base, f: dict, hs: np.ndarray, w: np.ndarray) -> dict:
    """One no-fault flight record's told re-solve against what the closed loop flew."""
    floor = cfg.vehicle.final_mass_floor
    disp = dispersion_from_dict(f["dispersion"])
    told = told_for(cfg, disp, hs, w)
    p, start = told_solve(told, base)
    return {
        "index": f["index"],
        "margin_kg": p.final[6] - floor if start else None,
        "start": start,
        "told_type": p.orbit_type,
        "p4_final_kg": None if start else p4_final_mass(told, base),
        "nav_mass_bias_kg": disp.nav_mass_kg,
        "decisions": [d["orbit_type"] for d in f["decisions"]],
        "reached_a": f["orbit_type"] == "A" and f["reached"],
        "reached": f["reached"],
        "left_kg": f["final"]["m_kg"] - floor,
    }


def summarise_rows(cfg, rows: list[dict]) -> dict:
    """Counts over the rows of :func:`flight_row`: who can reach A, what the closed loop did."""
    floor = cfg.vehicle.final_mass_floor
    can = [r for r in rows if r["margin_kg"] is not None and r["margin_kg"] > MARGIN_EPS_KG]
    cannot = [r for r in rows if r not in can]
    missed = [r for r in can if not r["reached_a"]]
    loss = np.array([r["margin_kg"] - r["left_kg"] for r in can if r["reached_a"]])
    return {
        "flights": len(rows),
        "can_reach_a": len(can),
        "cannot": {
            "all": len(cannot),
            "at_the_floor": sum(r["margin_kg"] is not None for r in cannot),
            "p4_below_the_floor": sum(r["p4_final_kg"] is not None and r["p4_final_kg"] < floor for r in cannot),
            "unresolved": sum(
                r["margin_kg"] is None and (r["p4_final_kg"] is None or r["p4_final_kg"] >= floor) for r in cannot
            ),
        },
        "reached_a": sum(r["reached_a"] for r in rows),
        "reached_a_without_margin": sum(r["reached_a"] for r in cannot),
        "missed_a_with_margin": {
            "all": len(missed),
            "decided_b": sum("B" in r["decisions"] for r in missed),
            "navigation_mass_low": sum(r["nav_mass_bias_kg"] < 0 for r in missed),
        },
        "guidance_loss_kg": {
            "mean": float(loss.mean()),
            "p50": float(np.median(loss)),
            "p95": float(np.percentile(loss, 95)),
            "min": float(loss.min()),
        }
        if loss.size
        else None,
    }


def per_flight(cfg, base, flights: list[dict]) -> dict:
    """Each no-fault flight's omniscient margin (:func:`flight_row`) and their summary."""
    hs, w = drag_weights(cfg)
    rows = []
    for k, f in enumerate(flights):
        rows.append(flight_row(cfg, base, f, hs, w))
        if (k + 1) % 100 == 0:
            print(f"  {k + 1}/{len(flights)} flights", flush=True)
    return summarise_rows(cfg, rows) | {"rows": rows}


def print_per_flight(out: dict) -> None:
    """The summary of :func:`per_flight` in three lines."""
    n, can, got = out["flights"], out["can_reach_a"], out["reached_a"]
    miss, loss, no = out["missed_a_with_margin"], out["guidance_loss_kg"], out["cannot"]
    print(
        f"{can} of {n} flights ({100 * can / n:.1f} %) have the propellant for A (omniscient guidance); the closed "
        f"loop reached A on {got} ({100 * got / n:.1f} % of all, {100 * got / max(can, 1):.1f} % of those that could; "
        f"{out['reached_a_without_margin']} without a margin)"
    )
    print(
        f"cannot: {no['all']} ({no['at_the_floor']} only at the floor, {no['p4_below_the_floor']} with P4's final mass "
        f"below the floor, {no['unresolved']} unresolved)"
    )
    print(
        f"missed A with a margin: {miss['all']} ({miss['decided_b']} decided B; {miss['navigation_mass_low']} with the "
        "navigation mass below the truth)"
    )
    if loss:
        print(
            f"guidance loss on the flights that reached A: mean {loss['mean']:.3f} kg, median {loss['p50']:.3f}, p95 "
            f"{loss['p95']:.3f}, least {loss['min']:.3f}"
        )


DISPERSIONS = ("isp1", "isp2", "thrust1", "thrust2", "liftoff_mass", "prop1_load", "density_scale")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--isp-sigma", type=float, default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--flights", default=None, help="output of 'mav-replan montecarlo --faults none --json'")
    args = ap.parse_args()
    cfg = load_config(default_config_dir())
    if args.isp_sigma is not None:
        d = cfg.dispersions
        d = replace(
            d, stage1=replace(d.stage1, isp_sigma=args.isp_sigma), stage2=replace(d.stage2, isp_sigma=args.isp_sigma)
        )
        cfg = replace(cfg, dispersions=d)
    floor = cfg.vehicle.final_mass_floor
    base = solve_nominal(cfg)
    margin = base.final[6] - floor
    print(
        f"nominal: {base.orbit_type}, final mass {base.final[6]:.3f} kg, margin {margin:.3f} kg over the {floor:.1f} "
        "kg floor"
    )
    if args.flights:
        flights = [f for f in json.loads(Path(args.flights).read_text())["flights"] if f["fault"] is None]
        out = per_flight(cfg, base, flights) | {"source": Path(args.flights).name}
        print_per_flight(out)
        if args.json:
            Path(args.json).write_text(json.dumps(out, indent=1))
        return
    rows = []
    for name in DISPERSIONS:
        lo, hi = (solve_nominal(dispersed(cfg, name, z), start=base) for z in (-1.0, 1.0))
        per_sigma = 0.5 * abs(hi.final[6] - lo.final[6])
        rows.append(
            {
                "dispersion": name,
                "minus_kg": lo.final[6] - floor,
                "plus_kg": hi.final[6] - floor,
                "kg_per_sigma": per_sigma,
                "types": [lo.orbit_type, hi.orbit_type],
                "verified": [lo.verified, hi.verified],
            }
        )
        print(
            f"{name:14s} margin at -1 sigma {lo.final[6] - floor:+.3f} kg ({lo.orbit_type}), +1 sigma "
            f"{hi.final[6] - floor:+.3f} kg ({hi.orbit_type}): {per_sigma:.3f} kg/sigma"
        )
    rss = math.sqrt(sum(r["kg_per_sigma"] ** 2 for r in rows))
    covered = 0.5 * (1.0 + math.erf(margin / rss / math.sqrt(2.0)))
    print(
        f"all together (root sum of squares): {rss:.3f} kg 1 sigma; the {margin:.3f} kg margin is {margin / rss:.2f} "
        f"sigma: at most {100 * covered:.1f} % of no-fault dispersed flights can reach A"
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "margin_kg": margin,
                    "rows": rows,
                    "rss_kg": rss,
                    "a_reachable_bound_pct": 100 * covered,
                    "isp_sigma": [cfg.dispersions.stage1.isp_sigma, cfg.dispersions.stage2.isp_sigma],
                },
                f,
                indent=1,
            )


if __name__ == "__main__":
    main()
