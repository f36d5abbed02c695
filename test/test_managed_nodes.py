"""Managed nodes (ros/managed.py): a node does nothing until configured,
works only while active, and releases what it made; configure runs the replanner's warm-up solves,
which size the first look-aheads; a refused configure says why in one line; an
exception in a transition is reported on /diagnostics."""

import pytest

from mav_replan_ros.core.flight.latency import look_ahead

pytest.importorskip("rclpy")

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from graph_rig import fresh_domain, key_file
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.ros import topics as T


@pytest.fixture
def ctx():
    c = Context()
    rclpy.init(context=c, domain_id=fresh_domain())
    yield c
    rclpy.try_shutdown(context=c)


def test_the_replanner_through_its_lifecycle(ctx):
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode

    node = ReplannerNode(context=ctx, solver_process=False, key_file=key_file("k"), lead_s=0.0)
    try:
        assert not node.configured and not node.active and not hasattr(node, "solver")  # nothing built yet
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS and node.configured
        periodic, warm = node.loop.cycle.solved  # the warm-up: a periodic replan, then a fault replan
        assert not periodic.urgent and warm.urgent and warm.iterations > 0 and warm.compute_s > 0
        diag = node.diagnostic_values()  # the latency's split, the warm-up's so far
        parts = {k: float(diag[f"latency_{k}_p50_ms"]) for k in ("guess", "build", "conic", "verification", "other")}
        assert (
            parts["build"] > 0
            and parts["conic"] > 0
            and parts["verification"] > 0
            and sum(parts.values()) <= 1e3 * max(warm.compute_s, periodic.compute_s) * 1.01
        )
        la = node.loop.cycle.params.look_ahead
        assert look_ahead(la, node.loop.cycle.solved, True, 10.0) >= min(
            la.margin_fault * 10.0 * warm.compute_s, la.max_s
        )  # sized on them, not on the prior
        assert look_ahead(la, node.loop.cycle.solved, False, 10.0) == max(
            la.min_s, min(la.margin_periodic * 10.0 * periodic.compute_s, la.max_s)
        )
        assert not list(node.timers)
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS and node.active and list(node.timers)
        assert node.counters["decisions"] == 1  # the nominal decision, published on activation
        assert (
            node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS and not node.active and not list(node.timers)
        )
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS and node.counters["decisions"] == 1  # once
        node.trigger_deactivate()
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS and not node.configured
    finally:
        node.destroy_node()


def test_a_refused_configure_leaves_the_node_unconfigured_with_its_reason(ctx, tmp_path):
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode

    node = SimulatorNode(context=ctx, config_dir=str(tmp_path / "missing"))
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert not node.configured and "missing" in node.last_error and "\n" not in node.last_error
        with pytest.raises(InputError, match="configure failed"):
            node.bring_up()
    finally:
        node.destroy_node()


def test_an_exception_in_a_transition_is_reported_on_diagnostics(ctx, monkeypatch):
    from mav_replan_ros.ros.nodes.detector import DetectorNode

    got = []
    listener = rclpy.create_node("diag_listener", context=ctx)
    listener.create_subscription(DiagnosticArray, T.DIAGNOSTICS, got.append, T.TOPICS[T.DIAGNOSTICS][2])
    node = DetectorNode(context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(listener)
    try:
        monkeypatch.setattr(node, "setup", lambda: (_ for _ in ()).throw(RuntimeError("a defect in setup")))
        node.trigger_configure()
        assert not node.configured and any(p.topic_name == T.DIAGNOSTICS for p in node.publishers)  # made to report it
        for _ in range(100):
            ex.spin_once(timeout_sec=0.05)
            if got:
                break
        (status,) = got[-1].status
        assert (
            status.name == "mav_fault_detector"
            and status.level == b"\x02"
            and "lifecycle error: configure raised RuntimeError: a defect in setup" in status.message
        )
    finally:
        node.destroy_node()
        listener.destroy_node()
