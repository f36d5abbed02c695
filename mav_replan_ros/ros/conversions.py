"""Core objects <-> messages. The only place that knows both worlds."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from mav_replan_msgs.msg import FaultInjection, OrbitDecision, OrbitState, Plan, PlanPhase, VehicleState

from ..core.errors import InputError
from ..core.flight.faults import FaultProfile
from ..core.model.orbit import ORBIT_TYPE_COLOURS, ORBIT_TYPE_NAMES
from ..core.model.orbit import OrbitState as CoreOrbit
from ..core.model.propulsion import specific_impulse
from ..core.planning.plan import Plan as CorePlan
from ..core.planning.reintegration import BurnPhase
from ..core.scp.problem import FaultState, StageKnowledge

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


def end_time_s(plan: CorePlan) -> float:
    """Sim time of the plan's terminal state: its last phase's end (its initial time without
    phases, or where that end is not a number)."""
    t = float(plan.phases[-1].tf) if plan.phases else float(plan.fault.t)
    return t if math.isfinite(t) else float(plan.fault.t)


def plan_msg(plan: CorePlan, plan_id: int, stamp_s: float, cutoff_energy: float | None = None) -> Plan:
    """The plan as a message; ``cutoff_energy`` [J/kg] is the stage-2 cut-off to fly it with (None: NaN)."""
    m = Plan()
    m.header.stamp = sim_time(stamp_s)
    m.header.frame_id = INERTIAL_FRAME
    m.plan_id = int(plan_id)
    m.method, m.status = plan.method, plan.status
    m.converged, m.verified = bool(plan.converged), bool(plan.verified)
    m.iterations = int(plan.iterations)
    m.solve_time_s = float(plan.solve_time)
    f = plan.fault
    m.fault_time_s, m.eta, m.eta2, m.initial_phase = float(f.t_fail), float(f.eta), float(f.eta2), f.phase
    k = f.stage2
    m.stage2_thrust_scale, m.stage2_isp_scale, m.stage2_reserve_kg = (
        float(k.thrust_scale),
        float(k.isp_scale),
        float(k.reserve_kg),
    )
    m.initial_time_s = float(f.t)
    m.initial_position_m = [float(v) for v in f.r]
    m.initial_velocity_mps = [float(v) for v in f.v]
    m.initial_mass_kg = float(f.m)
    m.initial_direction = [] if f.direction is None else [float(x) for x in f.direction]
    m.orbit_type = plan.orbit_type
    for ph in plan.phases:
        p = PlanPhase()
        p.name = ph.name
        p.t_s = ph.node_times().tolist()
        if ph.u is not None:
            p.u = np.asarray(ph.u, float).ravel().tolist()
        p.thrust_n = float(ph.thrust)
        p.isp_s = float(specific_impulse(ph.thrust, ph.mdot, plan.g0))
        p.drop_mass_kg = float(ph.drop_mass)
        m.phases.append(p)
    m.cutoff_energy_j_kg = float("nan") if cutoff_energy is None else float(cutoff_energy)
    m.predicted = orbit_msg(end_time_s(plan), plan.final, plan.final_orbit)
    if plan.verification is not None:
        m.verification = orbit_msg(end_time_s(plan), plan.verification.final, plan.verification.orbit)
    return m


def phases_from_msg(m: Plan, g0: float, max_nodes: int = 1000) -> list[BurnPhase]:
    """Plan message -> flyable phases. Raises ValueError for malformed content."""
    out = []
    names = [p.name for p in m.phases]
    if not names or names != list(REPLAN_PHASES[len(REPLAN_PHASES) - len(names) :]):
        raise ValueError(f"plan phases must be the remaining ones of ascent, coast, orbit in order; got {names}")
    for p in m.phases:
        t = np.asarray(p.t_s, float)
        if len(t) < 2 or len(t) > max_nodes + 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise ValueError(f"phase {p.name}: node times malformed")
        u = None
        if p.name != PlanPhase.PHASE_COAST:
            u = np.asarray(p.u, float)
            if u.size != 3 * len(t) or not np.all(np.isfinite(u)):
                raise ValueError(f"phase {p.name}: {u.size} direction components for {len(t)} nodes")
            u = u.reshape(len(t), 3)
        out.append(BurnPhase.from_record(p.name, t, p.thrust_n, p.isp_s, u, p.drop_mass_kg, g0))
    return out


def fault_state_from_msg(m: Plan) -> FaultState:
    """The state a plan message was planned from, in its flight phase, with its thrust fractions and
    what it knew of stage 2 and the thrust direction in force."""
    known = StageKnowledge(m.stage2_thrust_scale or 1.0, m.stage2_isp_scale or 1.0, m.stage2_reserve_kg)
    direction = np.array(m.initial_direction, float) if len(m.initial_direction) else None
    return FaultState(
        m.initial_time_s,
        np.array(m.initial_position_m, float),
        np.array(m.initial_velocity_mps, float),
        m.initial_mass_kg,
        m.eta,
        m.fault_time_s,
        phase=m.initial_phase or PlanPhase.PHASE_ASCENT,
        eta2=m.eta2,
        stage2=known,
        direction=direction,
    )


def plan_from_msg(m: Plan, g0: float) -> CorePlan:
    """A recorded plan as a core plan: its initial state, its phases and its predicted final state
    (what a warm start from it reads; it carries no verification)."""
    p = m.predicted
    final = np.concatenate([np.asarray(p.position_m, float), np.asarray(p.velocity_mps, float), [p.mass_kg]])
    return CorePlan(
        m.method,
        m.orbit_type,
        m.converged,
        m.verified,
        m.iterations,
        m.solve_time_s,
        fault_state_from_msg(m),
        phases_from_msg(m, g0),
        final,
        None,
        None,
        m.status,
        g0,
    )


def cutoff_from_msg(m: Plan) -> float | None:
    """The plan message's stage-2 cut-off energy [J/kg], None for NaN (none)."""
    e = float(m.cutoff_energy_j_kg)
    return None if math.isnan(e) else e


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
            f"goal state rejected ({problem.replace('_', ' ')}): t {t!r} s, |r| {float(np.linalg.norm(r)):.6g} m, m {m!r} kg"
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


