"""The guidance cycle driven through the solver process: what the replanner node runs, without ROS.

:class:`ReplanLoop` asks the guidance cycle (:class:`~..core.flight.cycle.GuidanceCycle`, the one
owner of every rule: cadence, look-ahead, retries, the cold-start fallback, refusal of a plan the
vehicle would not fly, decisions, the final hold, D after no verified plan) what to solve,
submits it to the solver process (:class:`.solver_process.SolverProcess`, or anything with its
``submit``/``poll``/``abandon``), and hands the cycle each answer. It adds only what a separate
solver process brings:

- **a lost or hung solve** (the child died, or gave no answer within its deadline) is an answer
  with no plan: the cycle counts it as a failure and retries it;
- **a fault estimate supersedes the solve in progress**: the solve is abandoned (its child is
  replaced at once by the warm spare; its answer never reaches the cycle) and the replan on the
  new estimate is submitted at the next call;
- counters of the transport (submitted, lost, superseded) beside the cycle's own;
- **a compute scale** K (``compute_scale``; None: off): an answer reaches the cycle no earlier than
  the request's state time plus K x its measured compute time, in sim seconds, as on a flight
  computer K x slower (the ROS-free loop's rule, :func:`..core.flight.closed_loop.solve_in_process`).
  Until then the loop holds it and stays busy. It can only add delay: a graph at a real-time factor
  above K already takes longer (``mav-replan launch`` refuses that pairing). On a lockstep graph
  (``lockstep``, :mod:`.lockstep`) the vehicle's time stands still while a solve runs, so the
  look-ahead is sized at K sim seconds per compute second, whatever the states' measured rate.

Limits: a lost or hung child costs at most its solve's deadline and, while the spare is ready, no
start-up; a solve that waited for a child's start-up (no spare was ready) hands the cycle its
compute time without that wait, which is no latency to expect of the next replan; a solve that
raises at once is retried at most once per ``retry_s`` of sim time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..core.flight.cycle import GuidanceCycle, Outcome, Request
from ..core.flight.detection import FaultEstimate
from ..core.planning.plan import Plan
from .solver_process import SolverUnavailable

COUNTERS = ("submitted", "lost", "superseded")


class Solver(Protocol):
    """What the loop needs of a solver (:class:`.solver_process.SolverProcess`)."""

    def submit(self, fault, previous=None) -> None: ...

    def poll(self) -> Any: ...

    def abandon(self) -> None: ...

    # how long the last answered solve waited for its child's start-up [s] (not compute: left out of
    # the latency the look-ahead learns from); a solver without one reads as 0
    startup_s: float


@dataclass(frozen=True)
class NavState:
    """The navigation state a replan starts from (SI, MCI; t in s since launch)."""

    t: float
    r: np.ndarray
    v: np.ndarray
    m: float
    phase: str


@dataclass
class ReplanLoop:
    cycle: GuidanceCycle
    solver: Solver
    clock: Callable[[], float] = time.perf_counter  # the compute clock of the latencies
    counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(COUNTERS, 0))
    compute_scale: float | None = (
        None  # an answer takes effect K x its compute time after its request (None: when it comes)
    )
    lockstep: bool = False  # the simulator holds its clock while a solve runs (runtime/lockstep.py)
    _job: tuple[Request, float] | None = None  # (request in work, compute-clock time of its submission)
    _held: tuple[Request, Plan | None, float, str] | None = None  # an answer waiting for its sim time (compute scale)

    @property
    def busy(self) -> bool:
        return self._job is not None or self._held is not None

    @property
    def solving(self) -> bool:
        """A solve is in progress (its answer has not come)."""
        return self._job is not None

    @property
    def answer_due_s(self) -> float | None:
        """The sim time a held answer takes effect (compute scale), else None."""
        if self._held is None or self.compute_scale is None:
            return None
        return self._held[0].t_s + self.compute_scale * self._held[2]

    def rate(self, sim_rate: float) -> float:
        """Sim seconds per compute second of a replan: on a lockstep graph the compute scale's;
        else the compute scale's or the graph's own ``sim_rate``, the larger (or no scale set)."""
        if self.compute_scale is None:
            return sim_rate
        return self.compute_scale if self.lockstep else max(self.compute_scale, sim_rate)

    def on_estimate(self, est: FaultEstimate) -> Outcome | None:
        """A new fault estimate: the cycle takes it (its outcome: the plan in force stretched to it,
        to send the vehicle now; None: none), and a solve in progress is abandoned."""
        out = self.cycle.on_estimate(est)
        if self.busy:
            self.solver.abandon()  # nothing to do when the answer is already held
            self._job = self._held = None
            self.counters["superseded"] += 1
        return out

    def submit(self, nav: NavState, rate: float = 1.0) -> Request | Outcome | None:
        """Submit the replan the cycle wants from ``nav`` at ``rate`` sim seconds per compute
        second, if no solve is in progress: the request; the cycle's :class:`Outcome` when the
        call failed a replan or decided; None when nothing is due."""
        if self.busy:
            return None
        req = self.cycle.request(nav.t, nav.r, nav.v, nav.m, nav.phase, rate)
        if isinstance(req, Request):
            self.solver.submit(req.fault, req.previous)
            self._job = (req, self.clock())
            self.counters["submitted"] += 1
        return req

    def collect(self, now_s: float) -> Outcome | None:
        """The answer of the solve in progress once it is there (and, with a compute scale, once
        ``now_s`` has reached its sim time), given to the cycle at sim time ``now_s``; None while it
        runs or waits, or when nothing is in progress."""
        if self._held is None:
            if self._job is None or (answer := self._answer(*self._job)) is None:
                return None
            self._held, self._job = answer, None
        req, plan, compute, reason = self._held
        if (due := self.answer_due_s) is not None and now_s < due - 1e-9:
            return None
        self._held = None
        return self.cycle.receive(req, plan, max(now_s, req.t_s), compute, reason)

    def _answer(self, req: Request, t0: float) -> tuple[Request, Plan | None, float, str] | None:
        """(request, plan or None, compute seconds, why no plan) of the solve of ``req`` submitted at
        compute-clock time ``t0``, once it answered; None while it runs."""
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
        compute = self.clock() - t0 - (getattr(self.solver, "startup_s", 0.0) if plan is not None else 0.0)
        return req, plan, max(compute, 0.0), reason
