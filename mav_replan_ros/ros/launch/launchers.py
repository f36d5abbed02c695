"""The two ways to run the graph: all nodes in this process on one executor, or each node in a
process of its own with only the monitor here."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from ...runtime import interrupt
from .. import topics as T
from ..names import ROOT, remap_args
from ..node_parameters import params_file
from ..runner import LAUNCHER_ENV, events_executor
from .lifecycle import LifecycleDriver
from .monitor import Monitor
from .parameters import ros_args
from .result import RunResult
from .scenario import GraphScenario
from .stderr_tail import drain, last_words, with_stderr_tail


def _listeners(record: bool) -> dict:
    """The simulator's start-up wait: the state's subscribers (monitor, detector; the scene and the
    recorder when recorded) and the navigation state's (replanner, recorder)."""
    return {"wait_for_subscribers": 2 + 2 * int(record), "wait_for_nav_subscribers": 1 + int(record)}


def _unmanaged(record: bool) -> tuple[str, ...]:
    """The node processes started beside the managed ones: the recorder and the scene (the view's
    geometry, which only the recording and its live Foxglove view read) when recorded, the
    detector and the replanner always."""
    return ("recorder",) * record + ("detector",) + ("scene",) * record + ("replanner",)


def _managed(record: bool) -> tuple[str, ...]:
    """The managed nodes in their activation order (the simulator last: its clock starts it all)."""
    return tuple(n for n in T.MANAGED_NODES if record or n != "mav_recorder")


# how long the activations wait for the recorder to subscribe to every managed node's transitions [s]
RECORDER_MATCH_S = 30.0  # (from the recorder's configure: the other node processes may still be starting)


def _recorder_listens(mon_node, record: bool, executor, abort=lambda: False) -> str:
    """Once the recorder is configured (the first of the managed nodes), before any other is:
    wait (``RECORDER_MATCH_S`` at most) until this launcher's graph shows each managed node's
    transition events published and subscribed to (by the recorder). They are volatile, so one
    published before the recorder's reader matched is not in the recording (measured: a loaded
    fresh clone's recording without the replanner's and the simulator's activations). '' when it
    is so or the time ran out (said in a warning: a recording without a transition fails no
    flight); "a node process ended" when ``abort()`` (which records the failure) says so."""
    if not record:
        return ""
    aborted = False

    def ready() -> bool:
        nonlocal aborted
        aborted = aborted or abort()
        seen = (mon_node.count_subscribers(t) >= 1 and mon_node.count_publishers(t) >= 1 for t in T.TRANSITION_EVENTS)
        return aborted or all(seen)

    if not _spin_until(executor, ready, time.perf_counter() + RECORDER_MATCH_S):
        mon_node.get_logger().warning(
            f"the recorder's transition_event subscriptions not seen in {RECORDER_MATCH_S:g} s: "
            "some transitions may be missing from the recording"
        )
    return "a node process ended" if aborted else ""


def _spin_once(executor, timeout_s: float) -> None:
    """One step of ``executor``, then a SIGTERM that came raised here (:mod:`...runtime.interrupt`)."""
    executor.spin_once(timeout_sec=timeout_s)
    interrupt.check()


def _spin_until(executor, cond, deadline: float) -> bool:
    while time.perf_counter() < deadline:
        _spin_once(executor, 0.05)
        if cond():
            return True
    return False


def _executor(kind: str, ctx):
    """rclpy's EventsExecutor for ``kind`` "events", else a four-thread MultiThreadedExecutor."""
    if kind == "events":
        return events_executor(ctx)
    from rclpy.executors import MultiThreadedExecutor

    return MultiThreadedExecutor(num_threads=4, context=ctx)


def _init_args(ns: str) -> list[str] | None:
    """The arguments of a context whose every node is under ``ns`` (None at the root: rclpy's own)."""
    return ["mav-replan", "--ros-args", *remap_args(ns)] if ns != ROOT else None


