"""The guidance cycle driven through the solver process: what the replanner node runs, without ROS.

:class:`ReplanLoop` asks the guidance cycle (:class:`~..core.flight.guidance.GuidanceCycle`) what
to solve, submits it to the solver process (:class:`.solver_process.SolverProcess`, or anything with
its ``submit``/``poll``/``abandon``), and hands the cycle each answer with its latency in sim
seconds; the node only turns messages into calls and outcomes into messages. The cycle decides
what is flown and what the orbit decision is; this module adds the retry policy (issue 14, item 1)
and cadence rules for the graph's long look-ahead:

- **Every failed solve is retried**: a plan that does not verify, a verified plan the vehicle
  would refuse (:func:`vehicle_refusal`: e.g. thrust directions off unit length; counted as a
  failure, so that the plan in force stays the one the vehicle flies), a solve that raised, a solve
  lost with its child (it died) and a hung one (no answer within ``wall_timeout``, the solver's
  own time budget plus ``SOLVE_MARGIN_S``). The cycle counts the failure and keeps the plan in
  force; the next replan is due ``retry_s`` (CycleParams: 1 s of sim time) after the failure,
  periodic or urgent alike, from the newest navigation state.
- **Cold-start fallback**: after ``max_failures`` (CycleParams: 3) failures in a row the retries
  start cold (the configured warm start, not the plan in force) until one succeeds.
- **A fault estimate supersedes the solve in progress**: the solve is abandoned (its child is
  replaced at once by the warm spare; its answer never reaches the cycle) and the replan on the
  new estimate is submitted at the next call.
- **Cadence**: the guidance cycle's own (:class:`~..core.flight.guidance.GuidanceCycle`): no
  periodic replan before the start of the plan in force, at the planned ignition and then at
  the burn's cadence, however the coast's cadence falls.
- **Limits**: retries end where the cycle stops replanning (the final hold before the planned
  orbit-burn end, a flight that is over). A lost or hung child costs at most its solve's
  ``wall_timeout`` and, while the spare is ready, no start-up; when the spare has just been used
  and the new one has not started yet, the next solve also waits out that start-up (bounded by the
  solver process's ``start_timeout_s``). A solve that raises at once is retried at most once per
  ``retry_s`` of sim time, so a persistent failure costs one solve per ``retry_s``.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..core.config.params import Config
from ..core.flight.detection import FaultEstimate
from ..core.flight.guidance import GuidanceCycle, Request, cutoff_energy
from ..core.flight.plan_acceptance import refusal
from ..core.planning.plan import Plan
from .solver_process import SolverUnavailable

COUNTERS = ("submitted", "flown", "held", "failed", "lost", "superseded")


class Solver(Protocol):
    """What the loop needs of a solver (:class:`.solver_process.SolverProcess`)."""

    def submit(self, fault, previous=None) -> None: ...

    def poll(self) -> Any: ...

    def abandon(self) -> None: ...


class GraphCycle(GuidanceCycle):
    """The guidance cycle with this module's retry rule: any lost, failed or timed-out solve is
    re-submitted ``retry_s`` later from the newest state (the cadence rules are the cycle's own,
    the same the ROS-free closed loop and the Monte Carlo fly)."""

    def retry_soon(self, t: float) -> None:
        """A replan failed at sim time ``t``: the next one is due ``retry_s`` later."""
        self._next_due = t + self.params.retry_s


def vehicle_refusal(cfg: Config, plan: Plan) -> str:
    """Why the vehicle would refuse ``plan`` (:mod:`..core.flight.plan_acceptance`, judged at the
    plan's own start), or '': the plan in force must be the one the vehicle flies."""
    f = plan.fault
    start = (f.t, f.r, f.v, f.m)
    return refusal(cfg, plan.phases, start, start) or ""


@dataclass(frozen=True)
class NavState:
    """The navigation state a replan starts from (SI, MCI; t in s since launch)."""

    t: float
    r: np.ndarray
    v: np.ndarray
    m: float
    phase: str


@dataclass(frozen=True)
class Outcome:
    """What one collected solve gave the cycle."""

    request: Request
    plan: Plan | None  # the answer; None when none came (lost, raised)
    flown: bool  # the plan is to be flown (published)
    cutoff_energy: float | None  # the stage-2 cut-off for the flown plan [J/kg]
    decisions: tuple[dict, ...]  # decision changes it made, in order ({t_s, orbit_type, reason})
    failure: str  # why it failed; '' when it did not (flown, or held as a downgrade candidate)
    latency_s: float  # wall seconds from submission to answer


@dataclass
class ReplanLoop:
    cycle: GraphCycle
    solver: Solver
    clock: Callable[[], float] = time.perf_counter  # wall clock of the latencies
    counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTERS, 0))
    _job: tuple[Request, float] | None = None  # (request in work, wall time of its submission)

    @property
    def busy(self) -> bool:
        return self._job is not None

    def on_estimate(self, est: FaultEstimate) -> None:
        """A new fault estimate: the cycle takes it, and a solve in progress is abandoned."""
        self.cycle.on_estimate(est)
        if self._job is not None:
            self.solver.abandon()
            self._job = None
            self.counters["superseded"] += 1

    def submit(self, nav: NavState, look_ahead_s: float) -> Request | None:
        """Submit the replan the cycle wants from ``nav`` with the look-ahead ``look_ahead_s`` [s of
        sim time], if any and if no solve is in progress; the request, or None."""
        if self._job is not None:
            return None
        self.cycle.fixed_latency_s = look_ahead_s
        failed = self.cycle.failed_replans
        try:
            req = self.cycle.request(nav.t, nav.r, nav.v, nav.m, nav.phase)
        except (ArithmeticError, ValueError) as exc:  # a state or estimate the prediction cannot fly
            self.cycle.fail(nav.t, f"no state to plan from: {type(exc).__name__}: {exc}")
            req = None
        if self.cycle.failed_replans > failed:
            self.counters["failed"] += 1
            self.cycle.retry_soon(nav.t)
        if req is None:
            return None
        self.solver.submit(req.fault, req.previous)
        self._job = (req, self.clock())
        self.counters["submitted"] += 1
        return req

    def collect(self, now_s: float) -> Outcome | None:
        """The answer of the solve in progress once it is there, given to the cycle at sim time
        ``now_s`` (its latency in sim seconds is ``now_s`` minus the request's state time); None
        while it runs or when nothing is in progress."""
        if self._job is None:
            return None
        req, t0 = self._job
        plan: Plan | None = None
        reason = ""
        try:
            plan = self.solver.poll()
            if plan is None:
                return None
        except SolverUnavailable as exc:
            reason = f"solve lost: {exc}"
            self.counters["lost"] += 1
        except Exception as exc:  # noqa: BLE001 - InputError or a solver defect: a failed solve, not a dead node
            reason = f"cannot plan: {type(exc).__name__}: {exc}"
        self._job = None
        latency = max(now_s - req.t_s, 0.0)
        n_decisions, failed, held = len(self.cycle.decisions), self.cycle.failed_replans, self.cycle.held
        if plan is not None and plan.verified and (why := vehicle_refusal(self.cycle.cfg, plan)):
            plan, reason = None, f"a plan the vehicle would refuse: {why}"
            self.cycle.latencies_s.append(latency)
        if plan is None:
            self.cycle.fail(req.t_s + latency, reason, req.urgent)
            flown = False
        else:
            flown = self.cycle.receive(req, plan, latency, reason)
        failure = ""
        if self.cycle.failed_replans > failed:
            failure = self.cycle.failures[-1][1]
            self.counters["failed"] += 1
            self.cycle.retry_soon(req.t_s + latency)
        self.counters["flown"] += int(flown)
        self.counters["held"] += self.cycle.held - held
        cut = cutoff_energy(self.cycle.cfg, plan) if flown else None
        return Outcome(req, plan, flown, cut, tuple(self.cycle.decisions[n_decisions:]), failure, self.clock() - t0)
