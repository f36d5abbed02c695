"""The Replan action (``mav_replan_msgs/action/Replan`` on ``mav/replan``): one replan on request,
for a simulator of the caller's own. Served by the replanner node beside its
topic-driven guidance cycle, on the same solver process.

Rules:

- One goal at a time. A new goal pre-empts the running one: its solve is abandoned (the solver
  child is replaced by the warm spare) and it ends aborted with status ``preempted``.
- A cancel request is accepted; the solve is abandoned and the goal ends canceled.
- The solver is shared with the guidance cycle: a goal waits for a cycle solve in progress to end
  (at most the solve deadline), and the cycle submits nothing while a goal is solved.
- A goal that no replan can start from (a state or fault outside the node's input checks, an
  unknown warm start) ends aborted with status ``rejected`` and the reason, without a solve.
- Feedback: each SCP iteration's count, merit and trust radii, as the solver child reports them.
- Result: the verified plan (signed like mav/plan's, with its energy cut-off) and its decision,
  or the failure's status and reason; ``latency_s`` from acceptance to the answer.
- Warm starts: the goal's ``warm_start``, or the node's; ``previous`` starts from this server's
  last verified plan (the natural guess when the caller replans periodically).

Nothing here blocks the executor: the goal is accepted and held while :meth:`ReplanAction.step`
(called from the node's 50 Hz cycle timer) submits, polls and publishes feedback. Only when the
answer is there is ``execute`` called, and its callback sets the terminal state at once. So a goal
reads ACCEPTED while it is solved and EXECUTING only for that last moment. (An ``async`` execute
callback awaiting the answer would make rclpy's executor spin: it resumes pending tasks on every
pass instead of waiting.)
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from mav_replan_msgs.action import Replan
from rclpy.action import ActionServer, CancelResponse, GoalResponse

from ..core.errors import InputError
from ..core.flight.decision_rules import cutoff_energy, orbit_text
from ..core.flight.plan_acceptance import plan_refusal
from ..core.planning.warmstart import WARM_STARTS
from ..runtime.solver_process import SolverUnavailable
from . import conversions as cv
from .provenance import sign

ACTION = "mav/replan"  # relative: in the replanner's namespace
WARM_START_CHOICES = ("",) + WARM_STARTS + ("previous",)


@dataclass
class _Goal:
    handle: Any  # rclpy ServerGoalHandle
    seq: int
    accepted_at: float  # wall [s]
    fault: object = None  # the FaultState; None when rejected
    warm_start: str = ""
    previous: object = None  # the plan to start from ("previous")
    submitted: bool = False
    result: Replan.Result | None = None  # set when the goal is over
    outcome: str = ""  # "succeed" | "abort" | "canceled"
    fed: tuple | None = None  # the last progress published


class ReplanAction:
    """The action server of ``node`` (a ReplannerNode: its ``cfg``, ``solver``, ``loop``,
    ``plan_key``, ``group``, ``get_fully_qualified_name`` and logger)."""

    def __init__(self, node):
        self.node = node
        self.goal: _Goal | None = None
        self.last_plan = None  # this server's last verified plan ("previous")
        self.count = 0
        self._finishing: dict[int, _Goal] = {}  # goals over, until their execute callback has run
        self.counters = {"goals": 0, "succeeded": 0, "failed": 0, "canceled": 0, "preempted": 0, "rejected": 0}
        self.server = ActionServer(
            node,
            Replan,
            ACTION,
            execute_callback=self._finish,
            goal_callback=lambda goal: GoalResponse.ACCEPT,
            handle_accepted_callback=self._accepted,
            cancel_callback=lambda handle: CancelResponse.ACCEPT,
            callback_group=node.group,
        )

    @property
    def goal_pending(self) -> bool:
        """A goal holds the solver or waits for it (accepted and not over)."""
        return self.goal is not None and self.goal.result is None

    # -- goals in
    def _accepted(self, handle) -> None:
        if self.goal is not None and self.goal.result is None:
            self._end(self.goal, "abort", "preempted", "pre-empted by a newer goal")
        self.count += 1
        self.counters["goals"] += 1
        g = _Goal(handle, self.count, time.perf_counter())
        try:
            g.fault = cv.fault_state_from_goal(handle.request, self.node.cfg)
            g.warm_start = str(handle.request.warm_start)
            if g.warm_start not in WARM_START_CHOICES:
                raise InputError(
                    f"unknown warm start {g.warm_start!r} (one of "
                    f"{', '.join(c or repr('') for c in WARM_START_CHOICES)})"
                )
        except InputError as exc:
            self._end(g, "abort", "rejected", str(exc))
        self.goal = g

    # -- the cycle's timer
    def step(self) -> None:
        """Drive the goal: abandon it when cancel is asked, submit it when the solver is free,
        publish its progress, take its answer."""
        g = self.goal
        if g is None or g.result is not None:
            return
        if g.handle.is_cancel_requested:
            self._end(g, "canceled", "canceled", "canceled by the client")
            return
        if not g.submitted:
            if not self.node.loop.busy:
                self._submit(g)
            return
        if (p := self.node.solver.progress) is not None and p != g.fed:
            g.fed = p
            g.handle.publish_feedback(
                Replan.Feedback(iteration=int(p[0]), merit=p[1], trust_radius_u=p[2], trust_radius_t_s=p[3])
            )
        try:
            plan = self.node.solver.poll()
        except SolverUnavailable as exc:
            self._end(g, "abort", "lost", f"solve lost: {exc}")
            return
        except Exception as exc:  # noqa: BLE001 - InputError or a solver defect: a failed goal, not a dead node
            self._end(g, "abort", "failed", f"cannot plan: {type(exc).__name__}: {exc}")
            return
        if plan is not None:
            self._answer(g, plan)

    def _submit(self, g: _Goal) -> None:
        previous = self.last_plan if g.warm_start == "previous" else None
        ws = "" if g.warm_start == "previous" else g.warm_start
        self.node.solver.submit(g.fault, previous, progress=True, warm_start=ws)
        g.submitted = True

    def _answer(self, g: _Goal, plan) -> None:
        why = plan_refusal(self.node.cfg, plan) if plan.verified else ""
        cut = cutoff_energy(self.node.cfg, plan)
        msg = sign(
            cv.plan_msg(plan, g.seq, plan.fault.t, cut), self.node.plan_key, self.node.get_fully_qualified_name()
        )
        reason = f"reaches {plan.orbit_type}: {orbit_text(plan)}"
        ok = plan.verified and not why
        if ok:
            self.last_plan = plan
        elif why:
            reason = f"a plan the vehicle would refuse: {why}"
        elif not plan.verified:
            reason = f"plan not verified ({plan.status}: {plan.message})"
        g.result = Replan.Result(
            success=bool(ok),
            status=plan.status,
            reason=reason,
            plan=msg,
            decision=cv.decision_msg(plan.orbit_type, g.seq, plan.fault.t, reason, plan),
        )
        self._end(g, "succeed" if ok else "abort", plan.status, reason)

    def _end(self, g: _Goal, outcome: str, status: str, reason: str) -> None:
        """The goal is over: its solve abandoned if it holds one, its result set, execute called."""
        if g.submitted and g.result is None:
            self.node.solver.abandon()
        if g.result is None:
            g.result = Replan.Result(success=False, status=status, reason=reason)
        g.result.latency_s = time.perf_counter() - g.accepted_at
        g.outcome = outcome
        key = {"succeed": "succeeded", "canceled": "canceled"}.get(outcome) or (
            {"preempted": "preempted", "rejected": "rejected"}.get(status, "failed")
        )
        self.counters[key] += 1
        text = f"replan goal {g.seq}: {outcome} ({status}: {reason}), {g.result.latency_s:.3f} s"
        if outcome == "succeed":
            self.node.get_logger().info(text)
        else:
            self.node.get_logger().warning(text)
        self._finishing[id(g.handle)] = g
        g.handle.execute(self._finish)

    def _finish(self, handle):
        """The execute callback: the terminal state of the goal, at once (its result is ready)."""
        g = self._finishing.pop(id(handle))
        {"succeed": handle.succeed, "canceled": handle.canceled}.get(g.outcome, handle.abort)()
        return g.result