# --- frames: tf and odometry of the vehicle (ros/nodes/simulator.py) -------------------------

# The inertial frame every message's frame_id names: Mars-centred inertial (MCI), metres. It is the
# fixed world frame (REP 105's role of "map"), one for every vehicle. The body frame (REP 105's
# base_link) is core/model/attitude.py's, x along the thrust; a namespaced simulator prefixes it
# with its namespace ("veh1/mav_base_link"), so several vehicles share one /tf.
INERTIAL_FRAME = "mci"
BODY_FRAME = "mav_base_link"


def _set_pose(pose, r_m, q) -> None:
    pose.position.x, pose.position.y, pose.position.z = (float(c) for c in r_m)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q


def tf_msg(t_s: float, r_m, body_axes_mci, child: str = BODY_FRAME, parent: str = INERTIAL_FRAME):
    """tf2_msgs/TFMessage of one transform ``parent`` -> ``child`` at sim time ``t_s``: the body's
    origin at ``r_m`` [3] (m) and its axes ``body_axes_mci`` [3, 3] (columns, in ``parent``)."""
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from ..core.model.attitude import quaternion

    ts = TransformStamped()
    ts.header.stamp = sim_time(t_s)
    ts.header.frame_id, ts.child_frame_id = parent, child
    tr = ts.transform
    tr.translation.x, tr.translation.y, tr.translation.z = (float(c) for c in r_m)
    tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = quaternion(body_axes_mci)
    return TFMessage(transforms=[ts])


def odometry_msg(t_s: float, r_m, v_mps, body_axes_mci, child: str = BODY_FRAME, parent: str = INERTIAL_FRAME):
    """nav_msgs/Odometry of the vehicle at sim time ``t_s``: the pose (``r_m`` [3] m, the body axes
    [3, 3]) in ``parent``; the twist, as REP 105 has it, in the body frame ``child`` (the velocity
    ``v_mps`` [3] m/s rotated into body axes; no angular rate is modelled: its covariance is -1)."""
    from nav_msgs.msg import Odometry

    from ..core.model.attitude import quaternion

    R = np.asarray(body_axes_mci, float)
    m = Odometry()
    m.header.stamp = sim_time(t_s)
    m.header.frame_id, m.child_frame_id = parent, child
    _set_pose(m.pose.pose, r_m, quaternion(R))
    vb = R.T @ np.asarray(v_mps, float)
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z = (float(c) for c in vb)
    cov = [0.0] * 36
    cov[21] = -1.0  # angular velocity unknown
    m.twist.covariance = cov
    return m


# --- the 3D view (ros/nodes/scene.py): paths and markers in the MCI frame, metres -------------

VIEW_FRAME = INERTIAL_FRAME


