"""Core objects <-> the state messages: the enumerations the messages define, header stamps and
frame names, vehicle and orbit states, orbit decisions, fault injections and Replan goals, and
diagnostics."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from mav_replan_msgs.msg import FaultInjection, OrbitDecision, OrbitState, PlanPhase, VehicleState

from ..core.errors import InputError
from ..core.flight.faults import FaultProfile
from ..core.model.orbit import ORBIT_TYPE_NAMES
from ..core.model.orbit import OrbitState as CoreOrbit
from ..core.scp.problem import FaultState

if TYPE_CHECKING:  # annotations only: what converts states needs no plan (nor its integrator)
    from ..core.planning.plan import Plan as CorePlan

# The messages' enumerations, from their constants: the strings the core uses (test_messages.py).
ORBIT_TYPES = (
    OrbitDecision.ORBIT_ORIGINAL,
    OrbitDecision.ORBIT_RESCUE_I,
    OrbitDecision.ORBIT_RESCUE_II,
    OrbitDecision.ORBIT_FAILURE,
)
REPLAN_PHASES = (
    PlanPhase.PHASE_ASCENT,
    PlanPhase.PHASE_COAST,
    PlanPhase.PHASE_ORBIT,
)  # a plan's phases, the ones a replan starts from
VEHICLE_PHASES = (
    VehicleState.PHASE_ASCENT,
    VehicleState.PHASE_COAST,
    VehicleState.PHASE_ORBIT,
    VehicleState.PHASE_DONE,
    VehicleState.PHASE_IMPACT,
)
FAULT_PROFILES = (FaultInjection.PROFILE_STEP, FaultInjection.PROFILE_PROGRESSIVE, FaultInjection.PROFILE_DOUBLE)


# The inertial frame every message's frame_id names: Mars-centred inertial (MCI), metres. It is the
# fixed world frame (REP 105's role of "map"), one for every vehicle. The body frame (REP 105's
# base_link) is core/model/attitude.py's, x along the thrust; a namespaced simulator prefixes it
# with its namespace ("veh1/mav_base_link"), so several vehicles share one /tf.
INERTIAL_FRAME = "mci"
BODY_FRAME = "mav_base_link"


def sim_time(t_s: float) -> Time:
    ns = round(t_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_s(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def state_msg(sim, error: tuple[np.ndarray, np.ndarray, float] | None = None) -> VehicleState:
    """The simulator's vehicle state; with ``error`` = (dr [m], dv [m/s], dm [kg]) added to its
    position, velocity and mass, a navigation state (the rest as flown)."""
    dr, dv, dm = error if error is not None else (np.zeros(3), np.zeros(3), 0.0)
    m = VehicleState()
    m.header.stamp = sim_time(sim.t)
    m.header.frame_id = INERTIAL_FRAME
    m.t_s = float(sim.t)
    m.position_m = [float(x) for x in sim.r + dr]
    m.velocity_mps = [float(x) for x in sim.v + dv]
    m.mass_kg = float(sim.m + dm)
    m.stage = int(sim.stage)
    m.phase = sim.phase
    m.thrust_n = float(sim.thrust)
    m.thrust_direction = [float(x) for x in sim.direction]
    m.altitude_m = float(np.linalg.norm(sim.r + dr) - sim.cfg.mars.radius)
    return m


def orbit_msg(t_s: float, x: np.ndarray, o: CoreOrbit | None) -> OrbitState:
    """The state ``x`` [7] (SI) at sim time ``t_s`` in the inertial frame, with its orbit ``o``
    in SI (m, rad); without an orbit the elements stay 0."""
    m = OrbitState()
    m.header.stamp = sim_time(t_s)
    m.header.frame_id = INERTIAL_FRAME
    m.position_m = [float(v) for v in x[:3]]
    m.velocity_mps = [float(v) for v in x[3:6]]
    m.mass_kg = float(x[6])
    if o is not None:
        m.altitude_m, m.eccentricity = float(o.altitude), float(o.eccentricity)
        m.inclination_rad, m.raan_rad = float(o.inclination), float(o.raan)
        m.delta_h_m, m.delta_i_rad, m.delta_raan_rad = float(o.delta_h), float(o.delta_i), float(o.delta_raan)
    return m


def decision_msg(
    orbit_type: str,
    plan_id: int,
    stamp_s: float,
    reason: str,
    plan: CorePlan | None = None,
    target_altitude_m: float = float("nan"),
) -> OrbitDecision:
    """The orbit type decided at ``stamp_s`` and why; ``plan`` is the plan flown with it (its
    terminal altitude and verification), else ``target_altitude_m`` [m] (the nominal plan)."""
    m = OrbitDecision()
    m.header.stamp = sim_time(stamp_s)
    m.plan_id = int(plan_id)
    m.orbit_type = orbit_type
    m.description = ORBIT_TYPE_NAMES[orbit_type]
    o = None if plan is None else plan.verification.orbit if plan.verification is not None else plan.final_orbit
    m.target_altitude_m = float(o.altitude) if o is not None else float(target_altitude_m)
    m.verified = bool(plan.verified) if plan is not None else True
    m.reason = reason
    return m


def fault_state_from_goal(goal, cfg) -> FaultState:
    """A Replan goal's state and fault -> the core's FaultState; InputError with a one-line
    reason for a goal no replan can start from (the node's state checks, eta in (0, 1])."""
    from ..core.flight.detection import sample_problem

    s = goal.state
    t = float(s.t_s)
    r, v, m = np.asarray(s.position_m, float), np.asarray(s.velocity_mps, float), float(s.mass_kg)
    if (problem := sample_problem(cfg, t, np.zeros(3), r, v, m)) is not None:
        raise InputError(
            f"goal state rejected ({problem.replace('_', ' ')}): "
            f"t {t!r} s, |r| {float(np.linalg.norm(r)):.6g} m, m {m!r} kg"
        )
    if s.phase not in REPLAN_PHASES:
        raise InputError(f"goal state phase {s.phase!r} is none of {', '.join(REPLAN_PHASES)}")
    eta, eta2 = float(goal.eta), float(goal.eta2) or 1.0
    if not (0.0 < eta <= 1.0 and 0.0 < eta2 <= 1.0):
        raise InputError(f"goal thrust fractions outside (0, 1]: eta {eta!r}, eta2 {eta2!r}")
    t_fail = float(goal.t_fail_s)
    if not (math.isfinite(t_fail) and 0.0 <= t_fail <= t):
        raise InputError(f"goal fault time {t_fail!r} s is not in [0, t_s = {t:g} s]")
    return FaultState(t, r, v, m, eta, t_fail, phase=str(s.phase), eta2=eta2)


def injection_msg(profile: FaultProfile) -> FaultInjection:
    """A fault profile as an injection request."""
    m = FaultInjection()
    m.profile, m.stage, m.eta, m.at_time_s = (
        profile.kind,
        int(profile.stage),
        float(profile.eta),
        float(profile.t_fail_s),
    )
    m.duration_s = float(profile.duration_s or 0.0)
    m.t_second_s = float(profile.t_second_s or 0.0)
    m.eta_second = float(profile.eta_second or 0.0)
    return m


def profile_from_injection(m: FaultInjection, now_s: float) -> FaultProfile:
    """The fault profile an injection asks for (an onset < 0 is ``now_s``). Raises InputError
    (from FaultProfile) for a profile that is not one: unknown kind or stage, eta outside [0, 1],
    a number not finite or times out of order."""
    numbers = {
        "eta": m.eta,
        "at_time_s": m.at_time_s,
        "duration_s": m.duration_s,
        "t_second_s": m.t_second_s,
        "eta_second": m.eta_second,
    }
    bad = [k for k, x in numbers.items() if not math.isfinite(x)]
    if bad:
        raise InputError(f"fault injection: {', '.join(bad)} not finite")
    kind = m.profile or FaultInjection.PROFILE_STEP
    onset = float(m.at_time_s) if m.at_time_s >= 0 else float(now_s)
    return FaultProfile(
        kind,
        int(m.stage) or 1,
        onset,
        float(m.eta),
        duration_s=float(m.duration_s) if kind == FaultInjection.PROFILE_PROGRESSIVE else None,
        t_second_s=float(m.t_second_s) if kind == FaultInjection.PROFILE_DOUBLE else None,
        eta_second=float(m.eta_second) if kind == FaultInjection.PROFILE_DOUBLE else None,
    )


def diag(name: str, level: int, message: str, values: dict) -> DiagnosticStatus:
    s = DiagnosticStatus()
    s.name, s.level, s.message, s.hardware_id = name, bytes([level]), message, "mav"
    s.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return s
