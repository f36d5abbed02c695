"""The detector node: each IMU sample paired with the state of its stamp, a backlog, invalid states
skipped and counted, a best-effort IMU driver. Samples from :class:`test_detection.Synth`."""

import math
import time

from test_detection import RATE_HZ, Synth


class NodeRig:
    """The detector node and a driver node that streams states and IMU samples and collects events."""

    def __init__(self, ctx, cfg, driver_ctx=None, qos=None):
        """``driver_ctx``: the driver's own context (another participant, as another process's
        node is; default: the detector's); ``qos``: what the driver publishes with (default: the
        graph's reliable STREAM)."""
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from mav_replan_ros.ros import topics as T
        from mav_replan_ros.ros.nodes.detector import DetectorNode

        self.T, self.cfg = T, cfg
        self.det = DetectorNode(context=ctx, autostart=True)
        self.node = rclpy.create_node("test_detector_driver", context=driver_ctx or ctx)
        self.pub_state = self.node.create_publisher(T.TOPICS[T.STATE][1], T.STATE, qos or T.TOPICS[T.STATE][2])
        self.pub_imu = self.node.create_publisher(T.TOPICS[T.IMU][1], T.IMU, qos or T.TOPICS[T.IMU][2])
        self.events, self.diags = [], []
        self.node.create_subscription(T.TOPICS[T.FAULT][1], T.FAULT, self.events.append, T.TOPICS[T.FAULT][2])
        self.node.create_subscription(
            T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, self.diags.append, T.TOPICS[T.DIAGNOSTICS][2]
        )
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.det)
        self.executors = [self.ex]
        if driver_ctx is None:
            self.ex.add_node(self.node)
        else:
            self.executors.append(SingleThreadedExecutor(context=driver_ctx))
            self.executors[1].add_node(self.node)
        assert self.spin_until(
            lambda: (
                self.pub_imu.get_subscription_count() >= 1
                and self.pub_state.get_subscription_count() >= 1
                and self.det.pub.get_subscription_count() >= 1
            )
        )

    def spin_until(self, cond, timeout=20.0):
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            for ex in self.executors:
                ex.spin_once(timeout_sec=0.02 / len(self.executors))
            if cond():
                return True
        return False

    def state(self, t, r, v, m):
        from mav_replan_ros.ros import conversions as cv

        s = self.T.TOPICS[self.T.STATE][1]()
        s.header.stamp, s.t_s = cv.sim_time(t), float(t)
        s.position_m, s.velocity_mps, s.mass_kg, s.phase, s.stage = (
            [float(x) for x in r],
            [float(x) for x in v],
            float(m),
            "ascent",
            1,
        )
        self.pub_state.publish(s)

    def imu(self, t, f):
        from mav_replan_ros.ros import conversions as cv

        i = self.T.TOPICS[self.T.IMU][1]()
        i.header.stamp = cv.sim_time(t)
        i.linear_acceleration.x, i.linear_acceleration.y, i.linear_acceleration.z = (float(x) for x in f)
        self.pub_imu.publish(i)


def _mass(t):
    return 350.0 - 3.0 * t  # kg: stage 1 burns ~3 kg/s, so a state 5 s newer is 15 kg lighter


def test_node_pairs_a_backlog_with_the_states_of_its_stamps(ctx, cfg):
    """A stalled detector that paired its backlog with the newest state estimated eta 0.255 for 0.241.
    Here every state of 25 s comes before any IMU sample; each sample must meet its own state."""
    rig = NodeRig(ctx, cfg)
    s = Synth(cfg)
    ts = [k / RATE_HZ for k in range(251)]
    for t in ts:
        rig.state(t, s.r, s.v, _mass(t))
    for t in ts:
        s.m = _mass(t)
        rig.imu(t, s.force(1.0 if t < 20.0 else 0.3))
    assert rig.spin_until(lambda: rig.det.counters["paired"] == len(ts) and rig.events)
    e = rig.events[
        0
    ]  # the declaration; later events are its repeats (the same sequence, stamped with the newest sample)
    assert abs(e.estimated_eta - 0.3) < 0.005 and abs(e.estimated_fault_time_s - 20.0) < 1e-9
    assert (e.stage, e.sequence, e.header.stamp.sec, e.header.stamp.nanosec) == (1, 1, 20, 300_000_000)
    assert {m.sequence for m in rig.events} == {1}
    assert len(rig.det.det.declarations) == 1


