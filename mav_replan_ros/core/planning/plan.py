"""A replanned trajectory as the flight receives it: phases, decision, prediction, verification.

The plan contract: what a plan is, how an SCP result becomes one (:func:`result_to_plan`), its
independent re-integration (:func:`verify`) and its latency split. :func:`.replan.replan` makes
plans from these. A plan holds the phases still to fly only (from the coast: coast and orbit;
from the stage-2 burn: orbit), those already flown are absent. The JSON form
(:meth:`Plan.to_dict`) is the plan contract of the README.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..config.params import Config
from ..model.dynamics import Model
from ..model.orbit import OrbitState, classify, classify_with_reason, orbit_state
from ..model.propulsion import specific_impulse
from ..scp.problem import FaultState
from .burn_phase import BurnPhase
from .reintegration import flight_bounds, fly, scaled_atol

if TYPE_CHECKING:  # annotations only: what flies or converts a plan needs no solver
    from ..scp.solver import SJTRResult


@dataclass
class Verification:
    """Re-integrated terminal state next to the predicted one, and whether they agree."""

    final: np.ndarray  # [7] SI
    orbit: OrbitState
    position_error: float  # m
    velocity_error: float  # m/s
    inclination_error: float  # rad
    raan_error: float  # rad
    ok: bool
    time: float  # s spent re-integrating
    reason: str = ""
    evaluations: int = 0  # right-hand sides the integrator evaluated (its cost, whatever the machine's load)


@dataclass
class Plan:
    method: str
    orbit_type: str
    converged: bool
    verified: bool
    iterations: int
    solve_time: float
    fault: FaultState
    phases: list[BurnPhase]
    final: np.ndarray  # predicted [7] SI
    final_orbit: OrbitState | None  # None when the solver produced no trajectory at all
    verification: Verification | None
    status: str
    g0: float  # m/s^2, the standard gravity the phases' mass flows were computed with
    message: str = ""
    extra: dict = field(default_factory=dict)
    # s, wall time from the request to this verified plan: guess, SCP(s) and verification(s).
    # :func:`.replan.replan` measures it; :func:`result_to_plan` alone gives the solve plus its verification.
    latency: float = 0.0
    # the SJTR plan a P2 rescue replaced (:func:`.rescue.circularise`); not part of the contract
    rescued_from: Plan | None = field(default=None, repr=False)

    @property
    def final_mass(self) -> float:
        return float(self.final[6])

    def to_dict(self) -> dict:
        ph_out = []
        for ph in self.phases:
            d = {
                "name": ph.name,
                "thrust_N": ph.thrust,
                "isp_s": specific_impulse(ph.thrust, ph.mdot, self.g0),
                "t_s": ph.node_times().tolist(),
            }
            if ph.u is not None:
                d["u"] = ph.u.tolist()
            if ph.name == "orbit":
                d["drop_mass_kg"] = ph.drop_mass
            ph_out.append(d)
        out = {
            "method": self.method,
            "orbit_type": self.orbit_type,
            "converged": self.converged,
            "verified": self.verified,
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time,
            "latency_s": self.latency,
            "fault": {"t_fail_s": self.fault.t_fail, "eta": self.fault.eta, "eta2": self.fault.eta2},
            "initial_state": self.fault.as_dict(),
            "phases": ph_out,
            "final": _state_dict(self.final, self.final_orbit),
            "verification": None,
        }
        if self.verification is not None:
            v = self.verification
            out["verification"] = _state_dict(v.final, v.orbit) | {
                "position_error_m": v.position_error,
                "velocity_error_mps": v.velocity_error,
                "ok": v.ok,
                "reason": v.reason,
                "time_s": v.time,
                "evaluations": v.evaluations,
            }
        out.update(self.extra)
        return out


_ORBIT_KEYS = (
    "altitude_km",
    "eccentricity",
    "inclination_deg",
    "raan_deg",
    "delta_h_km",
    "delta_i_deg",
    "delta_raan_deg",
    "perigee_altitude_km",
)


def _state_dict(x: np.ndarray, o: OrbitState | None) -> dict:
    orbit = o.as_dict() if o is not None else dict.fromkeys(_ORBIT_KEYS, float("nan"))
    return {"r_m": x[0:3].tolist(), "v_mps": x[3:6].tolist(), "m_kg": float(x[6])} | {k: orbit[k] for k in _ORBIT_KEYS}


def plan_phases(cfg: Config, res: SJTRResult) -> list[BurnPhase]:
    """The phases still to fly of an SJTR result in SI, ready to fly: stage 1's dry mass drops
    at the orbit burn's start unless that burn is already under way."""
    ps, f = res.setup, res.setup.fault
    out = []
    if "ascent" in ps.phases:
        assert res.u1 is not None  # an ascent is steered
        out.append(BurnPhase.ascent(cfg, f.t, res.t1f, f.eta, res.u1))
    if "coast" in ps.phases:
        out.append(BurnPhase.coast(res.t1f, res.t2f))
    drop = cfg.vehicle.stage1.dry_mass if "coast" in ps.phases else 0.0
    out.append(BurnPhase("orbit", res.t2f, res.t3f, ps.thrust3_n, ps.mdot3_kg_s, res.u3, drop_mass=drop))
    return out