def path_msg(t_s, r_m, stamp_s: float, frame_id: str = VIEW_FRAME):
    """nav_msgs/Path through the positions ``r_m`` [n, 3] (m), each pose stamped with its time
    ``t_s`` [n] (sim s), orientation identity."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    m = Path()
    m.header.stamp = sim_time(stamp_s)
    m.header.frame_id = frame_id
    for t, r in zip(np.asarray(t_s, float), np.asarray(r_m, float)):
        p = PoseStamped()
        p.header.stamp = sim_time(float(t))
        p.header.frame_id = frame_id
        p.pose.position.x, p.pose.position.y, p.pose.position.z = (float(c) for c in r)
        p.pose.orientation.w = 1.0
        m.poses.append(p)
    return m


def _marker(ns: str, kind: int, stamp_s: float, rgba, frame_id: str = VIEW_FRAME):
    from visualization_msgs.msg import Marker

    k = Marker()
    k.header.stamp = sim_time(stamp_s)
    k.header.frame_id = frame_id
    k.ns, k.id, k.type, k.action = ns, 0, kind, Marker.ADD
    k.pose.orientation.w = 1.0
    k.color.r, k.color.g, k.color.b, k.color.a = (float(c) for c in rgba)
    return k


def _points(k, pts) -> None:
    from geometry_msgs.msg import Point

    k.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(pts, float)]


def _deleted(ns: str, stamp_s: float, frame_id: str = VIEW_FRAME):
    from visualization_msgs.msg import Marker

    k = _marker(ns, Marker.SPHERE, stamp_s, (0, 0, 0, 0), frame_id)
    k.action = Marker.DELETE
    return k


def scene_msg(
    mars_radius_m: float,
    target_ring,
    stamp_s: float,
    decided_ring=None,
    orbit_type: str = "",
    fault_point=None,
    fault_label: str = "",
    line_width_m: float = 15e3,
    frame_id: str = VIEW_FRAME,
):
    """visualization_msgs/MarkerArray of the view: Mars (a sphere of ``mars_radius_m``), the target
    orbit ring and the decided orbit ring ([n, 3] points, LINE_STRIPs, the latter coloured by
    ``orbit_type``) with its label, and the fault point. What is None is sent as a DELETE of its
    namespace, so a view never keeps a stale one."""
    from visualization_msgs.msg import Marker, MarkerArray

    out = MarkerArray()
    mars = _marker("mars", Marker.SPHERE, stamp_s, (0.76, 0.38, 0.22, 1.0), frame_id)
    mars.scale.x = mars.scale.y = mars.scale.z = 2.0 * float(mars_radius_m)
    target = _marker("target_orbit", Marker.LINE_STRIP, stamp_s, (0.3, 0.6, 1.0, 0.8), frame_id)
    target.scale.x = float(line_width_m)
    _points(target, target_ring)
    out.markers = [mars, target]
    if decided_ring is not None:
        dec = _marker(
            "decided_orbit",
            Marker.LINE_STRIP,
            stamp_s,
            ORBIT_TYPE_COLOURS.get(orbit_type, (1.0, 1.0, 1.0, 1.0)),
            frame_id,
        )
        dec.scale.x = 2.0 * float(line_width_m)
        _points(dec, decided_ring)
        label = _marker("decided_orbit_label", Marker.TEXT_VIEW_FACING, stamp_s, (1.0, 1.0, 1.0, 1.0), frame_id)
        p0 = np.asarray(decided_ring, float)[0]
        label.pose.position.x, label.pose.position.y, label.pose.position.z = (float(c) for c in p0 * 1.08)
        label.scale.z = 20.0 * float(line_width_m)
        label.text = f"decided: {orbit_type}" if orbit_type else "decided orbit"
        out.markers += [dec, label]
    else:
        out.markers += [
            _deleted("decided_orbit", stamp_s, frame_id),
            _deleted("decided_orbit_label", stamp_s, frame_id),
        ]
    if fault_point is not None:
        f = _marker("fault", Marker.SPHERE, stamp_s, (1.0, 0.1, 0.1, 1.0), frame_id)
        f.scale.x = f.scale.y = f.scale.z = 4.0 * float(line_width_m)
        f.pose.position.x, f.pose.position.y, f.pose.position.z = (float(c) for c in np.asarray(fault_point, float))
        out.markers.append(f)
        if fault_label:
            fl = _marker("fault_label", Marker.TEXT_VIEW_FACING, stamp_s, (1.0, 0.6, 0.6, 1.0), frame_id)
            fl.pose.position.x, fl.pose.position.y, fl.pose.position.z = (
                float(c) for c in np.asarray(fault_point, float) * 1.03
            )
            fl.scale.z = 10.0 * float(line_width_m)
            fl.text = fault_label
            out.markers.append(fl)
    else:
        out.markers += [_deleted("fault", stamp_s, frame_id), _deleted("fault_label", stamp_s, frame_id)]
    return out
