"""How long the next replan is expected to take, and so how far ahead it must start.

Latencies are kept in *compute seconds* (the wall time of the solve on the computer that runs
it); the caller gives the sim seconds per compute second (the measured real-time factor on the
graph, the compute scale K in the ROS-free loop), so one rule serves a desktop, a flight computer
K times slower and a simulation run faster than real time.

The look-ahead of a replan is ``margin x rate x expected`` (guidance.yaml ``look_ahead``), between
``min_s`` and ``max_s`` of sim time: periodic replans (a few SCP iterations, margin 2.5) and replans
on a new fault estimate (tens, margin 1.2) are measured apart. With one window for both, a loaded
CI machine's 3.3 s fault replan set every later periodic look-ahead to 60 s, and the C flight it
decided cut off at e 0.0019.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config.params import LookAheadParams
from ..planning.plan import Plan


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
    """The compute time to expect of the next replan [s]: the largest of the prior and the last
    ``window`` replans of the same kind; for a replan on a new fault estimate, also the last
    ``window`` replans scaled to ``fault_replan_iterations`` (it sizes the first fault replan on the
    machine's current speed: with the prior alone, a case-2 fault plan of 25 iterations arrived
    14 s of sim time after its start and B was lost)."""
    same = [s.compute_s for s in history if s.urgent == urgent][-p.window :]
    expected = max([p.prior_s] + same)
    if urgent:
        expected = max([expected] + [s.scaled_to(p.fault_replan_iterations) for s in history[-p.window :]])
    return expected


def look_ahead(p: LookAheadParams, history: list[Solved], urgent: bool, rate: float) -> float:
    """The look-ahead [s of sim time] of the next replan at ``rate`` sim seconds per compute second."""
    margin = p.margin_fault if urgent else p.margin_periodic
    return min(max(p.min_s, margin * rate * expected_compute(p, history, urgent)), p.max_s)
