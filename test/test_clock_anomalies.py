"""A negative or jumping /clock breaks no node: the recorder (whose MCAP log_time is unsigned)
records every message, with a log time that never goes below zero, and counts the anomalies on
/diagnostics. The recorder is built on its own context and fed serialized messages directly."""

import time

import pytest

pytest.importorskip("rclpy")

import rclpy
from graph_rig import fresh_domain
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.bag.bagio import iter_raw


def _clock(sec: int, nanosec: int = 0) -> bytes:
    c = Clock()
    c.clock.sec, c.clock.nanosec = sec, nanosec
    return serialize_message(c)


def _state(t: float) -> bytes:
    m = T.TOPICS[T.STATE][1]()
    m.t_s = t
    return serialize_message(m)


def _spin_until(ex, cond, timeout_s: float = 30.0) -> bool:
    deadline = time.perf_counter() + timeout_s
    while not cond() and time.perf_counter() < deadline:
        ex.spin_once(timeout_sec=0.05)
    return bool(cond())


def test_the_recorder_survives_a_negative_and_a_jumping_clock(tmp_path):
    from mav_replan_ros.ros.nodes.recorder import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    out = tmp_path / "clock.mcap"
    rec = RecorderNode(context=ctx, output=str(out), autostart=True)
    listener = rclpy.create_node("diag_listener", context=ctx)
    got = []
    listener.create_subscription(T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, got.append, T.TOPICS[T.DIAGNOSTICS][2])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(listener)
    try:
        # the true clock, an outsider's -79 s, the true clock, a jump to the end of int32 seconds, the true clock again
        feed = [
            (T.CLOCK, _clock(10)),
            (T.STATE, _state(10.0)),
            (T.CLOCK, _clock(-79)),
            (T.STATE, _state(10.1)),
            (T.CLOCK, _clock(10, 200_000_000)),
            (T.CLOCK, _clock(2**31 - 1, 999_999_999)),
            (T.STATE, _state(10.3)),
            (T.CLOCK, _clock(10, 400_000_000)),
            (T.STATE, _state(10.4)),
        ]
        for topic, data in feed:
            rec.on_message(topic, data)
        assert rec.counters == {"clock_negative": 1, "clock_backwards": 1}
        assert _spin_until(ex, lambda: rec.pub_diag.get_subscription_count() >= 1)
        rec.report()
        assert _spin_until(ex, lambda: got)
        (status,) = got[-1].status
        values = {kv.key: kv.value for kv in status.values}
        assert (
            status.name == "mav_recorder"
            and status.level[0] == 1
            and values["clock_negative"] == "1"
            and values["clock_backwards"] == "1"
        ), status
        rec.finish()
        logs = [(T.key(topic), log) for topic, _, log, _ in iter_raw(out) if T.key(topic) in (T.CLOCK, T.STATE)]
        assert [t for t, _ in logs] == [t for t, _ in feed]  # every message recorded, the anomalous clocks too
        assert [log for _, log in logs] == [
            10_000_000_000,
            10_000_000_000,
            10_000_000_000,
            10_000_000_000,
            10_200_000_000,
            2**31 * 1_000_000_000 - 1,
            2**31 * 1_000_000_000 - 1,
            10_400_000_000,
            10_400_000_000,
        ]
    finally:
        rec.destroy_node()
        listener.destroy_node()
        rclpy.try_shutdown(context=ctx)
