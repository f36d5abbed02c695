"""The plan in force stretched to a new thrust: what the vehicle flies while the fault replan computes.

A thrust drop leaves a stage's propellant but slows its flow, so the burn lasts longer; flown on
its own clock the plan in force pitches over too early for the slower vehicle. Stretched, the
rest of the burn keeps its directions over the longer burn: the direction planned for the time
t_plan flies at now + k (t_plan - now), with k the planned thrust over the new one (the same
propellant at the lower flow, as :func:`.previous_plan.guess_from_phases` stretches its warm
start). A coast after a stretched stage-1 burn starts at the new burn-out and keeps its planned
end (the planned ignition) where that is later, else the orbit burn moves with the burn-out; the
other phases are kept as planned.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..mcpi.chebyshev import cgl_nodes
from ..scp.problem import FaultState
from .burn_phase import BurnPhase, node_times
from .plan import Plan

STRETCHED = "stretched"  # the status of a stretched plan: flown by the vehicle though not verified


def stretched_burn(phase: BurnPhase, now: float, k: float) -> BurnPhase:
    """The rest of ``phase`` from ``now`` lasting ``k`` times as long, its directions stretched
    in time to match (the same node count); ``phase`` itself when k <= 1 or it is a coast."""
    if phase.u is None or k <= 1.0:
        return phase
    start = max(now, phase.t0)
    tf = start + k * max(phase.tf - start, 0.0)
    tau = cgl_nodes(len(phase.u) - 1)
    planned = start + (node_times(start, tf, tau) - start) / k  # the plan's time of each new node
    return replace(phase, t0=start, tf=tf, u=phase.direction(planned), thrust=phase.thrust / k, mdot=phase.mdot / k)


def stretched_phases(phases: list[BurnPhase], now: float, stage: int, k: float) -> list[BurnPhase] | None:
    """``phases`` (the plan in force) with the rest of ``stage``'s burn stretched by ``k`` from
    ``now`` (stage 1: the ascent, stage 2: the orbit burn); None when that burn is not under way
    (already ended, or not in ``phases``)."""
    name = "ascent" if stage == 1 else "orbit"
    if not any(p.name == name and p.tf > now for p in phases):
        return None
    out: list[BurnPhase] = []
    burn_out, shift = None, 0.0
    for p in phases:
        if p.name == name and p.tf > now:
            p = stretched_burn(p, now, k)
            burn_out = p.tf if name == "ascent" else None
        elif p.name == "coast" and burn_out is not None:
            shift = max(burn_out - p.tf, 0.0)  # a burn-out after the planned ignition delays the orbit burn
            p = replace(p, t0=burn_out, tf=p.tf + shift)
        elif shift > 0.0:
            p = replace(p, t0=p.t0 + shift, tf=p.tf + shift)
        out.append(p)
    return out


def stretched_plan(base: Plan | None, phases: list[BurnPhase], start: FaultState, orbit_type: str, g0: float) -> Plan:
    """The stretched ``phases`` as a plan to send the vehicle, from ``start`` (the navigation state
    at the declaration, with the new thrust fractions): status ``stretched``, not verified (nothing was
    solved or reintegrated); its prediction is ``base``'s, the plan it stretches (NaN without one:
    the nominal ascent has none)."""
    final = np.full(7, np.nan) if base is None else base.final
    return Plan(
        method="stretch",
        orbit_type=orbit_type,
        converged=False,
        verified=False,
        iterations=0,
        solve_time=0.0,
        fault=start,
        phases=phases,
        final=final,
        final_orbit=None if base is None else base.final_orbit,
        verification=None,
        status=STRETCHED,
        g0=g0,
        message="the plan in force stretched to a new fault estimate, flown until the replan answers",
    )
