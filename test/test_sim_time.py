"""Sim time, frames and odometry on the graph (ros/sim_clock.py, the simulator's /tf and
/mav/odom): every node runs with use_sim_time; the replanner's cycle timer is steady, so no
/clock stops it; time jumps are counted, and a /clock before zero is counted, not fatal; every node reports on
/diagnostics every second of sim
time with sim-time stamps; /tf and /mav/odom carry the vehicle's truth pose and body frame."""

import itertools

import numpy as np
import pytest

pytest.importorskip("rclpy")

import rclpy
from builtin_interfaces.msg import Time
from graph_rig import spin_until
from rclpy.clock import ClockType
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from mav_replan_ros.core.model.attitude import rotation
from mav_replan_ros.ros import conversions as cv
from mav_replan_ros.ros import topics as T


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_every_node_runs_on_sim_time_unless_told_otherwise(ctx, tmp_path):
    from mav_replan_ros.ros.nodes.detector import DetectorNode
    from mav_replan_ros.ros.nodes.recorder import RecorderNode
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.nodes.scene import SceneNode
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode

    nodes = [
        SimulatorNode(context=ctx),
        DetectorNode(context=ctx),
        ReplannerNode(context=ctx),
        SceneNode(context=ctx),
        RecorderNode(context=ctx, output=str(tmp_path / "r.mcap")),
    ]
    wall = DetectorNode(context=ctx, use_sim_time=False)
    try:
        for n in nodes:
            assert n.get_parameter("use_sim_time").value is True and n.get_clock().ros_time_is_active, n.get_name()
        assert wall.get_parameter("use_sim_time").value is False and not wall.get_clock().ros_time_is_active
    finally:
        for n in nodes + [wall]:
            n.destroy_node()


def test_no_clock_stops_the_replanners_cycle_and_jumps_are_counted(ctx, monkeypatch):
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode

    node = ReplannerNode(context=ctx, solver_process=False, warm_up=False)
    ticks = []
    clock_node = rclpy.create_node("fake_clock", context=ctx)
    pub = clock_node.create_publisher(Clock, T.CLOCK, T.TOPICS[T.CLOCK][2])
    ex = SingleThreadedExecutor(context=ctx)
    for n in (node, clock_node):
        ex.add_node(n)
    try:
        node.trigger_configure()
        real_tick = node.tick
        monkeypatch.setattr(node, "tick", lambda: (ticks.append(1), real_tick()))
        node.trigger_activate()
        tick_timer = next(t for t in node.timers if t.timer_period_ns == 20_000_000)
        assert tick_timer.clock.clock_type == ClockType.STEADY_TIME
        # no /clock at all: sim time stands at 0, the cycle ticks on
        assert spin_until(ex, lambda: len(ticks) >= 10, timeout=10.0), len(ticks)
        assert node.get_clock().now().nanoseconds == 0
        # /clock from 0 to 5 s, back to 2 s, then 1000 s ahead, then frozen: the cycle ticks on throughout
        for t, want in ((5.0, (0, 0)), (2.0, (1, 0)), (1000.0, (1, 1))):
            msg, ns = Clock(clock=cv.sim_time(t)), round(t * 1e9)
            # sent again until taken (a best-effort message before the match is lost; the same time again is no jump)
            assert spin_until(
                ex, lambda msg=msg, ns=ns: pub.publish(msg) or node.get_clock().now().nanoseconds == ns, timeout=10.0
            ), t
            assert (node.jumps.counters["time_jumps_back"], node.jumps.counters["time_jumps_ahead"]) == want
        # a /clock before zero, which rclpy's own time source raises on (ending the spin): counted, ignored
        neg = Clock(clock=Time(sec=-79))
        assert spin_until(ex, lambda: pub.publish(neg) or node.jumps.counters["time_clock_negative"] >= 1, timeout=10.0)
        assert node.get_clock().now().nanoseconds == round(1000.0 * 1e9)
        before = len(ticks)
        assert spin_until(ex, lambda: len(ticks) >= before + 10, timeout=10.0)
        assert node.now_s() == 0.0  # the flight time is the navigation states' (none came), not /clock's
    finally:
        node.trigger_deactivate()
        ex.shutdown()
        node.destroy_node()
        clock_node.destroy_node()


