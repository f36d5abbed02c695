"""``solve``, ``compare``, ``bench`` and ``nominal``: one process, no ROS."""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

from ..core.errors import InputError
from .inputs import config_from_args, fault_from_args, warm_start_from_args
from .report import bench_table, summary


def cmd_solve(args) -> int:
    from ..core.planning.baseline import general_replan
    from ..core.planning.replan import replan

    cfg = config_from_args(args)
    fault = fault_from_args(cfg, args)
    if args.warm_start == "onboard":
        from ..core.planning.warmstart import ONBOARD_WARM_START

        args.warm_start = ONBOARD_WARM_START
    if args.method == "general":
        if args.warm_start != "none":
            raise InputError("--warm-start applies to SJTR, not to --method general")
        t0 = time.perf_counter()
        plan = general_replan(cfg, fault)
        plan.latency = time.perf_counter() - t0  # every step's solve and verification
    else:
        plan = replan(cfg, fault, warm_start=warm_start_from_args(args))
    if args.json:
        print(json.dumps(plan.to_dict()))
    else:
        print(summary(plan))
    return 0 if (plan.converged and plan.verified) else 1


def _compare_faults(cfg, args) -> list:
    """(label, fault) pairs: a sample of ``--n`` (the studies' sampler: the same seed gives the
    same faults as ``dataset`` and ``evaluate``), one ``--t-fail``/``--eta`` fault, or the cases."""
    from ..core.planning.inputs import fault_from_nominal
    from ..studies.compare import case_faults, sampled_faults

    if args.n is not None and (args.t_fail is not None or args.eta is not None):
        raise InputError("give either --n (a random sample) or --t-fail/--eta, not both")
    if (args.t_fail is None) != (args.eta is None):
        raise InputError("--t-fail and --eta go together")
    if args.n is not None:
        if args.n < 1:
            raise InputError("--n must be at least 1")
        return sampled_faults(cfg, args.n, args.seed)
    if args.t_fail is not None:
        return [("fault", fault_from_nominal(cfg, args.t_fail, args.eta))]
    return case_faults(cfg)


def cmd_compare(args) -> int:
    from ..studies.compare import render_csv, render_markdown, render_text, run_comparisons

    cfg = config_from_args(args)
    faults = _compare_faults(cfg, args)
    comps = []
    for i, (label, fault) in enumerate(faults, 1):
        comps += run_comparisons(cfg, [(label, fault)])
        if len(faults) > 1:
            print(f"\r[{i}/{len(faults)}] compared", end="", file=sys.stderr, flush=True)
    if len(faults) > 1:
        print(file=sys.stderr)
    print(render_text(comps))
    for path, render in ((args.markdown, render_markdown), (args.csv, render_csv)):
        if path:
            Path(path).write_text(render(comps))
            print(f"written {path}")
    return 0


def latency_stats(plans: list) -> dict:
    """Latency p50 and p99 [s] over ``plans``, and the median of each part of its split [s]."""
    from ..core.planning.plan import TIMING_SPLIT, latency_summary

    return latency_summary(
        [p.latency for p in plans], {k: [p.extra["timing"].get(k, 0.0) for p in plans] for k in TIMING_SPLIT}
    )


def _bench_row(cfg, number: int, runs: list) -> dict:
    """The first run's plan of one case, with the median solve time and latency of all runs."""
    plan = runs[0]
    t = plan.to_dict()["timing"]
    v = plan.to_dict()["verification"] or {}
    return {
        "case": number,
        "orbit_type": plan.orbit_type,
        "expected": cfg.cases[number].expected_orbit_type,
        "converged": plan.converged,
        "verified": plan.verified,
        "iterations": plan.iterations,
        "time_s": statistics.median(p.solve_time for p in runs),
        "latency_s": statistics.median(p.latency for p in runs),
        "verification_ms": 1e3 * statistics.median(p.extra["timing"]["verification_s"] for p in runs),
        "build_ms_per_it": 1e3 * t["build_s"] / max(plan.iterations, 1),
        "conic_ms_per_it": 1e3 * t["conic_s"] / max(plan.iterations, 1),
        "final_mass_kg": plan.final_mass,
        "verified_dh_km": v.get("delta_h_km"),
        "verified_di_deg": v.get("delta_i_deg"),
        "verified_draan_deg": v.get("delta_raan_deg"),
        "verify_dr_m": v.get("position_error_m"),
        "verify_dv_mps": v.get("velocity_error_mps"),
    }


def cmd_bench(args) -> int:
    from ..core.planning.inputs import fault_from_case
    from ..core.planning.replan import replan
    from ..core.scp.solver import SJTRSolver

    cfg = config_from_args(args)
    solver = SJTRSolver(cfg)
    rows, every = [], []
    for number in sorted(cfg.cases):
        fault = fault_from_case(cfg, number)
        runs = [replan(cfg, fault, solver=solver) for _ in range(args.repeat)]
        every += runs
        rows.append(_bench_row(cfg, number, runs))
    machine = {
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "processor": platform.processor() or platform.uname().machine,
    }
    med_t = statistics.median(r["time_s"] for r in rows)
    med_it = statistics.median(r["iterations"] for r in rows)
    lat = latency_stats(every)  # over every run of every case
    if args.json:
        print(
            json.dumps(
                {"cases": rows, "median_time_s": med_t, "median_iterations": med_it, "repeat": args.repeat}
                | lat
                | machine
            )
        )
    else:
        print(bench_table(rows, med_t, med_it, args.repeat, machine, lat))
    ok = all(r["converged"] and r["verified"] and r["orbit_type"] == r["expected"] for r in rows)
    return 0 if ok else 1


def cmd_nominal(args) -> int:
    from ..core.planning.nominal import save_nominal, solve_nominal
    from ..core.planning.nominal_file import DATA_FILE

    cfg = config_from_args(args)
    plan = solve_nominal(cfg)
    print(summary(plan), file=sys.stderr)
    if not plan.verified:
        raise InputError(f"nominal ascent did not converge and verify ({plan.status}); cache left as it was")
    path = save_nominal(plan, Path(args.out) if args.out else DATA_FILE)
    print(f"nominal ascent written to {path}")
    return 0
