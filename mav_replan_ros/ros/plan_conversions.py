"""Core plans <-> Plan messages: a plan as a message, and a recorded plan message as flyable
phases, its fault state and a core plan."""

from __future__ import annotations

import math

import numpy as np
from mav_replan_msgs.msg import Plan, PlanPhase

from ..core.model.propulsion import specific_impulse
from ..core.planning.burn_phase import BurnPhase
from ..core.planning.plan import Plan as CorePlan
from ..core.scp.problem import FaultState, StageKnowledge
from .state_conversions import INERTIAL_FRAME, REPLAN_PHASES, orbit_msg, sim_time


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
