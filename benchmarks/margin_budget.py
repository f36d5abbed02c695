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
its effect lies at 10-40 km): each flight's own margin, no normal model. It counts the flights
that can reach A at all, cross-tabulates them with what the closed loop did, and gives the
guidance's loss (omniscient margin less the propellant left at cut-off) on the flights that
reached A.
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.core.flight.dispersions import (
    Dispersion,
    dispersion_from_dict,
    told_config,
)
from mav_replan_ros.core.model.dynamics import Model
from mav_replan_ros.core.planning.nominal import (
    launch_state,
    load_nominal_phases,
    solve_nominal,
)
from mav_replan_ros.core.planning.reintegration import fly


def dispersed(cfg, name: str, z: float):
    """``cfg`` told one dispersion ``name`` at ``z`` sigma alone (``dispersions.told_config``: the
    way the truth model flies it)."""
    s = cfg.dispersions
    if name.startswith(("thrust", "isp")):
        k = int(name[-1])
        sig = getattr(s, f"stage{k}")
        sigma = sig.thrust_sigma if name.startswith("thrust") else sig.isp_sigma
        scales = tuple(1.0 + sigma * z if j == k else 1.0 for j in (1, 2))
        disp = Dispersion(**{"thrust_scale" if name.startswith("thrust") else "isp_scale": scales})
    elif name == "liftoff_mass":
        disp = Dispersion(liftoff_mass_delta_kg=s.liftoff_mass_sigma * z)
    elif name == "prop1_load":
        disp = Dispersion(prop1_scale=1.0 + s.prop1_load_sigma * z)
    elif name == "density_scale":
        disp = Dispersion(density_scale=math.exp(s.density_scale_sigma * z))
    else:
        raise ValueError(name)
    return told_config(cfg, disp)


