"""The plan in force as the warm start of the next replan, from any later flight state.

A periodic replan starts from a state the vehicle reached flying the plan in force (or close to
it), so that plan is the natural initial guess: its thrust directions resampled at the new
replan's CGL nodes, its phase end times kept (made feasible for the new problem, eq. 13). From a
state in the stage-1 burn the ascent directions are read on [now, burn-out]; from the coast the
coast end is the planned ignition; from the stage-2 burn the directions are read on [now, cut-off].
"""

from __future__ import annotations

from ..mcpi.chebyshev import ChebOps
from ..scp.guess import Guess
from ..scp.problem import PhaseSetup
from .plan import Plan
from .reintegration import BurnPhase, node_times
from .warmstart import feasible_times


def _phase(phases: list[BurnPhase], name: str) -> BurnPhase:
    for ph in phases:
        if ph.name == name:
            return ph
    raise ValueError(f"the previous plan has no {name} phase to warm-start from (it flies {[p.name for p in phases]})")


def guess_from_plan(prev: Plan, ps: PhaseSetup, ops: ChebOps) -> Guess:
    """Warm start from ``prev`` for the replan ``ps``: :func:`guess_from_phases` of its phases."""
    return guess_from_phases(prev.phases, ps, ops)


def guess_from_phases(phases: list[BurnPhase], ps: PhaseSetup, ops: ChebOps) -> Guess:
    """Warm start from the phases of the plan in force (a replanned plan, or the nominal ascent
    before any replan) for the replan ``ps``: their directions at the new nodes, their phase end
    times (a ``close`` guess). ``phases`` must hold every phase ``ps`` flies (a plan made from an
    earlier state does); ValueError otherwise."""
    sc, t0 = ps.scale, ps.fault.t
    tau = ops.tau
    orb = _phase(phases, "orbit")
    u1 = None
    if "ascent" in ps.phases:
        u1 = _phase(phases, "ascent").direction(node_times(t0, t0 + ps.t1 * sc.time, tau))
    if "coast" in ps.phases:
        t2, t3 = feasible_times(ps, (_phase(phases, "coast").tf - t0) / sc.time, (orb.tf - orb.t0) / sc.time)
        u3 = orb.direction(node_times(orb.t0, orb.tf, tau))
    else:  # the burn is under way: what is left of it, from now
        t2, t3 = feasible_times(ps, 0.0, (orb.tf - t0) / sc.time)
        u3 = orb.direction(node_times(t0, orb.tf, tau))
    return Guess(u1=u1, u3=u3, t2=t2, t3=t3, close=True)
