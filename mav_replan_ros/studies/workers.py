"""Work that runs inside a worker process (Dask): one BLAS/OpenMP thread, a solver per process."""

from __future__ import annotations

import numpy as np

from ..core.scp.problem import FaultState
from ..runtime.threads import pin_threads

_cache: dict = {}


def _solvers(config_dir):
    key = str(config_dir)
    if key not in _cache:
        pin_threads()
        from ..core.config.params import load_config
        from ..core.scp.solver import SJTRSolver

        cfg = load_config(config_dir)
        _cache[key] = (cfg, SJTRSolver(cfg))
    return _cache[key]


def solve_shard(config_dir, indices, faults, state_dispersion=(0.0, 0.0, 0.0)) -> list[dict]:
    """SJTR (cold start) on faults [(t_fail, eta)], each state perturbed by ``state_dispersion``
    (:func:`disperse_state`); one record each (see records.plan_record), with the state's
    deviation from the nominal when dispersed (only then: an undispersed dataset's shards carry
    no deviation columns). Records of another format never share a directory (the manifest's
    ``records``)."""
    from ..core.planning.inputs import fault_from_nominal
    from ..core.planning.replan import replan
    from .records import plan_record

    cfg, solver = _solvers(config_dir)
    out = []
    for i, (t, e) in zip(indices, faults):
        nominal = fault_from_nominal(cfg, float(t), float(e))
        fault = disperse_state(cfg, nominal, int(i), state_dispersion)
        out.append(plan_record(replan(cfg, fault, solver=solver), int(i), nominal if any(state_dispersion) else None))
    return out


def disperse_state(cfg, fault: FaultState, index: int, sigmas) -> FaultState:
    """``fault`` with its state perturbed by normal errors of 1 sigma ``sigmas`` = (position m
    per axis, velocity m/s per axis, mass kg), drawn from a generator seeded by the fault's index
    and values (the same perturbation for the same fault in every variant and run).

    An error that would make the state impossible is mirrored: a position error that would put
    it below the surface (a fault in the first seconds) has its radial part turned upwards, a mass
    error that would leave less than stage 1's burn-out mass (a fault in the last tenths of a
    second) is added instead of subtracted, and one that would exceed the lift-off mass (on the
    pad) is subtracted.
    """
    from dataclasses import replace

    sr, sv, sm = (float(x) for x in sigmas)
    if sr == sv == sm == 0.0:
        return fault
    rng = np.random.default_rng([int(index), round(fault.t * 1e6), round(fault.eta * 1e6)])
    dr, dv, dm = rng.normal(0.0, sr, 3), rng.normal(0.0, sv, 3), float(rng.normal(0.0, sm))
    if np.linalg.norm(fault.r + dr) < cfg.mars.radius:
        up = fault.r / np.linalg.norm(fault.r)
        dr -= 2.0 * min(float(dr @ up), 0.0) * up
    if fault.phase == "ascent" and fault.m + dm < cfg.vehicle.stage1_burnout_mass:
        dm = abs(dm)
    if fault.m + dm > cfg.vehicle.liftoff_mass:
        dm = -abs(dm)
    return replace(fault, r=fault.r + dr, v=fault.v + dv, m=float(fault.m + dm))


def evaluate_shard(
    config_dir, indices, faults, variants, model, neighbours, baseline_upto, state_dispersion=(0.0, 0.0, 0.0)
) -> list[dict]:
    """Each fault solved with every warm-start variant (and, for index < baseline_upto, the
    multi-step baseline), its state perturbed by ``state_dispersion`` (:func:`disperse_state`).
    One record per (fault, variant)."""
    from ..core.planning.baseline import GeneralReplanner
    from ..core.planning.inputs import fault_from_nominal
    from ..core.planning.plan import TIMING_SPLIT
    from ..core.planning.replan import replan
    from ..core.planning.warmstart import make_warm_start

    cfg, solver = _solvers(config_dir)
    key = ("ws", str(model), str(neighbours))
    if key not in _cache:
        _cache[key] = {
            v: make_warm_start("none" if v == "cold" else v, model, neighbours)
            for v in ("cold", "network", "neighbour")
        }
    starts = _cache[key]
    out = []
    for i, (t, e) in zip(indices, faults):
        fault = disperse_state(cfg, fault_from_nominal(cfg, float(t), float(e)), int(i), state_dispersion)
        general_type = ""
        if i < baseline_upto:
            gk = ("general", str(config_dir))
            if gk not in _cache:
                _cache[gk] = GeneralReplanner(cfg)
            general_type = _cache[gk].replan(fault).orbit_type
        for v in variants:
            plan = replan(cfg, fault, solver=solver, warm_start=starts[v])
            ws = plan.extra["warm_start"]
            out.append(
                {
                    "index": int(i),
                    "variant": v,
                    "t_fail_s": float(t),
                    "eta": float(e),
                    "orbit_type": plan.orbit_type,
                    "general_type": general_type,
                    "converged": bool(plan.converged),
                    "verified": bool(plan.verified),
                    "status": plan.status,
                    "iterations": int(plan.iterations),
                    "runtime_s": float(plan.solve_time),
                    "latency_s": float(plan.latency),
                    **{k: float(plan.extra["timing"][k]) for k in TIMING_SPLIT},
                    "warm_used": bool(ws["used"]),
                    "warm_reason": str(ws["reason"]),
                    "final_mass_kg": float(plan.final_mass),
                }
            )
    return out