def drag_weights(cfg, dt: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Altitudes [m] along the nominal ascent inside the atmosphere, every ``dt`` s, and the share
    of the drag's velocity loss (drag acceleration x dt) at each."""
    mars, x0 = cfg.mars, launch_state(cfg)
    phases, model = load_nominal_phases(mars.g0), Model.from_mars(mars)
    start = np.concatenate([x0.r, x0.v, [x0.m]])
    hs, loss = [], []
    for t in np.arange(dt, phases[-1].tf, dt):
        x = fly(model, start, phases, t_end=float(t))[-1]
        h = float(np.linalg.norm(x[:3])) - mars.radius
        if h >= mars.atmosphere_top:
            break
        v_rel = x[3:6] - np.cross(mars.omega_vec, x[:3])
        hs.append(h)
        loss.append(mars.rho0 * math.exp(-h / mars.scale_height) * float(v_rel @ v_rel) / x[6])
    w = np.asarray(loss)
    return np.asarray(hs), w / w.sum()


def effective_density_factor(disp: Dispersion, hs: np.ndarray, w: np.ndarray) -> float:
    """The density scale the planner's exponential model would need for the same drag loss."""
    return disp.density_scale * float(w @ np.exp([disp.density(h) for h in hs]))


def per_flight(cfg, base, flights: list[dict]) -> dict:
    """Each no-fault flight's omniscient margin, and what the flown guidance made of it."""
    floor = cfg.vehicle.final_mass_floor
    hs, w = drag_weights(cfg)
    rows = []
    for k, f in enumerate(flights):
        disp = dispersion_from_dict(f["dispersion"])
        p = solve_nominal(told_config(cfg, disp, effective_density_factor(disp, hs, w)), start=base)
        margin = p.final[6] - floor if p.verified and p.orbit_type == "A" else None
        rows.append({"index": f["index"], "margin_kg": margin, "nav_mass_bias_kg": disp.nav_mass_kg, "decisions": [d["orbit_type"] for d in f["decisions"]],
                     "reached_a": f["orbit_type"] == "A" and f["reached"], "reached": f["reached"], "left_kg": f["final"]["m_kg"] - floor})
        if (k + 1) % 100 == 0:
            print(f"  {k + 1}/{len(flights)} flights", flush=True)
    can = [r for r in rows if r["margin_kg"] is not None and r["margin_kg"] > 0]
    missed = [r for r in can if not r["reached_a"]]
    loss = np.array([r["margin_kg"] - r["left_kg"] for r in can if r["reached_a"]])
    return {
        "flights": len(rows),
        "can_reach_a": len(can),
        "reached_a": sum(r["reached_a"] for r in rows),
        "reached_a_without_margin": sum(r["reached_a"] for r in rows if r not in can),
        "missed_a_with_margin": {"all": len(missed), "decided_b": sum("B" in r["decisions"] for r in missed),
                                 "navigation_mass_low": sum(r["nav_mass_bias_kg"] < 0 for r in missed)},
        "guidance_loss_kg": {"mean": float(loss.mean()), "p50": float(np.median(loss)), "p95": float(np.percentile(loss, 95))} if loss.size else None,
        "rows": rows,
    }


def print_per_flight(out: dict) -> None:
    n, can, got = out["flights"], out["can_reach_a"], out["reached_a"]
    miss, loss = out["missed_a_with_margin"], out["guidance_loss_kg"]
    print(f"{can} of {n} flights ({100 * can / n:.1f} %) have the propellant for A (omniscient guidance); the closed loop reached A on {got} "
          f"({100 * got / n:.1f} % of all, {100 * got / max(can, 1):.1f} % of those that could; {out['reached_a_without_margin']} without a margin)")
    print(f"missed A with a margin: {miss['all']} ({miss['decided_b']} decided B; {miss['navigation_mass_low']} with the navigation mass below the truth)")
    if loss:
        print(f"guidance loss on the flights that reached A: mean {loss['mean']:.3f} kg, median {loss['p50']:.3f}, p95 {loss['p95']:.3f}")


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
        d = replace(d, stage1=replace(d.stage1, isp_sigma=args.isp_sigma), stage2=replace(d.stage2, isp_sigma=args.isp_sigma))
        cfg = replace(cfg, dispersions=d)
    floor = cfg.vehicle.stage2.dry_mass + cfg.vehicle.payload
    base = solve_nominal(cfg)
    margin = base.final[6] - floor
    print(f"nominal: {base.orbit_type}, final mass {base.final[6]:.3f} kg, margin {margin:.3f} kg over the {floor:.1f} kg floor")
    if args.flights:
        flights = [f for f in json.loads(Path(args.flights).read_text())["flights"] if f["fault"] is None]
        out = per_flight(cfg, base, flights) | {"source": str(args.flights)}
        print_per_flight(out)
        if args.json:
            Path(args.json).write_text(json.dumps(out, indent=1))
        return
    rows = []
    for name in DISPERSIONS:
        lo, hi = (solve_nominal(dispersed(cfg, name, z), start=base) for z in (-1.0, 1.0))
        per_sigma = 0.5 * abs(hi.final[6] - lo.final[6])
        rows.append({"dispersion": name, "minus_kg": lo.final[6] - floor, "plus_kg": hi.final[6] - floor, "kg_per_sigma": per_sigma,
                     "types": [lo.orbit_type, hi.orbit_type], "verified": [lo.verified, hi.verified]})
        print(f"{name:14s} margin at -1 sigma {lo.final[6] - floor:+.3f} kg ({lo.orbit_type}), +1 sigma {hi.final[6] - floor:+.3f} kg ({hi.orbit_type}): {per_sigma:.3f} kg/sigma")
    rss = math.sqrt(sum(r["kg_per_sigma"] ** 2 for r in rows))
    covered = 0.5 * (1.0 + math.erf(margin / rss / math.sqrt(2.0)))
    print(f"all together (root sum of squares): {rss:.3f} kg 1 sigma; the {margin:.3f} kg margin is {margin / rss:.2f} sigma: "
          f"at most {100 * covered:.1f} % of no-fault dispersed flights can reach A")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"margin_kg": margin, "rows": rows, "rss_kg": rss, "a_reachable_bound_pct": 100 * covered,
                       "isp_sigma": [cfg.dispersions.stage1.isp_sigma, cfg.dispersions.stage2.isp_sigma]}, f, indent=1)


if __name__ == "__main__":
    main()