def verify(cfg: Config, fault: FaultState, phases: list[BurnPhase], predicted: np.ndarray) -> Verification:
    """Re-integrate ``phases`` from the fault state with solver.yaml's ``verification.method`` and
    ``rtol`` (physical density model, bounded as :func:`.reintegration.fly` bounds every flight)."""
    t = time.perf_counter()
    tol = cfg.solver.verification
    model = Model.from_mars(cfg.mars)
    x0 = np.concatenate([fault.r, fault.v, [fault.m]])
    stats: dict = {}
    try:
        xf = fly(
            model,
            x0,
            phases,
            rtol=tol.rtol,
            method=tol.method,
            atol=scaled_atol(tol.rtol),
            stats=stats,
            **flight_bounds(cfg),
        )[-1]
    except RuntimeError as exc:
        nan = np.full(7, np.nan)
        return Verification(
            nan,
            orbit_state(cfg, predicted[:3], predicted[3:6]),
            math.inf,
            math.inf,
            math.inf,
            math.inf,
            False,
            time.perf_counter() - t,
            str(exc),
            stats.get("evaluations", 0),
        )
    o_ver = orbit_state(cfg, xf[:3], xf[3:6])
    o_pred = orbit_state(cfg, predicted[:3], predicted[3:6])
    dr = float(np.linalg.norm(xf[:3] - predicted[:3]))
    dv = float(np.linalg.norm(xf[3:6] - predicted[3:6]))
    di = abs(o_ver.inclination - o_pred.inclination)
    dw = abs(math.remainder(o_ver.raan - o_pred.raan, 2 * math.pi))
    reasons = []
    if not dr <= tol.position_tol:
        reasons.append(f"position differs by {dr:.1f} m")
    if not dv <= tol.velocity_tol:
        reasons.append(f"velocity differs by {dv:.3f} m/s")
    if not max(di, dw) <= tol.angle_tol:
        reasons.append(f"orbit plane differs by {math.degrees(max(di, dw)):.4f} deg")
    if classify(cfg, o_ver) != classify(cfg, o_pred):
        reasons.append("re-integrated orbit has another orbit type")
    return Verification(
        xf, o_ver, dr, dv, di, dw, not reasons, time.perf_counter() - t, "; ".join(reasons), stats["evaluations"]
    )