def test_tf_odometry_and_periodic_diagnostics_in_sim_time(ctx, tmp_path, cfg):
    from mav_replan_ros.ros.nodes.detector import DetectorNode
    from mav_replan_ros.ros.nodes.recorder import RecorderNode
    from mav_replan_ros.ros.nodes.scene import SceneNode
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode

    got: dict[str, list] = {"tf": [], "odom": [], "state": [], "diag": []}
    listener = rclpy.create_node("frames_listener", context=ctx)
    for key, topic in (("tf", T.TF), ("odom", T.ODOM), ("state", T.STATE), ("diag", T.DIAGNOSTICS)):
        listener.create_subscription(T.TOPICS[topic][1], topic, got[key].append, T.TOPICS[topic][2])
    rec = RecorderNode(context=ctx, output=str(tmp_path / "r.mcap"), autostart=True)
    others = [DetectorNode(context=ctx, autostart=True), SceneNode(context=ctx)]
    sim = SimulatorNode(
        context=ctx, autostart=True, max_sim_time_s=12.0, wait_for_subscribers=4, real_time_factor=4.0
    )  # 3 s of wall time
    nodes = [listener, rec, *others, sim]
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)

    def reporters():
        return {s.name for a in got["diag"] if _ns(a.header.stamp) > 0 for s in a.status}

    def last_state_in() -> bool:  # the flight's last state has reached the listener
        return bool(got["state"]) and _ns(got["state"][-1].header.stamp) == _ns(cv.sim_time(sim.sim.t))

    try:
        names = {"mav_simulator", "mav_fault_detector", "mav_recorder", "mav_scene"}
        assert spin_until(ex, lambda: sim.finished and last_state_in() and names <= reporters(), timeout=60.0), (
            sim.finished,
            reporters(),
        )
        states = {_ns(s.header.stamp): s for s in got["state"]}
        assert len(got["tf"]) > 50 and len(got["odom"]) > 50  # one a tick: every sample at rtf 4
        for m in got["tf"]:
            (ts,) = m.transforms
            assert (ts.header.frame_id, ts.child_frame_id) == ("mci", "mav_base_link")
            st = states.get(_ns(ts.header.stamp))
            if st is None:
                continue  # its state not received (yet)
            p = np.array([ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z])
            assert np.allclose(p, st.position_m) and abs(np.linalg.norm(p) - (cfg.mars.radius + st.altitude_m)) < 1e-3
            q = ts.transform.rotation
            R = rotation((q.x, q.y, q.z, q.w))
            if st.thrust_n > 0:
                assert np.allclose(R[:, 0], st.thrust_direction, atol=1e-9)  # body x along the thrust
        checked = 0
        for m in got["odom"]:
            st = states.get(_ns(m.header.stamp))
            if st is None:
                continue
            checked += 1
            pose, tw = m.pose.pose, m.twist.twist.linear
            assert (m.header.frame_id, m.child_frame_id) == ("mci", "mav_base_link")
            R = rotation((pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w))
            assert np.allclose([pose.position.x, pose.position.y, pose.position.z], st.position_m)
            assert np.allclose(R @ [tw.x, tw.y, tw.z], st.velocity_mps, atol=1e-6)  # the twist in body axes
        assert checked > 50
        assert max(_ns(s.header.stamp) for s in got["state"]) >= 11.9e9  # sim time, not wall time since the epoch
        # the detector's periodic reports: a second of sim time apart, stamped within the flight
        stamps = sorted(_ns(a.header.stamp) * 1e-9 for a in got["diag"] if a.status[0].name == "mav_fault_detector")
        assert len(stamps) >= 8 and 0.0 < stamps[0] and stamps[-1] <= 12.5
        # due on the grid of whole sim seconds; each is late by the /clock step its node last took (a
        # simulator tick's sim time, 0.08 s at rtf 4, more when the executor lags; a timer overtaken
        # by a step of more than a period fires once)
        assert all(0.0 < b - a <= 3.0 for a, b in itertools.pairwise(stamps)), stamps
        assert len(stamps) >= 0.7 * (stamps[-1] - stamps[0]) + 1, stamps
    finally:
        for n in nodes:
            n.destroy_node()
