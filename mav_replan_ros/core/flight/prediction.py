"""Where a replan starts: the vehicle's state flown ahead on the plan in force.

The vehicle keeps flying while the replanner works, so a plan computed from the latest state would
start in the past. A replan therefore starts from the state *predicted at the expected completion
time* (the look-ahead, :mod:`.latency`): the latest navigation state flown on the plan in force at
the estimated thrust fractions and the stage-2 engine as the guidance knows it
(:class:`~..scp.problem.StageKnowledge`). The simulator switches to the new plan at its start;
the replan starts its burn from the plan in force's direction there (:mod:`..scp.slew`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..mcpi.chebyshev import cgl_nodes
from ..model.dynamics import Model
from ..model.propulsion import mass_flow, stage1_burn_time_left
from ..planning.burn_phase import BurnPhase, node_times
from ..planning.reintegration import flight_bounds, fly
from ..scp.problem import FaultState, StageKnowledge

AS_CONFIGURED = StageKnowledge()  # vehicle.yaml's stage 2, no reserve


def stage1_burnout(cfg: Config, t: float, m: float, eta: float) -> float:
    """When stage 1 burns out [s], burning from mass m at t at eta T1 (the planner's propellant)."""
    return t + stage1_burn_time_left(cfg, m, eta)


def ascent_time_left(cfg: Config, m: float, eta: float, margin_kg: float) -> float:
    """Seconds of stage-1 burn at eta T1 from mass m until ``margin_kg`` before burn-out."""
    return stage1_burn_time_left(cfg, m, eta, margin_kg)


def predict_state(
    cfg: Config, t: float, r, v, m: float, eta: float, t_fail: float, ascent: BurnPhase, lead_s: float
) -> FaultState:
    """The state at t + lead (capped before stage-1 burn-out, by the cycle's ascent margin),
    flying ``ascent``'s directions at eta T1."""
    lead = float(np.clip(lead_s, 0.0, ascent_time_left(cfg, m, eta, cfg.guidance.cadence.ascent_margin_kg)))
    x0 = np.concatenate([r, v, [m]])
    if lead > 0.0:
        ph = BurnPhase.ascent(cfg, t, t + lead, eta, _resampled(ascent, t, t + lead))
        x0 = fly(Model.from_mars(cfg.mars), x0, [ph], rtol=1e-9, **flight_bounds(cfg))[-1]
    return FaultState(
        t + lead,
        x0[:3],
        x0[3:6],
        float(x0[6]),
        eta,
        min(t_fail, t + lead),
        direction=direction_in_force([ascent], "ascent", t + lead),
    )


def direction_in_force(phases: list[BurnPhase], phase: str, t: float) -> np.ndarray | None:
    """The unit thrust direction ``phases`` (the plan in force) steer at t in ``phase``; None
    when none of them steers that phase (the coast)."""
    ph = next((p for p in phases if p.name == phase and p.u is not None), None)
    return None if ph is None else ph.direction(t)[0]


def _resampled(ph: BurnPhase, t0: float, tf: float) -> np.ndarray:
    n = len(ph.u) - 1 if ph.u is not None else 20
    return ph.direction(node_times(t0, tf, cgl_nodes(n)))


def stage2_burn(cfg: Config, eta2: float, known: StageKnowledge) -> tuple[float, float]:
    """(thrust [N], mass flow [kg/s]) of stage 2 at eta2 as the guidance knows the engine."""
    s2 = cfg.vehicle.stage2
    thrust = eta2 * s2.thrust * known.thrust_scale
    return thrust, mass_flow(thrust, s2.isp * known.isp_scale, cfg.mars.g0)


def remaining_phases(
    cfg: Config,
    phases: list[BurnPhase],
    t: float,
    m: float,
    phase: str,
    eta: float,
    eta2: float,
    known: StageKnowledge = AS_CONFIGURED,
) -> list[BurnPhase]:
    """The plan in force from time t on, as the vehicle flies it from mass m in ``phase``.

    Stage 1 burns its propellant left at eta T1 (its burn-out follows from m), the coast ends at
    the plan's coast end (not before burn-out; at once for a plan without a coast), stage 2 burns
    at eta2 T2 as ``known`` (whatever thrust the plan was made for); the current phase starts at
    t, its directions resampled there, with no stage drop once stage 2 burns. InputError when the
    plan has no phase to fly the state's phase with (a stage-1 state and a plan without an ascent).
    """
    by = {p.name: p for p in phases}
    if "orbit" not in by or (phase == "ascent" and "ascent" not in by):
        raise InputError(f"the plan in force ({', '.join(by)}) has no phase to fly a state in the {phase} with")
    out: list[BurnPhase] = []
    t0 = t
    if phase == "ascent":
        t_bo = stage1_burnout(cfg, t, m, eta)
        out.append(BurnPhase.ascent(cfg, t, t_bo, eta, _resampled(by["ascent"], t, t_bo)))
        t0 = t_bo
    orb = by["orbit"]
    if phase in ("ascent", "coast"):
        t_end = max(by["coast"].tf if "coast" in by else orb.t0, t0)
        out.append(BurnPhase.coast(t0, t_end))
        t0 = t_end
    tf = max(orb.tf, t0)
    u = orb.u if phase != "orbit" else _resampled(orb, t0, tf)
    thrust, mdot = stage2_burn(cfg, eta2, known)
    out.append(
        replace(orb, t0=t0, tf=tf, u=u, thrust=thrust, mdot=mdot, drop_mass=orb.drop_mass if phase != "orbit" else 0.0)
    )
    return out


def predict_ahead(
    cfg: Config,
    t: float,
    x: np.ndarray,
    phase: str,
    phases: list[BurnPhase],
    eta: float,
    eta2: float,
    t_fail: float,
    lead_s: float,
    known: StageKnowledge = AS_CONFIGURED,
) -> FaultState:
    """The replan's initial state: ``x`` = [r, v, m] at t in ``phase``, flown on the plan in force
    (:func:`remaining_phases`) to t + lead, in the phase it is then in, carrying ``known`` and
    the direction in force there."""
    x = np.asarray(x, float)
    ahead = remaining_phases(cfg, phases, t, float(x[6]), phase, eta, eta2, known)
    t_end = t + max(lead_s, 0.0)
    flown = fly(Model.from_mars(cfg.mars), x, ahead, rtol=1e-9, t_end=t_end, **flight_bounds(cfg)) if t_end > t else [x]
    xe, name = flown[-1], ahead[len(flown) - 1].name
    return FaultState(
        t_end,
        xe[:3],
        xe[3:6],
        float(xe[6]),
        eta,
        min(t_fail, t_end),
        phase=name,
        eta2=eta2,
        stage2=known,
        direction=direction_in_force(phases, name, t_end),
    )