def result_to_plan(cfg: Config, res: SJTRResult, method: str = "sjtr", verified: bool = True) -> Plan:
    """The plan of an SCP result, verified (:func:`verify`) and decided on its verified orbit; with
    ``verified`` False, not yet verified (:func:`complete_verification` does it later) and decided
    on its predicted orbit: :func:`.replan.replan` verifies an SJTR plan only once it is not to be replaced
    by its P2 rescue (a re-integration saved on every rescued C plan)."""
    t_entry = time.perf_counter()
    sc = res.setup.scale
    phases = plan_phases(cfg, res)
    if res.trajectory is None:
        final = np.full(7, np.nan)
        o = None
    else:
        p3 = res.trajectory.phases[-1]
        final = np.concatenate([p3.r[-1] * sc.length, p3.v[-1] * sc.speed, [p3.m[-1] * sc.mass]])
        o = orbit_state(cfg, final[:3], final[3:6])
    orbit_type, decision_reason = classify_with_reason(cfg, o, feasible=o is not None and res.converged)
    latency = res.solve_time + (time.perf_counter() - t_entry)
    plan = Plan(
        method=method,
        orbit_type=orbit_type,
        converged=res.converged,
        verified=False,
        iterations=res.iterations,
        solve_time=res.solve_time,
        fault=res.setup.fault,
        phases=phases,
        final=final,
        final_orbit=o,
        verification=None,
        status=res.status,
        g0=cfg.mars.g0,
        message=res.message,
        latency=latency,
        extra={
            "timing": latency_timing(0.0, res.build_time, res.conic_time, 0.0, latency, res.solve_time, res.iterations),
            "slacks": res.slacks.tolist(),
            "decision_reason": decision_reason,
            "max_thrust_direction_norm_error": max(
                float(np.max(np.abs(np.linalg.norm(u, axis=1) - 1))) for u in (res.u1, res.u3) if u is not None
            ),
        },
    )
    return complete_verification(cfg, plan) if verified else plan


def complete_verification(cfg: Config, plan: Plan) -> Plan:
    """A plan made with ``verified=False`` (:func:`result_to_plan`), now verified and decided on its
    verified orbit where the verification agrees (else still on the predicted one); its latency
    and split count the re-integration. A plan already verified, or with no trajectory, as it is."""
    if plan.verification is not None or plan.final_orbit is None:
        return plan
    t = time.perf_counter()
    ver = plan.verification = verify(cfg, plan.fault, plan.phases, plan.final)
    plan.verified = bool(ver.ok and plan.converged)
    decided_on = ver.orbit if ver.ok else plan.final_orbit
    plan.orbit_type, plan.extra["decision_reason"] = classify_with_reason(cfg, decided_on, feasible=plan.converged)
    plan.latency += time.perf_counter() - t
    plan.extra["timing"]["verification_s"] = ver.time
    return plan


def no_thrust_plan(cfg: Config, fault: FaultState, reason: str) -> Plan:
    """The answer for a state whose next burn has no thrust (below solver.yaml ``eta_floor``):
    mission failure (D) with the reason, no phases to fly, nothing solved."""
    nan = np.full(7, np.nan)
    return Plan(
        method="sjtr",
        orbit_type="D",
        converged=False,
        verified=False,
        iterations=0,
        solve_time=0.0,
        fault=fault,
        phases=[],
        final=nan,
        final_orbit=None,
        verification=None,
        status="no_thrust",
        g0=cfg.mars.g0,
        message=reason,
        extra={
            "timing": latency_timing(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0),
            "slacks": [],
            "max_thrust_direction_norm_error": 0.0,
        },
    )


# The parts of a plan's latency, the keys of its ``timing`` [s]; they sum to ``latency_s``.
TIMING_SPLIT = ("guess_s", "build_s", "conic_s", "verification_s", "other_s")


def latency_summary(latency, split: dict) -> dict:
    """p50 and p99 of the latencies [s] (request to verified plan) and the median of each part of
    their split [s] (``split``: a part's name, e.g. ``build_s``, to its values)."""
    lat = np.asarray(latency, float)
    return {"latency_p50_s": float(np.percentile(lat, 50)), "latency_p99_s": float(np.percentile(lat, 99))} | {
        f"median_{k}": float(np.median(np.asarray(v, float))) for k, v in split.items()
    }


def latency_timing(
    guess: float, build: float, conic: float, verification: float, latency: float, solve_time: float, iterations: int
) -> dict:
    """The plan contract's ``timing``: the latency's split [s] (``other_s``: the rest, i.e. set-up,
    the cold guess, the final propagation and decision) and ms/iteration."""
    return {
        "guess_s": guess,
        "build_s": build,
        "conic_s": conic,
        "verification_s": verification,
        "other_s": max(latency - guess - build - conic - verification, 0.0),
        "per_iteration_ms": 1e3 * solve_time / max(iterations, 1),
    }
