"""How long the next replan is expected to take, and so how far ahead it must start.

Latencies are kept in *compute seconds* (the wall time of the solve on the computer that runs
it); the caller gives the sim seconds per compute second (the measured real-time factor on the
graph, the compute scale K in the ROS-free loop), so one rule serves a desktop, a flight computer
K times slower and a simulation run faster than real time.

The look-ahead of a replan is ``margin x rate x expected`` (guidance.yaml ``look_ahead``), between
``min_s`` and ``max_s`` of sim time: periodic replans (a few SCP iterations) and replans on a new
fault estimate (more) are measured apart. With one window for both, a loaded CI machine's 3.3 s
fault replan set every later periodic look-ahead to 60 s, and the C flight it decided cut off at
e 0.0019.

Before a flight the replanner times one replan of each kind (:func:`warm_up`), so the first
look-aheads are sized on this computer, not on the prior. With the 0.6 s prior alone, at K = 30
every first fault replan before the first periodic one started 21.6 s ahead and the first
periodic one 45 s ahead (its margin then 2.5), where the solves took 0.01-0.05 s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config.params import Config, LookAheadParams
from ..planning.plan import Plan
from ..scp.problem import FaultState


@dataclass(frozen=True)
class Solved:
    """One answered replan, as the latency rule needs it."""

    compute_s: float  # its compute time [s]
    iterations: int
    iterating_s: float  # of which the SCP iterations' build and conic solves [s]
    urgent: bool  # it answered a new fault estimate

    @classmethod
    def of(cls, plan: Plan, compute_s: float, urgent: bool) -> Solved:
        t = plan.extra.get("timing", {})
        return cls(
            compute_s,
            int(plan.iterations),
            min(float(t.get("build_s", 0.0) + t.get("conic_s", 0.0)), compute_s),
            urgent,
        )

    def scaled_to(self, iterations: int) -> float:
        """This replan's compute time had it taken ``iterations`` SCP iterations."""
        per_iteration = self.iterating_s / self.iterations if self.iterations > 0 else 0.0
        return self.compute_s - self.iterating_s + iterations * per_iteration


def expected_compute(p: LookAheadParams, history: list[Solved], urgent: bool) -> float:
    """The compute time to expect of the next replan [s]: the largest of the last ``window``
    replans of the same kind; for a replan on a new fault estimate, also of the last ``window``
    replans scaled to ``fault_replan_iterations`` (it sizes a fault replan on the machine's current
    speed: with the prior alone, a case-2 fault plan of 25 iterations arrived 14 s of sim time
    after its start and B was lost). The prior when nothing has been measured."""
    measured = [s.compute_s for s in history if s.urgent == urgent][-p.window :]
    if urgent:
        measured += [s.scaled_to(p.fault_replan_iterations) for s in history[-p.window :]]
    return max(measured) if measured else p.prior_s


def look_ahead(p: LookAheadParams, history: list[Solved], urgent: bool, rate: float) -> float:
    """The look-ahead [s of sim time] of the next replan at ``rate`` sim seconds per compute second."""
    margin = p.margin_fault if urgent else p.margin_periodic
    return min(max(p.min_s, margin * rate * expected_compute(p, history, urgent)), p.max_s)


def warm_up(
    cfg: Config, solve: Callable, clock: Callable[[], float] = time.perf_counter
) -> list[tuple[Plan, float, bool]]:
    """The first replans of a flight, solved and timed before it: paper case 2's state at its fault
    time without the fault (a periodic replan, from the nominal ascent), then with the fault, warm
    from that plan (a fault replan). ``solve(fault, previous)`` is the replanner's. Returns (plan,
    compute time [s], urgent) of each that gave a plan, in order (a solve that raises ends the
    warm-up: the prior stands for what was not measured). Here: 5 iterations in 45-52 ms (A),
    then 9 in 62 ms (B)."""
    c = cfg.cases[2]
    out: list[tuple[Plan, float, bool]] = []
    previous = None
    for eta in (1.0, c.eta):
        t0 = clock()
        try:
            plan = solve(FaultState(c.t_fail, np.array(c.r, float), np.array(c.v, float), c.m, eta, c.t_fail), previous)
        except (RuntimeError, ValueError, ArithmeticError):
            break
        out.append((plan, clock() - t0, eta < 1.0))
        previous = plan
    return out
