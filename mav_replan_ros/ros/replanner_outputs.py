"""What the replanner node sends: each outcome of the guidance cycle as signed messages.

A flown plan goes out on mav/plan (signed with the plan key, with its stage-2 cut-off energy) and
its decision changes on mav/decision (signed, each with its sequence); a plan in force stretched
to a new fault estimate (:mod:`...core.planning.stretched_plan`) goes out as a plan of its own,
status ``stretched`` and not verified, with no decision; a failed or held replan is reported on
/diagnostics. A mixin of :class:`.nodes.replanner.ReplannerNode`, whose fields it uses.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from ..core.flight.cycle import Outcome
from ..core.planning.plan import Plan
from ..runtime.replan_loop import ReplanLoop
from . import conversions as cv
from .provenance import sign


class ReplannerOutputs:
    """The node's publishers and counters it sends with (set up by the node)."""

    loop: ReplanLoop
    plan_id: int
    plan: Plan | None
    plan_from_t: float | None
    plan_key: bytes
    splits: deque[dict]
    counters: dict[str, int]
    pub_plan: Any
    pub_dec: Any
    sign_decision: Callable
    now_s: Callable[[], float]
    get_logger: Callable
    get_fully_qualified_name: Callable[[], str]
    _diag: Callable[[int, str], None]

    @property
    def sim_rate(self) -> float | None:  # the node's measured sim rate
        raise NotImplementedError

    def _publish(self, out: Outcome) -> None:
        """What a call of the cycle did, as messages: a failure, a held replan, a flown plan, decisions."""
        if out.plan is not None and out.request is not None:
            self.splits.append(out.plan.extra.get("timing", {}))
        cyc = self.loop.cycle
        plan = out.plan
        if out.failure:
            self._diag(
                2, f"replan failed: {out.failure}; plan {self.plan_id} stays in force, retried from the newest state"
            )
        if not out.flown:
            self._publish_decisions(out.decisions, None)
            if out.held and plan is not None:
                self._diag(
                    1,
                    f"replan reaches {plan.orbit_type}, worse than the decided {cyc.decided}: "
                    "held until the next replan confirms it",
                )
            return
        if plan is None:
            return  # a flown outcome carries its plan
        if out.request is None:  # the plan in force stretched to a new fault estimate
            self._send(plan, plan.fault.t, out.cutoff_energy)
            self._diag(0, f"plan {self.plan_id}: plan in force stretched to the fault estimate, until the replan")
            return
        self.plan = plan
        self.plan_from_t = out.request.t_s
        self._send(plan, out.request.t_s, out.cutoff_energy)
        self._publish_decisions(out.decisions, plan)
        fs = plan.fault
        self.get_logger().info(
            f"plan {self.plan_id}: {plan.orbit_type} from the {fs.phase}, {plan.iterations} iterations, "
            f"{plan.solve_time:.3f} s, starts at {fs.t:.2f} s (planned at {out.request.t_s:.2f} s, "
            f"look-ahead {out.request.look_ahead_s:.2f} s at sim rate {self.sim_rate or float('nan'):.1f})"
        )
        self._diag(0, f"plan {self.plan_id} published ({plan.orbit_type}; decided {cyc.decided})")

    def _send(self, plan: Plan, from_s: float, cutoff: float | None) -> None:
        """Sign and publish ``plan`` (planned from sim time ``from_s``) as the next plan id."""
        self.plan_id += 1
        self.pub_plan.publish(
            sign(
                cv.plan_msg(plan, self.plan_id, max(self.now_s(), from_s), cutoff),
                self.plan_key,
                self.get_fully_qualified_name(),
            )
        )
        self.counters["published"] += 1

    def _publish_decisions(self, decisions: tuple[dict, ...], plan: Plan | None) -> None:
        for d in decisions:
            self.pub_dec.publish(
                self.sign_decision(cv.decision_msg(d["orbit_type"], self.plan_id, d["t_s"], d["reason"], plan))
            )
            self.counters["decisions"] += 1
            self.get_logger().info(f"decision {d['orbit_type']} at {d['t_s']:.2f} s: {d['reason']}")
