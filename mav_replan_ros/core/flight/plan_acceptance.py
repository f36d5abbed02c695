"""What the vehicle checks before it flies a plan, whoever sent it.

A plan that passes its provenance check (see ``ros/provenance.py``) is still refused when it
cannot be a plan for this vehicle now:

- its phases are not the flight's remaining phases in order (a suffix of ascent, coast, orbit),
  or their times are not finite, increasing and contiguous;
- a thrust direction is not a unit vector (| |u| - 1 | <= ``unit_tol`` at every node);
- a burn's thrust or specific impulse is not the stage's (stage 1 at eta T1 with 0 < eta <= 1,
  stage 2 at its rated thrust or a drop of it; stage 2 within ``STAGE2_KNOWN_TOL`` of vehicle.yaml's,
  since its plans fly the engine as the vehicle estimate knows it), or a burn lasts longer than
  the stage's propellant and ``mass_tol_kg`` burn (a plan from a navigation mass ``mass_tol_kg``
  high, or a stage-1 structure lighter than vehicle.yaml's, plans a longer stage-2 burn; checked
  at the stage's bare propellant, 31 585 replans of 111 in 1 000 faulted flights were refused);
- it does not start near the vehicle: its initial state differs from the current state carried
  to the plan's start by more than the tolerances below (they grow with the time gap, since the
  replanner predicts ahead; the look-ahead is seconds).

The tolerances are guidance.yaml's ``acceptance`` (``cfg.guidance.acceptance``). :func:`refusal` returns the
reason, or None for an admissible plan. Pure numpy, no ROS.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..config.params import AcceptanceParams, Config
from ..model.phases import FLIGHT_PHASES
from ..model.propulsion import mass_flow, specific_impulse, stage1_mass_flow
from ..planning.burn_phase import BurnPhase

STAGE2_KNOWN_TOL = (
    0.2  # stage 2's thrust and Isp: the vehicle estimate's bounds (vehicle_estimate.VehicleEstimator.knowledge)
)


def refusal(
    cfg: Config,
    phases: Sequence[BurnPhase],
    initial: tuple[float, np.ndarray, np.ndarray, float],
    now: tuple[float, np.ndarray, np.ndarray, float],
) -> str | None:
    """Why the vehicle at ``now`` = (t, r, v, m) must not fly ``phases`` planned from ``initial``
    = (t0, r0, v0, m0) (SI, MCI); None when it may."""
    acc = cfg.guidance.acceptance
    for check in (_structure(phases), _directions(acc, phases), _engines(cfg, phases), _start(cfg, initial, now)):
        if check is not None:
            return check
    return None


def plan_refusal(cfg: Config, plan) -> str:
    """Why the vehicle would refuse ``plan`` (a :class:`~..planning.plan.Plan`) judged at the plan's
    own start, or '': what the replanner checks before it sends a plan."""
    f = plan.fault
    start = (f.t, f.r, f.v, f.m)
    return refusal(cfg, plan.phases, start, start) or ""


def _structure(phases: Sequence[BurnPhase]) -> str | None:
    names = tuple(p.name for p in phases)
    if not names or names != FLIGHT_PHASES[len(FLIGHT_PHASES) - len(names) :]:
        return f"phases {list(names)} are not the remaining flight phases in order"
    ends = np.array([[p.t0, p.tf] for p in phases], float)
    if not np.all(np.isfinite(ends)) or np.any(ends[:, 1] < ends[:, 0]):
        return "phase times are not finite and increasing"
    if np.any(np.abs(ends[1:, 0] - ends[:-1, 1]) > 1e-6):
        return "phases are not contiguous"
    return None


def _directions(acc: AcceptanceParams, phases: Sequence[BurnPhase]) -> str | None:
    for p in phases:
        if p.u is None:
            continue
        norms = np.linalg.norm(np.asarray(p.u, float), axis=1)
        if not np.all(np.isfinite(norms)) or np.max(np.abs(norms - 1.0)) > acc.unit_tol:
            return f"phase {p.name}: thrust directions are not unit vectors"
    return None


def _engines(cfg: Config, phases: Sequence[BurnPhase]) -> str | None:
    veh, g0, acc = cfg.vehicle, cfg.mars.g0, cfg.guidance.acceptance
    for p in phases:
        if p.name == "coast":
            if p.thrust != 0.0 or p.mdot != 0.0:
                return "the coast has thrust"
            continue
        stage = veh.stage1 if p.name == "ascent" else veh.stage2
        tol = acc.stage1_rel_tol if p.name == "ascent" else STAGE2_KNOWN_TOL
        if not (0.0 < p.thrust <= stage.thrust * (1.0 + tol)):
            return (
                f"phase {p.name}: thrust {p.thrust:g} N is not the stage's (at most {stage.thrust * (1.0 + tol):g} N)"
            )
        if not math.isclose(p.mdot, mass_flow(p.thrust, stage.isp, g0), rel_tol=tol):
            return (
                f"phase {p.name}: specific impulse {specific_impulse(p.thrust, p.mdot, g0):g} s is not the stage's "
                f"{stage.isp:g} s"
            )
        if p.mdot > 0.0 and p.tf - p.t0 > (stage.propellant + acc.mass_tol) / p.mdot + acc.burn_margin:
            return f"phase {p.name}: a {p.tf - p.t0:.1f} s burn exceeds the stage's propellant"
    return None


def _start(cfg: Config, initial, now) -> str | None:
    t0, r0, v0, m0 = initial
    t, r, v, m = now
    acc = cfg.guidance.acceptance
    dt = float(t0 - t)
    if not (math.isfinite(dt) and abs(dt) <= acc.max_gap):
        return f"the plan starts {dt:+.1f} s from now (at most {acc.max_gap:g} s)"
    dr = float(np.linalg.norm(np.asarray(r0, float) - (np.asarray(r, float) + dt * np.asarray(v, float))))
    dv = float(np.linalg.norm(np.asarray(v0, float) - np.asarray(v, float)))
    mdot_max = stage1_mass_flow(cfg, 1.0)
    if not dr <= acc.position_tol + acc.position_growth * dt**2:
        return f"the plan starts {dr / 1e3:.1f} km from the vehicle"
    if not dv <= acc.velocity_tol + acc.velocity_growth * abs(dt):
        return f"the plan starts {dv:.0f} m/s off the vehicle's velocity"
    if not abs(float(m0) - float(m)) <= acc.mass_tol + mdot_max * abs(dt):
        return f"the plan starts at {float(m0):.1f} kg, the vehicle is {float(m):.1f} kg"
    return None