def test_node_skips_nan_and_backwards_states_and_publishes_each_declaration(ctx, cfg):
    """NaN states for 1 s, a state from the past and an IMU sample without its state: skipped and
    counted on /diagnostics (WARN); the real double drop after them gives two events."""
    rig = NodeRig(ctx, cfg)
    s = Synth(cfg)
    eta = lambda t: 1.0 if t < 20.0 else (0.45 if t < 27.0 else 0.30)

    def stream(k0, k1):
        for k in range(k0, k1):
            t = k / RATE_HZ
            if k != 150:  # the state of t = 15.0 s is lost
                rig.state(t, s.r * (math.nan if 100 <= k < 110 else 1.0), s.v, s.m)
            if k == 160:
                rig.state(12.0, s.r, s.v, s.m)  # an old state streamed late
            rig.imu(t, s.force(eta(t)))

    def declarations() -> list:  # the first event of each declaration (the detector repeats the one in force)
        first: dict = {}
        for e in rig.events:
            first.setdefault(e.sequence, e)
        return list(first.values())

    stream(0, 260)
    assert rig.spin_until(lambda: rig.det.counters["paired"] >= 258 and len(declarations()) == 1), (
        rig.det.counters,
        len(rig.events),
        len(rig.det.states),
        len(rig.det.imus),
    )
    stream(260, 400)
    assert rig.spin_until(lambda: len(declarations()) == 2)
    first, second = declarations()
    assert (first.sequence, second.sequence) == (1, 2) and first.stage == second.stage == 1
    assert (
        abs(first.estimated_eta - 0.45) < 0.005
        and abs(second.estimated_eta - 0.30) < 0.005
        and second.estimated_fault_time_s == 27.0
    )
    c = rig.det.counters
    assert (c["imu_without_state"], c["state_stamp_not_forward"], rig.det.det.counters["non_finite"]) == (1, 1, 10)
    assert rig.spin_until(
        lambda: any(
            s.level[0] == 1
            and {"sample_non_finite": "10", "imu_without_state": "1"}.items()
            <= {kv.key: kv.value for kv in s.values}.items()
            for d in rig.diags
            for s in d.status
        ),
        timeout=5.0,
    )


def test_node_declares_a_fault_from_a_best_effort_imu_driver_of_its_own(ctx, cfg):
    """An IMU driver as ROS drivers publish it (SensorDataQoS: best effort, depth 5), from a node
    of another context (another participant): the detector's best-effort subscriptions match it,
    where reliable ones would not, and the thrust drop is declared. Each sample is sent once the
    one before has been paired (a lost sample would fail this wait, not pass unseen)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import qos_profile_sensor_data

    driver_ctx = Context()
    rclpy.init(context=driver_ctx, domain_id=ctx.get_domain_id())
    try:
        rig = NodeRig(ctx, cfg, driver_ctx=driver_ctx, qos=qos_profile_sensor_data)
        s = Synth(cfg)
        for k in range(251):
            t = k / RATE_HZ
            s.m = _mass(t)
            rig.state(t, s.r, s.v, s.m)
            rig.imu(t, s.force(1.0 if t < 20.0 else 0.3))
            assert rig.spin_until(lambda k=k: rig.det.counters["paired"] == k + 1, timeout=10.0), (
                f"sample {k} never paired: {rig.det.counters}"
            )
        assert rig.spin_until(lambda: rig.events, timeout=10.0), "no fault event"
        e = rig.events[0]
        assert abs(e.estimated_eta - 0.3) < 0.005 and abs(e.estimated_fault_time_s - 20.0) < 1e-9 and e.stage == 1
        assert rig.det.counters["states_lost"] == 0
        rig.node.destroy_node()
        rig.det.destroy_node()
    finally:
        rclpy.try_shutdown(context=driver_ctx)
