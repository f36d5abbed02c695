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

``--isp-sigma`` replaces both stages' Isp sigma (a what-if; the default is the file's).
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

from mav_replan_ros.core.config.params import default_config_dir, load_config
from mav_replan_ros.core.planning.nominal import solve_nominal


def dispersed(cfg, name: str, z: float):
    """``cfg`` with one dispersion ``name`` at ``z`` sigma, the way the truth model applies it
    (core/flight/dispersions.py and simulation.VehicleSim.at_launch)."""
    s, v, mars = cfg.dispersions, cfg.vehicle, cfg.mars
    st = {1: v.stage1, 2: v.stage2}
    if name.startswith(("thrust", "isp")):
        k = int(name[-1])
        sig = getattr(s, f"stage{k}")
        field, sigma = ("thrust", sig.thrust_sigma) if name.startswith("thrust") else ("isp", sig.isp_sigma)
        stage = replace(st[k], **{field: getattr(st[k], field) * (1.0 + sigma * z)})
        return replace(cfg, vehicle=replace(v, **{f"stage{k}": stage}))
    if name == "liftoff_mass":  # stage 1's structure: dropped at separation
        return replace(cfg, vehicle=replace(v, stage1=replace(v.stage1, dry_mass=v.stage1.dry_mass + s.liftoff_mass_sigma * z)))
    if name == "prop1_load":
        return replace(cfg, vehicle=replace(v, stage1=replace(v.stage1, propellant=v.stage1.propellant * (1.0 + s.prop1_load_sigma * z))))
    if name == "density_scale":
        return replace(cfg, mars=replace(mars, rho0=mars.rho0 * math.exp(s.density_scale_sigma * z)))
    raise ValueError(name)


DISPERSIONS = ("isp1", "isp2", "thrust1", "thrust2", "liftoff_mass", "prop1_load", "density_scale")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--isp-sigma", type=float, default=None)
    ap.add_argument("--json", default=None)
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
