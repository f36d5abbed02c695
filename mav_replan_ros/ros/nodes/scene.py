"""Scene node: the flight as a 3D view, in the Mars-centred inertial frame "mci" (metres).

A thin adapter: the geometry is ``core/planning/scene_geometry.py``, the messages
``ros/conversions.py``. It publishes (all latched, so a view that joins late gets them):

- /mav/viz/planned_path (nav_msgs/Path): the plan in force, flown from its initial state
  (``plan_samples`` poses), a new one per plan; the nominal ascent until the first plan;
- /mav/viz/flown_path (nav_msgs/Path): the truth track from /mav/state, one pose per
  ``track_period_s`` of sim time (and at each phase change), republished every
  ``publish_period_s`` of sim time;
- /mav/viz/scene (visualization_msgs/MarkerArray): Mars, the target orbit ring
  (config/mission.yaml), the decided orbit (the osculating orbit of the decided plan's verified
  final state, coloured by type) and the fault point (on the flown track at the estimated onset).

Only plans and fault events signed with this run's key are drawn when the node has one (what the
vehicle may fly, what its detector declared).
Its counters go on /diagnostics every second of sim time (ros/sim_clock.py), stamped in sim time.
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from ...core.config.params import load_config
from ...core.model.dynamics import Model
from ...core.planning.nominal_file import launch_state, load_nominal_phases
from ...core.planning.scene_geometry import Track, circular_ring, conic_ring, sample_flight
from ...core.planning.stretched_plan import STRETCHED
from .. import conversions as cv
from .. import topics as T
from ..node_parameters import declare, parameter_reader
from ..provenance import authentic, run_key
from ..runner import spin_node
from ..sim_clock import DIAGNOSTICS_PERIOD_S, JumpCounter

KEEP_PLANS = 16  # final states of the latest plans, by id, for the decision that names one


class SceneNode(Node):
    def __init__(self, context=None, **overrides):
        super().__init__("mav_scene", context=context)
        declare(self, "scene", overrides)
        g = parameter_reader(self)
        self.cfg = load_config(g("config_dir") or None)
        self.model = Model.from_mars(self.cfg.mars)
        self.samples = int(g("plan_samples"))
        self.publish_ns = int(float(g("publish_period_s")) * 1e9)
        self.ring_n = int(g("ring_points"))
        self.key = run_key(g("key_file"))
        self.track = Track(period_s=float(g("track_period_s")), max_points=int(g("max_track_points")))
        tgt = self.cfg.mission.target
        self.target_ring = circular_ring(tgt.radius, tgt.inclination, tgt.raan, self.ring_n)
        self.finals: dict[int, np.ndarray] = {}  # plan id -> its verified (else predicted) final [r, v]
        self.decided: tuple[str, np.ndarray | None] | None = None  # (type, ring)
        self.decided_id = -1  # the plan the decision names
        self.fault: tuple[float, float] | None = None  # (estimated onset s, eta-hat) of the latest declaration
        self.fault_onset: float | None = None  # of the first declaration: where the point is drawn
        self.sim_t = 0.0
        self.phase = ""
        self.published_ns = -self.publish_ns
        self.counters = {"plans_drawn": 0, "plans_refused": 0, "plans_incomplete": 0, "faults_refused": 0}
        self.pub_plan = self.create_publisher(T.TOPICS[T.PLANNED_PATH][1], T.PLANNED_PATH, T.TOPICS[T.PLANNED_PATH][2])
        self.pub_track = self.create_publisher(T.TOPICS[T.FLOWN_PATH][1], T.FLOWN_PATH, T.TOPICS[T.FLOWN_PATH][2])
        self.pub_scene = self.create_publisher(T.TOPICS[T.SCENE][1], T.SCENE, T.TOPICS[T.SCENE][2])
        self.create_subscription(T.TOPICS[T.STATE][1], T.STATE, self.on_state, T.subscription_qos(T.STATE))
        self.create_subscription(T.TOPICS[T.PLAN][1], T.PLAN, self.on_plan, T.TOPICS[T.PLAN][2])
        self.create_subscription(T.TOPICS[T.DECISION][1], T.DECISION, self.on_decision, T.TOPICS[T.DECISION][2])
        self.create_subscription(T.TOPICS[T.FAULT][1], T.FAULT, self.on_fault, T.TOPICS[T.FAULT][2])
        self.jumps = JumpCounter(self)
        self.pub_diag = self.create_publisher(DiagnosticArray, T.DIAGNOSTICS, T.TOPICS[T.DIAGNOSTICS][2])
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.report)  # sim time
        self._publish_nominal()
        self._publish_scene()

    # --- inputs ---------------------------------------------------------------------------

    def on_state(self, msg) -> None:
        t = float(msg.t_s)
        self.sim_t = max(self.sim_t, t)
        phase_changed = msg.phase != self.phase
        self.phase = msg.phase
        if self.track.add(t, np.asarray(msg.position_m, float), msg.phase):
            now_ns = int(t * 1e9)
            if (
                phase_changed or now_ns - self.published_ns >= self.publish_ns
            ):  # the end of the flight is a phase change
                self._publish_track()
                self.published_ns = now_ns

    def on_plan(self, msg) -> None:
        if self.key and not authentic(msg, self.key):
            self.counters["plans_refused"] += 1
            return
        if msg.status == STRETCHED:  # flown only until the fault replan answers: its own future is not drawn
            return
        try:
            phases = cv.phases_from_msg(msg, self.cfg.mars.g0)
        except ValueError as exc:
            self.counters["plans_refused"] += 1
            self.get_logger().warning(f"plan {msg.plan_id} not drawn: {exc}")
            return
        fs = cv.fault_state_from_msg(msg)
        self._publish_flight(np.concatenate([fs.r, fs.v, [fs.m]]), phases, float(cv.time_s(msg.header.stamp)))
        end = msg.verification if msg.verified else msg.predicted
        self.finals[int(msg.plan_id)] = np.concatenate(
            [np.asarray(end.position_m, float), np.asarray(end.velocity_mps, float)]
        )
        while len(self.finals) > KEEP_PLANS:
            self.finals.pop(min(self.finals))
        if self.decided is not None and (self.decided[1] is None or self.decided_id == int(msg.plan_id)):
            self._set_decided(self.decided[0], self.decided_id)  # the decision came first, or had no ring

    def on_decision(self, msg) -> None:
        self._set_decided(msg.orbit_type, int(msg.plan_id))

    def on_fault(self, msg) -> None:
        """A declaration of the run's detector; its repeats (the same estimate) redraw nothing."""
        if self.key and not authentic(msg, self.key):
            self.counters["faults_refused"] += 1
            return
        fault = (float(msg.estimated_fault_time_s), float(msg.estimated_eta))
        if fault == self.fault:
            return
        self.fault = fault
        if self.fault_onset is None:
            self.fault_onset = float(msg.estimated_fault_time_s)
        self._publish_scene()

    # --- outputs --------------------------------------------------------------------------

    def report(self) -> None:
        """The counters on /diagnostics (WARN once a plan was refused)."""
        bad = self.counters["plans_refused"]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [
            cv.diag(
                self.get_name(),
                1 if bad else 0,
                f"{self.counters['plans_drawn']} plans drawn, {bad} refused",
                {**self.counters, **self.jumps.counters},
            )
        ]
        self.pub_diag.publish(arr)

    def destroy_node(self):
        self.jumps.close()
        return super().destroy_node()

    def _set_decided(self, orbit_type: str, plan_id: int) -> None:
        """The decided ring: the orbit of plan ``plan_id``'s final state (the newest plan if that
        one is unknown; the target ring for an A before any plan)."""
        final = self.finals.get(plan_id)
        if final is None and self.finals:
            final = self.finals[max(self.finals)]
        if final is not None:
            ring = conic_ring(self.cfg.mars.mu, final[:3], final[3:], self.ring_n)
        else:
            ring = self.target_ring if orbit_type == cv.OrbitDecision.ORBIT_ORIGINAL else None
        self.decided = (orbit_type, ring)
        self.decided_id = plan_id
        self._publish_scene()

    def _publish_flight(self, x0: np.ndarray, phases, stamp_s: float) -> None:
        s = sample_flight(self.model, x0, phases, self.samples)
        if not s.complete:
            self.counters["plans_incomplete"] += 1
        self.pub_plan.publish(cv.path_msg(s.t, s.x[:, :3], stamp_s))
        self.counters["plans_drawn"] += 1

    def _publish_nominal(self) -> None:
        """The nominal ascent from the pad: the plan the vehicle flies before any replan."""
        try:
            phases = load_nominal_phases(self.cfg.mars.g0)
        except (OSError, ValueError, KeyError) as exc:
            self.get_logger().warning(f"nominal ascent not drawn: {exc}")
            return
        fs = launch_state(self.cfg)
        self._publish_flight(np.concatenate([fs.r, fs.v, [fs.m]]), phases, 0.0)

    def _publish_track(self) -> None:
        self.pub_track.publish(cv.path_msg(self.track.t, self.track.r, self.sim_t))

    def _publish_scene(self) -> None:
        point, label = None, ""
        if self.fault_onset is not None:
            point = self.track.position_at(self.fault_onset)
            if point is not None and self.fault is not None:
                label = f"fault: t {self.fault[0]:.1f} s, eta-hat {self.fault[1]:.3f}"
        otype, ring = self.decided if self.decided is not None else ("", None)
        self.pub_scene.publish(
            cv.scene_msg(self.cfg.mars.radius, self.target_ring, self.sim_t, ring, otype, point, label)
        )


def main(args=None):
    return spin_node(SceneNode, args)


if __name__ == "__main__":
    sys.exit(main())
