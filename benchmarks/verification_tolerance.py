"""The verification's integrator and tolerance, chosen by measurement (a benchmark,
not a test).

    .venv/bin/python benchmarks/verification_tolerance.py [--n 30] [--seed 12] [--repeat 1]
        [--json benchmarks/results/verification_tolerance.json]

The plans: the four paper cases, ``--n`` faults of the studies' sampler (``sample_faults``: the
faults ``evaluate`` and ``dataset`` draw for that seed) and, from each case's plan, one replan
from the middle of its coast and one from 20 s into its orbit burn (2- and 1-phase flights), all
solved cold as ``replan`` solves them (C plans circularised). Each plan's controls are flown from
its initial state by the verification (``plan.verify``, physical density) with each candidate
integrator and rtol (atol = rtol x (1e7 m, 1e4 m/s, 100 kg), ``reintegration.scaled_atol``),
and by a reference: DOP853 at rtol 1e-12.

A candidate passes when on every plan its terminal state differs from the reference's by at most
10 % of each verification tolerance (solver.yaml ``verification``: position, velocity, and the
orbit plane, max(|di|, |dRAAN|)), gives the reference's orbit type, and ends within the
verification's step and wall limits. Its cost is the wall time of one ``verify`` call (best of
``--repeat``, one BLAS thread), median and max over the plans, and the number of right-hand
sides it evaluated, which does not depend on the machine's load and ranks the candidates: the
one with the fewest (median) that passes with a margin (worst error <= 7.5 % of each tolerance,
``MARGIN``) is chosen. The mass error is reported too (no tolerance
checks it); the JSON also holds the altitude and flight-path-angle errors and every plan's row.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mav_replan_ros.core.config.params import Config, load_config
from mav_replan_ros.core.model.dynamics import Model
from mav_replan_ros.core.model.orbit import classify, orbit_state
from mav_replan_ros.core.planning.inputs import fault_from_case
from mav_replan_ros.core.planning.nominal import fault_on_nominal
from mav_replan_ros.core.planning.plan import Plan, verify
from mav_replan_ros.core.planning.reintegration import flight_bounds, fly, scaled_atol
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.problem import FaultState
from mav_replan_ros.core.scp.solver import SJTRSolver
from mav_replan_ros.runtime.threads import pin_threads
from mav_replan_ros.studies.sampling import sample_faults

CANDIDATES = [(m, r) for m in ("DOP853", "RK45") for r in (1e-6, 1e-7, 1e-8, 3e-9, 1e-9, 1e-10)] + [("DOP853", 1e-11)]
REFERENCE = ("DOP853", 1e-12)
SHARE = 0.10  # of each verification tolerance
# The chosen candidate passes with a margin: its worst error at most this much of SHARE, so that
# one plan of the sample does not decide it by a hair (the errors are not monotone in rtol).
MARGIN = 0.75


def _state(f: FaultState) -> np.ndarray:
    return np.concatenate([f.r, f.v, [f.m]])


def _later_state(cfg: Config, plan: Plan, phase: str, t: float) -> FaultState:
    """The state of ``plan`` flown (reference accuracy) to ``t``, in ``phase``, with its fault."""
    f = plan.fault
    x = fly(
        Model.from_mars(cfg.mars),
        _state(f),
        plan.phases,
        rtol=1e-12,
        atol=scaled_atol(1e-12),
        t_end=t,
        **flight_bounds(cfg),
    )[-1]
    return FaultState(t, x[:3], x[3:6], float(x[6]), f.eta, f.t_fail, phase=phase, eta2=f.eta2)


def plans(cfg: Config, n: int, seed: int) -> list[tuple[str, Plan]]:
    solver = SJTRSolver(cfg)
    out = []
    for number in sorted(cfg.cases):
        out.append((f"case {number}", replan(cfg, fault_from_case(cfg, number), solver=solver)))
    for label, p in list(out):
        ph = {q.name: q for q in p.phases}
        if "coast" in ph:
            c = ph["coast"]
            out.append(
                (f"{label} coast", replan(cfg, _later_state(cfg, p, "coast", 0.5 * (c.t0 + c.tf)), solver=solver))
            )
        o = ph["orbit"]
        out.append(
            (
                f"{label} burn",
                replan(cfg, _later_state(cfg, p, "orbit", min(o.t0 + 20.0, 0.5 * (o.t0 + o.tf))), solver=solver),
            )
        )
    for i, (t_fail, eta) in enumerate(sample_faults(cfg, n, seed)):
        out.append(
            (
                f"sample {i} ({t_fail:.1f} s, {eta:.3f})",
                replan(cfg, fault_on_nominal(cfg, float(t_fail), float(eta)), solver=solver),
            )
        )
    return [(label, p) for label, p in out if p.phases and p.verification is not None and np.all(np.isfinite(p.final))]


def _fpa(x: np.ndarray) -> float:
    return math.asin(float(np.dot(x[:3], x[3:6]) / (np.linalg.norm(x[:3]) * np.linalg.norm(x[3:6]))))


def errors(cfg: Config, x: np.ndarray, ref: np.ndarray) -> dict:
    """The candidate's terminal state against the reference's, in the verification's measures."""
    o, o_ref = orbit_state(cfg, x[:3], x[3:6]), orbit_state(cfg, ref[:3], ref[3:6])
    plane = max(abs(o.inclination - o_ref.inclination), abs(math.remainder(o.raan - o_ref.raan, 2 * math.pi)))
    return {
        "position_m": float(np.linalg.norm(x[:3] - ref[:3])),
        "velocity_mps": float(np.linalg.norm(x[3:6] - ref[3:6])),
        "plane_deg": math.degrees(plane),
        "mass_kg": abs(float(x[6] - ref[6])),
        "altitude_m": abs(float(np.linalg.norm(x[:3]) - np.linalg.norm(ref[:3]))),
        "fpa_deg": math.degrees(abs(_fpa(x) - _fpa(ref))),
        "same_type": classify(cfg, o) == classify(cfg, o_ref),
    }


