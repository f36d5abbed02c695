"""The plan in force as the warm start of the next replan, from any later flight state.

A periodic replan starts from a state the vehicle reached flying the plan in force (or close to
it), so that plan is the natural initial guess: its thrust directions resampled at the new
replan's CGL nodes, its phase end times kept (made feasible for the new problem, eq. 13). From a
state in the stage-1 burn the ascent directions are read on [now, the plan's burn-out]; from the
coast the coast end is the planned ignition; from the stage-2 burn the directions are read on
[now, cut-off].

A replan on a new fault estimate changes a stage's mass flow, so the plan in force's burns are
stretched to it: the same directions over the new problem's stage-1 burn-out (fixed by the
propellant, eq. 13), and the rest of the stage-2 burn lasting the same propellant at the new flow.
``benchmarks/fault_replan_guess.py`` measures it on the fault replans of faulted Monte Carlo
flights (``fault_replan_guess.json``); shifting the coast's end with the burn-out as well cost
iterations there (median 8 against 4-5) and is not done.
"""

from __future__ import annotations

from ..mcpi.chebyshev import ChebOps
from ..scp.guess import Guess
from ..scp.problem import PhaseSetup
from .burn_phase import BurnPhase, node_times
from .plan import Plan
from .warmstart import feasible_times


def _phase(phases: list[BurnPhase], name: str) -> BurnPhase:
    for ph in phases:
        if ph.name == name:
            return ph
    raise ValueError(f"the previous plan has no {name} phase to warm-start from (it flies {[p.name for p in phases]})")


def guess_from_plan(prev: Plan, ps: PhaseSetup, ops: ChebOps, stretch: bool = True) -> Guess:
    """Warm start from ``prev`` for the replan ``ps``: :func:`guess_from_phases` of its phases."""
    return guess_from_phases(prev.phases, ps, ops, stretch)


def guess_from_phases(phases: list[BurnPhase], ps: PhaseSetup, ops: ChebOps, stretch: bool = True) -> Guess:
    """Warm start from the phases of the plan in force (a replanned plan, or the nominal ascent
    before any replan) for the replan ``ps``: their directions at the new nodes, their phase end
    times (a ``close`` guess), the burns stretched to the new mass flows (``stretch`` False: as
    planned, the comparison of ``benchmarks/fault_replan_guess.py``). ``phases`` must hold every
    phase ``ps`` flies (a plan made from an earlier state does); ValueError otherwise."""
    sc, t0 = ps.scale, ps.fault.t
    tau = ops.tau
    orb = _phase(phases, "orbit")
    k = orb.mdot / ps.mdot3_kg_s if stretch and ps.mdot3_kg_s > 0.0 else 1.0  # the same propellant at the new flow
    u1 = None
    if "ascent" in ps.phases:  # the plan's directions up to its burn-out, over the new burn
        ascent = _phase(phases, "ascent")
        u1 = ascent.direction(node_times(t0, ascent.tf if stretch else t0 + ps.t1 * sc.time, tau))
    if "coast" in ps.phases:
        burn = k * (orb.tf - orb.t0)
        t2, t3 = feasible_times(ps, (_phase(phases, "coast").tf - t0) / sc.time, burn / sc.time)
        u3 = orb.direction(node_times(orb.t0, orb.tf, tau))
    else:  # the burn is under way: what is left of it, from now
        t2, t3 = feasible_times(ps, 0.0, k * max(orb.tf - t0, 0.0) / sc.time)
        u3 = orb.direction(node_times(t0, orb.tf, tau))
    return Guess(u1=u1, u3=u3, t2=t2, t3=t3, close=True)
