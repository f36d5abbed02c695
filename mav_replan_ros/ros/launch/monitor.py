"""The launcher's own node: injects the scenario's fault and records what the graph says (every
fault event of the run's detector, plan, decision and diagnostic, the achieved orbit and whether it
reached the decided type). A fault event that does not verify under the run's key (an outsider's)
is kept apart, in ``refused_fault_events``; the detector's repeats of a declaration are counted
(``fault_repeats``), not kept again. "Reached" is judged against authentic decisions only: a
decision not signed with the run's key by the replanner (``REPLANNER``), or an exact replay of
one, is kept apart in ``refused_decisions``. The injection it publishes is signed.

Its topics are relative: under a namespace it watches that vehicle's graph only, and of the shared
/diagnostics it keeps the statuses of its own namespace's nodes."""

from __future__ import annotations

import time

from .. import names
from ..intake import Intake
from ..provenance import Signer
from .messages import msg_dict
from .result import RunResult
from .scenario import GraphScenario

REPLANNER = "mav_replanner"  # the run's replanner, in the monitor's namespace
DECISION_WINDOW_S = 1e9  # decisions are latched: one of any age of this run's is taken once


class Monitor:
    """An in-process node that injects the scenario's fault and collects what the graph says."""

    def __init__(self, node, sc: GraphScenario, result: RunResult, key: bytes = b""):
        from .. import topics as T

        self.node, self.sc, self.r = node, sc, result
        self.injected = False
        self.done = False
        self.t_sim = 0.0
        from ...core.config.params import load_config

        self.cfg = load_config()
        self.g0 = self.cfg.mars.g0
        self.key = key  # the run's key (the launcher's: it drew it)
        self.decision_intake = Intake(
            key, (names.resolve(REPLANNER, node.get_namespace()),), DECISION_WINDOW_S, "the replanner"
        )
        self.mine = names.resolve("", node.get_namespace()).strip(
            "/"
        )  # a diagnostic status of this run's nodes is named "<it>/<node>"
        self.sign_injection = Signer(key, node.get_fully_qualified_name())
        self.pub_inject = node.create_publisher(T.TOPICS[T.INJECT][1], T.INJECT, T.TOPICS[T.INJECT][2])
        from ..qos import LATEST, RECORD_IN

        node.create_subscription(T.TOPICS[T.STATE][1], T.STATE, self.on_state, LATEST)
        self.timer = node.create_timer(0.01, self.maybe_inject)
        node.create_subscription(T.TOPICS[T.FAULT][1], T.FAULT, self.on_fault, T.TOPICS[T.FAULT][2])
        node.create_subscription(T.TOPICS[T.PLAN][1], T.PLAN, self.on_plan, RECORD_IN)
        node.create_subscription(T.TOPICS[T.DECISION][1], T.DECISION, self.on_decision, RECORD_IN)
        node.create_subscription(T.TOPICS[T.ACHIEVED][1], T.ACHIEVED, self.on_achieved, T.TOPICS[T.ACHIEVED][2])
        node.create_subscription(
            T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, self.on_diagnostics, T.TOPICS[T.DIAGNOSTICS][2]
        )

    def on_diagnostics(self, m) -> None:
        """The statuses of this run's nodes (/diagnostics is shared by every vehicle on the domain)."""
        mine = [st for st in m.status if st.name.rpartition("/")[0] == self.mine]
        if mine:
            m.status = mine
            self.r.diagnostics.append(msg_dict(m))

    def on_state(self, m) -> None:
        self.r.final_phase = m.phase
        self.r.flown.append((float(m.t_s), list(m.thrust_direction)))
        self.t_sim = float(m.t_s)

    def finished(self) -> bool:
        """The scenario's end: orbit insertion/impact, or (short scenario) the first plan made
        with the fault estimate flown for 3 s of sim time (from its start, or its arrival if later)."""
        if self.done:
            return True
        k = self.r.first_fault_plan()
        if not self.sc.stop_after_decision or k is None:
            return False
        return self.t_sim >= max(self.r.plans[k]["initial_time_s"], self.r.plan_received_sim_s[k]) + 3.0

    def maybe_inject(self) -> None:
        """Publish the scenario's injection (a future sim time) once the simulator listens."""
        profile = self.sc.fault_profile()
        if self.injected or profile is None:
            self.timer.cancel()  # nothing (more) to inject: no wake-ups 100 times a second for the flight
            return
        if self.pub_inject.get_subscription_count() < 1:
            return
        from ..conversions import injection_msg, sim_time

        m = injection_msg(profile)
        m.header.stamp = sim_time(self.t_sim)
        self.pub_inject.publish(self.sign_injection(m))
        self.injected = True
        self.timer.cancel()

    def on_fault(self, m) -> None:
        from ..provenance import authentic

        if not authentic(m, self.key):
            self.r.refused_fault_events.append(msg_dict(m))
            return
        if any(
            e["sequence"] == m.sequence and e["detection_time_s"] == m.detection_time_s
            for e in self.r.fault_events[-3:]
        ):
            self.r.fault_repeats += 1  # the detector's repeat of a declaration already kept
            return
        self.r.fault_events.append(msg_dict(m))
        if self.r.fault_wall is None:
            self.r.fault_wall = time.perf_counter()

    def on_plan(self, m) -> None:
        if m.plan_id > 0:
            from ..conversions import phases_from_msg

            self.r.plan_phases[int(m.plan_id)] = phases_from_msg(m, self.g0)
            self.r.plan_received_sim_s.append(self.t_sim)
            d = msg_dict(m)
            d.pop("phases", None)
            self.r.plans.append(d)
            self.r.plan_walls.append(time.perf_counter())

    def on_decision(self, m) -> None:
        from ..conversions import time_s

        if self.decision_intake.take(m, time_s(m.header.stamp), self.t_sim) is not None:
            self.r.refused_decisions.append(msg_dict(m))
            return
        self.r.decisions.append(msg_dict(m))

    def on_achieved(self, m) -> None:
        import numpy as np

        from ...core.model.orbit import orbit_state, reached

        self.r.achieved = msg_dict(m)
        if self.r.decision is not None:
            o = orbit_state(self.cfg, np.asarray(m.position_m, float), np.asarray(m.velocity_mps, float))
            self.r.reached = reached(self.cfg, self.r.decision["orbit_type"], o)
        self.done = True
