"""Requirements 7 and 8 (docs/reliability.md's table): a recorder or a replanner process lost
mid-flight."""

import os
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from graph_rig import fresh_domain, spin_until
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import topics as T


# R7 a SIGKILLed recorder loses at most its flush window; the file reads back (streaming and replay)
@pytest.mark.slow  # a recorder process and 30 s of sim time
def test_r7_killed_recorder_loses_little(tmp_path):
    import signal

    from rclpy.executors import SingleThreadedExecutor as Ex
    from rosgraph_msgs.msg import Clock

    from mav_replan_ros.ros.bag.bagio import iter_raw
    from mav_replan_ros.ros.bag.replay import replan_check

    out = tmp_path / "killed.mcap"
    dom = str(fresh_domain())
    env = dict(os.environ, ROS_DOMAIN_ID=dom, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.recorder",
            "--ros-args",
            "-p",
            "autostart:=true",
            "-p",
            f"output:={out}",
            "-p",
            "flush_period_s:=0.5",
        ],
        env=env,
    )
    c = Context()
    rclpy.init(context=c, domain_id=int(dom))
    try:
        node = rclpy.create_node("feeder", context=c)
        ex = Ex(context=c)
        ex.add_node(node)
        pc = node.create_publisher(Clock, T.CLOCK, T.TOPICS[T.CLOCK][2])
        ps = node.create_publisher(T.TOPICS[T.STATE][1], T.STATE, T.TOPICS[T.STATE][2])
        assert spin_until(ex, lambda: ps.get_subscription_count() >= 1 and pc.get_subscription_count() >= 1, timeout=30)
        t = 0.0
        for _ in range(300):  # 30 s of sim time at 10 Hz, paced by the executor (no sleeps)
            t += 0.1
            m = Clock()
            m.clock.sec, m.clock.nanosec = int(t), round((t - int(t)) * 1e9) % 1_000_000_000
            pc.publish(m)
            s = T.TOPICS[T.STATE][1]()
            s.t_s = t
            ps.publish(s)
            ex.spin_once(timeout_sec=0.01)
        spin_until(ex, lambda: False, timeout=0.5)  # let the recorder take the last messages in
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        node.destroy_node()
    finally:
        if proc.poll() is None:
            proc.kill()
        rclpy.try_shutdown(context=c)
    times = [log * 1e-9 for topic, _, log, _ in iter_raw(out) if T.key(topic) == T.STATE]
    assert times, "nothing readable"
    lost = t - max(times)
    assert lost <= 1.0, f"lost {lost:.2f} s of sim time"
    assert replan_check(out) == []  # the project's replay reads the truncated file too


# R8 a killed or hung replanner: the loss is visible within the liveliness lease; the simulator flies on
@pytest.mark.slow  # a replanner process, waits on discovery and the liveliness lease
@pytest.mark.parametrize("how", ["SIGSTOP", "SIGKILL"])
def test_r8_lost_replanner_is_visible_and_the_vehicle_flies_on(ctx, how):
    import signal

    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.qos import LIVELINESS_LEASE_S

    dom = str(ctx.domain)
    env = dict(os.environ, ROS_DOMAIN_ID=dom, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.replanner",
            "--ros-args",
            "-p",
            "autostart:=true",
            "-p",
            "warm_start:=none",
        ],
        env=env,
    )
    try:
        sim = SimulatorNode(context=ctx, autostart=True, real_time_factor=20.0)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(sim)
        assert spin_until(ex, lambda: sim.replanner_alive is True, timeout=30)
        os.kill(proc.pid, getattr(signal, how))
        t0 = time.perf_counter()
        assert spin_until(ex, lambda: sim.replanner_alive is False, timeout=10)
        # visible within the lease plus DDS slack: 3.0 s measured under the suite's two xdist
        # workers (2026-12-14), 3.05 s in a fresh clone's CI run (2026-12-18, SIGKILL)
        assert time.perf_counter() - t0 <= LIVELINESS_LEASE_S + 4.0
        # still flying its last valid plan (a periodic replan may have landed before the kill)
        t_lost, in_force = sim.sim.t, sim.sim.plan.plan_id
        assert spin_until(ex, lambda: sim.sim.t > t_lost + 1.0, timeout=10)
        assert sim.sim.plan.plan_id == in_force
    finally:
        if how == "SIGSTOP":
            os.kill(proc.pid, signal.SIGCONT)
        proc.kill()
        proc.wait(timeout=10)
