"""What the node-level and graph tests share: domain ids that do not collide, key files, waiting
on a condition with a deadline, an outside node on a launched graph's domain, and a driver node
that plays the simulator, the detector and the operator against a replanner."""

import atexit
import contextlib
import itertools
import os
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.provenance import sign

_DOMAINS = itertools.count()
_KEY_FILES = contextlib.ExitStack()
atexit.register(_KEY_FILES.close)


def key_file(key: str) -> str:
    """The path of a file holding ``key`` as the launcher writes one (0600, in a private directory;
    removed when the tests end): what a node's ``key_file`` parameter takes."""
    from mav_replan_ros.ros.provenance import key_file as write

    return str(_KEY_FILES.enter_context(write(key)))


def xdist_worker() -> int:
    """This pytest-xdist worker's number (gw0 -> 0), else the pid modulo 8: the range of domain ids
    a worker uses. (By pid alone two workers collided when their pids were equal modulo 8.)"""
    w = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(w[2:]) % 8 if w.startswith("gw") and w[2:].isdigit() else os.getpid() % 8


def fresh_domain() -> int:
    """A domain id no earlier test of this process used (DDS participants of a shut-down context
    can linger and match), distinct across pytest-xdist workers too."""
    return 1 + xdist_worker() * 25 + next(_DOMAINS) % 25


def spin_until(ex, cond, timeout=30.0):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        ex.spin_once(timeout_sec=0.05)
        if cond():
            return True
    return False


@contextlib.contextmanager
def outside_node(domain: int, name: str):
    """``(node, executor)``: a node named ``name`` in a context of its own on ``domain``, beside a
    launched graph (an outsider, an attacker, a watcher), shut down on leaving."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node(name, context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            yield node, ex
        finally:
            ex.shutdown()
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


DETECTOR = "/mav_fault_detector"  # the fault events' publisher the replanner acts on


class Driver:
    """A test node publishing the sim clock, navigation states (signed as the simulator with
    ``key``), faults (signed as the run's detector) and injections, and collecting plans,
    decisions and diagnostics."""

    def __init__(self, ctx, key: str = ""):
        self.key = key.encode()
        self.node = rclpy.create_node("test_driver", context=ctx)
        n = self.node
        self.pub_clock = n.create_publisher(T.TOPICS[T.CLOCK][1], T.CLOCK, T.TOPICS[T.CLOCK][2])
        self.pub_state = n.create_publisher(T.TOPICS[T.NAV_STATE][1], T.NAV_STATE, T.TOPICS[T.NAV_STATE][2])
        self.pub_fault = n.create_publisher(T.TOPICS[T.FAULT][1], T.FAULT, T.TOPICS[T.FAULT][2])
        self.pub_inject = n.create_publisher(T.TOPICS[T.INJECT][1], T.INJECT, T.TOPICS[T.INJECT][2])
        self.plans, self.decisions, self.diags = [], [], []
        n.create_subscription(T.TOPICS[T.PLAN][1], T.PLAN, self.plans.append, T.TOPICS[T.PLAN][2])
        n.create_subscription(T.TOPICS[T.DECISION][1], T.DECISION, self.decisions.append, T.TOPICS[T.DECISION][2])
        n.create_subscription(T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, self.diags.append, T.TOPICS[T.DIAGNOSTICS][2])

    def clock(self, t):
        from rosgraph_msgs.msg import Clock

        from mav_replan_ros.ros.conversions import sim_time

        self.pub_clock.publish(Clock(clock=sim_time(t)))

    def state(self, fs, t=None):
        """The state ``fs``, stamped ``t`` (default: its own time)."""
        from mav_replan_ros.ros.conversions import sim_time

        m = T.TOPICS[T.NAV_STATE][1]()
        m.t_s = float(fs.t if t is None else t)
        m.header.stamp = sim_time(m.t_s)
        m.position_m, m.velocity_mps, m.mass_kg, m.phase, m.stage = (
            list(map(float, fs.r)),
            list(map(float, fs.v)),
            float(fs.m),
            "ascent",
            1,
        )
        self.pub_state.publish(sign(m, self.key, "/mav_simulator") if self.key else m)

    def inject(self, m, t=0.0):
        """Publish the injection ``m``, stamped ``t``, signed with the driver's key (unsigned without one)."""
        from mav_replan_ros.ros.conversions import sim_time

        m.header.stamp = sim_time(t)
        self.pub_inject.publish(sign(m, self.key, "/test_driver") if self.key else m)

    def fault(self, t_fail, eta, detection_delay=0.2, key=None, publisher=DETECTOR):
        """Publish a fault event signed with ``key`` (default: the driver's; b"": unsigned) as ``publisher``."""
        self.pub_fault.publish(fault_msg(t_fail, eta, self.key if key is None else key, publisher, detection_delay))


def fault_msg(t_fail, eta, key: bytes, publisher=DETECTOR, detection_delay=0.2):
    """A stage-1 fault event, stamped at its detection; signed as ``publisher`` with ``key`` (unsigned when it
    is empty)."""
    from mav_replan_ros.ros.conversions import sim_time

    m = T.TOPICS[T.FAULT][1]()
    m.detection_time_s, m.estimated_fault_time_s, m.estimated_eta, m.confidence = (
        float(t_fail) + detection_delay,
        float(t_fail),
        float(eta),
        1.0,
    )
    m.stage, m.sequence, m.samples = 1, 1, 5
    m.header.stamp = sim_time(m.detection_time_s)
    return sign(m, key, publisher) if key else m


def replanner_rig(ctx, **replanner_params):
    """A replanner node (autostarted, no warm-up, no look-ahead) with its key, a :class:`Driver`
    signing with it, and an executor spinning both, once the driver's publishers are matched."""
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.provenance import new_key

    key = new_key()
    rp = ReplannerNode(
        context=ctx,
        autostart=True,
        warm_up=False,
        warm_start="none",
        lead_s=0.0,
        expected_solve_s=0.0,
        key_file=key_file(key),
        **replanner_params,
    )
    drv = Driver(ctx, key)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rp)
    ex.add_node(drv.node)
    assert spin_until(
        ex, lambda: min(p.get_subscription_count() for p in (drv.pub_fault, drv.pub_state, drv.pub_clock)) >= 1
    )
    return rp, drv, ex