def run_single(
    sc: GraphScenario,
    params: dict,
    result: RunResult,
    record: bool,
    executor: str = "events",
    key: bytes = b"",
    ns: str = ROOT,
) -> None:
    """Every node in this process, on one isolated context and one ``executor`` (``key``: the run's,
    the monitor's), all under the namespace ``ns`` (the context's global remappings)."""
    import rclpy
    from rclpy.context import Context

    from ..nodes.detector import DetectorNode
    from ..nodes.recorder import RecorderNode
    from ..nodes.replanner import ReplannerNode
    from ..nodes.scene import SceneNode
    from ..nodes.simulator import SimulatorNode

    ctx = Context()
    rclpy.init(args=_init_args(ns), context=ctx, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    nodes = []
    try:
        mon_node = rclpy.create_node("mav_launch_monitor", context=ctx)
        mon = Monitor(mon_node, sc, result, key)
        rec = RecorderNode(context=ctx, **params["recorder"]) if record else None
        sim_params = dict(params["simulator"], **_listeners(record))
        rp_params = dict(params["replanner"], liveliness_heartbeat=True)  # see qos.py
        nodes = [mon_node] + ([rec] if rec else []) + [DetectorNode(context=ctx, **params["detector"])]
        if record:  # the view's geometry: see _unmanaged
            nodes.append(SceneNode(context=ctx, **params["scene"]))
        nodes += [ReplannerNode(context=ctx, **rp_params), SimulatorNode(context=ctx, **sim_params)]
        ex = _executor(executor, ctx)
        for n in nodes:
            ex.add_node(n)
        driver = LifecycleDriver(mon_node, lambda t: _spin_once(ex, t), _managed(record), key=key)
        if why := driver.bring_up(_managed(record), after_first=lambda: _recorder_listens(mon_node, record, ex)):
            result.node_failures.append(why)
        else:
            _spin_until(ex, mon.finished, time.perf_counter() + sc.max_wall_s)
        _spin_until(ex, lambda: False, time.perf_counter() + 0.3)  # let the last messages reach the recorder
        _bring_down(driver, record, result)
        ex.shutdown()
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _bring_down(driver: LifecycleDriver, record: bool, result: RunResult) -> None:
    """After a flight no node failed in, every managed node deactivated (signed transitions)."""
    if not result.node_failures:
        why = driver.bring_down(_managed(record))
        if why and not result.node_failures:  # (a node that died meanwhile is named already)
            result.node_failures.append(why)


def node_process(name: str, params: dict, env: dict, ns: str = ROOT) -> subprocess.Popen:
    """Start node ``name`` (``mav_replan_ros.ros.nodes.<name>``) as its own process, with ``params``
    and under namespace ``ns``; the launch starts every node of a multi-process graph with it."""
    return with_stderr_tail(
        [sys.executable, "-m", f"mav_replan_ros.ros.nodes.{name}"]
        + ros_args(params, params_file(name))
        + remap_args(ns),
        dict(env, **{LAUNCHER_ENV: str(os.getpid())}),  # bound to this launcher's life (runner.py)
    )


def _reap(procs: dict) -> None:
    """Clean shutdown: SIGINT, then SIGTERM, then SIGKILL; every child is reaped, its stderr passed on."""
    for sig, grace in ((signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        alive = [p for p in procs.values() if p.poll() is None]
        for p in alive:
            p.send_signal(sig)
        for p in alive:
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
    for p in procs.values():
        drain(p)


def _early_exit(procs: dict, result: RunResult) -> bool:
    """True, and the failure recorded, when a node process has ended before the launcher ended it."""
    for name, p in procs.items():
        rc = p.poll()
        if rc is not None:
            result.node_failures.append(f"node {name} exited early with status {rc}{last_words(p)}")
            return True
    return False


def _shutdown_failures(procs: dict, result: RunResult) -> None:
    """In a run no node failed before its end, a node process that ended with a non-zero status
    (a crash in its last callbacks or its shutdown, or one that had to be killed) is a failure,
    named. (After an earlier failure, nodes still starting up may die of the SIGINT: not news.)"""
    if result.node_failures:
        return
    for name, p in procs.items():
        rc = p.returncode
        if rc not in (0, None):
            how = (
                "was killed: it did not stop on SIGINT or SIGTERM"
                if rc == -signal.SIGKILL
                else f"exited with status {rc} at shutdown{last_words(p)}"
            )
            result.node_failures.append(f"node {name} {how}")


def run_multi(
    sc: GraphScenario, params: dict, result: RunResult, record: bool, env: dict, key: bytes = b"", ns: str = ROOT
) -> None:
    """Each node its own process (``python -m mav_replan_ros.ros.nodes.<name>``), the monitor here,
    all under the namespace ``ns``.

    Fails fast: a node process that ends on its own (a crash, a kill, a bad parameter) ends the
    run at once, and the failure names the node and its exit status."""
    import rclpy
    from rclpy.context import Context

    procs: dict[str, subprocess.Popen] = {}
    ctx = Context()
    rclpy.init(args=_init_args(ns), context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        mon_node = rclpy.create_node("mav_launch_monitor", context=ctx)
        mon = Monitor(mon_node, sc, result, key)
        # the EventsExecutor takes events in arrival order: the monitor reads plans and decisions
        # from deep queues (qos.RECORD_IN), so a flood before one does not displace it
        ex = _executor("events", ctx)
        ex.add_node(mon_node)
        for name in _unmanaged(record):
            procs[name] = node_process(name, params[name], env, ns)
        procs["simulator"] = node_process("simulator", dict(params["simulator"], **_listeners(record)), env, ns)

        def listening() -> str:
            """Activate the simulator once the others listen (state, navigation state, fault subscribers)."""
            want = _listeners(record)
            _spin_until(
                ex,
                lambda: (
                    (
                        mon_node.count_subscribers(T.STATE) >= want["wait_for_subscribers"]
                        and mon_node.count_subscribers(T.NAV_STATE) >= want["wait_for_nav_subscribers"]
                        and mon_node.count_subscribers(T.FAULT) >= 2
                    )
                    or _early_exit(procs, result)
                ),
                time.perf_counter() + 30.0,
            )
            return ""

        driver = LifecycleDriver(
            mon_node, lambda t: _spin_once(ex, t), _managed(record), abort=lambda: _early_exit(procs, result), key=key
        )
        why = driver.bring_up(
            _managed(record),
            before_last=listening,
            after_first=lambda: _recorder_listens(mon_node, record, ex, lambda: _early_exit(procs, result)),
        )
        if why and not result.node_failures:
            result.node_failures.append(why)
        if not result.node_failures:
            _spin_until(ex, lambda: mon.finished() or _early_exit(procs, result), time.perf_counter() + sc.max_wall_s)
            _spin_until(ex, lambda: False, time.perf_counter() + 0.5)
            _bring_down(driver, record, result)
        ex.shutdown()
        mon_node.destroy_node()
    finally:
        _reap(procs)
        rclpy.try_shutdown(context=ctx)
    result.exit_codes = {k: p.returncode for k, p in procs.items()}
    _shutdown_failures(procs, result)