def run(cfg: Config, labelled: list[tuple[str, Plan]], repeat: int) -> dict:
    model = Model.from_mars(cfg.mars)
    tol = cfg.solver.verification
    limits = {
        "position_m": tol.position_tol,
        "velocity_mps": tol.velocity_tol,
        "plane_deg": math.degrees(tol.angle_tol),
    }
    refs = []
    for _, p in labelled:
        st: dict = {}
        x = fly(
            model,
            _state(p.fault),
            p.phases,
            rtol=REFERENCE[1],
            atol=scaled_atol(REFERENCE[1]),
            method=REFERENCE[0],
            max_steps=10**6,
            wall_budget_s=600.0,
            stats=st,
        )[-1]
        refs.append((x, st["evaluations"]))
    rows = []
    for method, rtol in CANDIDATES:
        c = cfg.with_solver(verification=replace(tol, method=method, rtol=rtol))
        per = []
        for (label, p), (ref, _) in zip(labelled, refs):
            best, ver = math.inf, None
            for _ in range(repeat):
                t = time.perf_counter()
                ver = verify(c, p.fault, p.phases, p.final)
                best = min(best, time.perf_counter() - t)
            e = errors(cfg, ver.final, ref) if np.all(np.isfinite(ver.final)) else None
            per.append(
                {
                    "plan": label,
                    "ms": 1e3 * best,
                    "evaluations": ver.evaluations,
                    "stopped": "" if e else ver.reason,
                    "errors": e,
                    "verified": ver.ok,
                    "verified_as_solved": p.verification.ok,
                }
            )
        ok = [q["errors"] for q in per if q["errors"] is not None]
        worst = (
            {
                k: max(q[k] for q in ok)
                for k in ("position_m", "velocity_mps", "plane_deg", "mass_kg", "altitude_m", "fpa_deg")
            }
            if ok
            else {}
        )
        share = {k: 100 * worst[k] / limits[k] for k in limits} if ok else {}
        passes = (
            len(ok) == len(per) and all(q["same_type"] for q in ok) and all(share[k] <= 100 * SHARE for k in limits)
        )
        ms = [q["ms"] for q in per]
        rows.append(
            {
                "method": method,
                "rtol": rtol,
                "worst": worst,
                "worst_pct_of_tol": share,
                "type_mismatches": sum(not q["same_type"] for q in ok),
                "stopped": len(per) - len(ok),
                "verify_disagrees": sum(q["verified"] != q["verified_as_solved"] for q in per),
                "median_ms": statistics.median(ms),
                "max_ms": max(ms),
                "median_evaluations": statistics.median(q["evaluations"] for q in per),
                "max_evaluations": max(q["evaluations"] for q in per),
                "passes": passes,
                "plans": per,
            }
        )
    passing = [r for r in rows if r["passes"]]
    # the cost that does not depend on the machine's load: right-hand sides evaluated (the wall
    # time is about proportional to it; both are reported)
    robust = [r for r in passing if max(r["worst_pct_of_tol"].values()) <= 100 * SHARE * MARGIN]
    chosen = min(robust, key=lambda r: (r["median_evaluations"], r["max_evaluations"])) if robust else None
    pred = [errors(cfg, p.final, ref) for (_, p), (ref, _) in zip(labelled, refs)]
    return {
        "tolerances": limits,
        "share": SHARE,
        "margin": MARGIN,
        "reference": {
            "method": REFERENCE[0],
            "rtol": REFERENCE[1],
            "median_evaluations": statistics.median(s for _, s in refs),
        },
        "plans": [label for label, _ in labelled],
        "prediction_vs_reference_worst": {k: max(q[k] for q in pred) for k in limits},
        "candidates": rows,
        "chosen": {"method": chosen["method"], "rtol": chosen["rtol"]} if chosen else None,
        "machine": {
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "processor": platform.processor() or platform.uname().machine,
        },
    }


def render(res: dict) -> str:
    lim = res["tolerances"]
    hdr = (
        f"{'integrator':>10} {'rtol':>7} | {'dr % of ' + format(lim['position_m'], 'g') + ' m':>14} "
        f"{'dv % of ' + format(lim['velocity_mps'], 'g') + ' m/s':>15} "
        f"{'plane % of ' + format(lim['plane_deg'], 'g') + ' deg':>18} | {'dm kg':>8} {'type':>4} {'stop':>4} | "
        f"{'evals med':>9} {'max':>5} {'ms median':>9} {'ms max':>7} | pass"
    )
    out = [
        (
            f"{len(res['plans'])} plans; reference {res['reference']['method']} rtol {res['reference']['rtol']:g} "
            f"({res['reference']['median_evaluations']:.0f} evaluations median); "
            f"pass: error <= {100 * res['share']:.0f} % of each verification tolerance on every plan, same orbit type; "
            f"chosen: the cheapest (evaluations) that passes within {100 * res['share'] * res['margin']:.1f} %"
        ),
        hdr,
    ]
    for r in res["candidates"]:
        s, w = r["worst_pct_of_tol"], r["worst"]
        mark = "  <- chosen" if res["chosen"] == {"method": r["method"], "rtol": r["rtol"]} else ""
        out.append(
            f"{r['method']:>10} {r['rtol']:>7.0e} | {s.get('position_m', math.nan):>14.3g} "
            f"{s.get('velocity_mps', math.nan):>15.3g} {s.get('plane_deg', math.nan):>18.3g} | "
            f"{w.get('mass_kg', math.nan):>8.1e} {r['type_mismatches']:>4} {r['stopped']:>4} | "
            f"{r['median_evaluations']:>9.0f} {r['max_evaluations']:>5} {r['median_ms']:>9.1f} {r['max_ms']:>7.1f} | "
            f"{'yes' if r['passes'] else 'no'}{mark}"
        )
    p = res["prediction_vs_reference_worst"]
    out.append(
        f"MCPI prediction vs reference, worst: {p['position_m']:.2f} m, {p['velocity_mps']:.4f} m/s, "
        f"{p['plane_deg']:.2e} deg"
    )
    m = res["machine"]
    out.append(
        f"machine: {m['processor']}, {m['cpus']} CPUs, Python {m['python']}; load average at the end "
        f"{os.getloadavg()[0]:.1f}"
    )
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", default=str(Path(__file__).resolve().parent / "results" / "verification_tolerance.json"))
    a = ap.parse_args()
    pin_threads()
    cfg = load_config()
    t = time.perf_counter()
    labelled = plans(cfg, a.n, a.seed)
    print(f"{len(labelled)} plans solved in {time.perf_counter() - t:.1f} s", file=sys.stderr)
    res = run(cfg, labelled, a.repeat)
    print(render(res))
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(res, indent=1))
    print(f"written {a.json}", file=sys.stderr)
    return 0 if res["chosen"] else 1


if __name__ == "__main__":
    sys.exit(main())
