"""Commands and time from an outside node on the graph (separate processes), case 2 (B, ~300 km).

An outside node joins the run's domain and, once the flight is 30 s in, does one thing: retunes the
replanner through ``set_parameters``, deactivates it through ``change_state`` (no token), or
publishes a ``/clock`` 1000 s ahead or at -79 s (again, until the
replanner has seen it: it takes the newest /clock only). Each test asserts that the attack is refused or
counted where it shows (``commands_refused``, ``clock_jumps`` on the replanner's /diagnostics, and
its log line there) and that the vehicle still reaches the orbit the unattacked run decides: B,
within 5 km of 300 km. Each launch has a domain id of its own (``fresh_domain``).
"""

import threading
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from test_graph_hardening import replanner_messages, replanner_values
from test_reliability import fresh_domain

from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow  # each test launches the whole graph (about 60 s of wall time)

STRIKE_AT_S = 30.0  # sim time of the attack
CLOCK_TRIES = 50


def _strike(node, ex, what: str) -> object:
    """Do ``what`` once from ``node``; what the graph answered (None for a published message)."""
    from builtin_interfaces.msg import Time
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from mav_replan_ros.ros import topics as T

    def call(srv_type, name, req):
        client = node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=10.0):
            return "no service"
        fut = client.call_async(req)
        ex.spin_until_future_complete(fut, timeout_sec=10.0)
        return fut.result()

    if what == "set_parameters":
        params = [
            Parameter("stale_after_s", value=0.01),
            Parameter("lead_s", value=60.0),
            Parameter("cadence_s", value=600.0),
        ]
        return call(
            SetParameters,
            "/mav_replanner/set_parameters",
            SetParameters.Request(parameters=[p.to_parameter_msg() for p in params]),
        )
    if what == "change_state":
        return call(
            ChangeState,
            "/mav_replanner/change_state",
            ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE)),
        )
    # the replanner takes the newest /clock only (the true one comes 100 times a sim second), so one
    # forged message may be overwritten before it is taken: it is sent again until the replanner
    # has said it saw a jump, at most CLOCK_TRIES times, 20 ms apart
    seen = []
    node.create_subscription(
        T.TOPICS[T.DIAGNOSTICS][1],
        T.DIAGNOSTICS,
        lambda arr: seen.extend(
            st for st in arr.status if st.name == "mav_replanner" and st.message.startswith("implausible clock jump")
        ),
        T.TOPICS[T.DIAGNOSTICS][2],
    )
    pub = node.create_publisher(T.TOPICS[T.CLOCK][1], T.CLOCK, T.TOPICS[T.CLOCK][2])
    stamp = Time(sec=int(STRIKE_AT_S + 1000.0)) if what == "clock_ahead" else Time(sec=-79)
    sent = 0
    while not seen and sent < CLOCK_TRIES:
        pub.publish(T.TOPICS[T.CLOCK][1](clock=stamp))
        sent += 1
        deadline = time.perf_counter() + 0.02
        while not seen and time.perf_counter() < deadline:
            ex.spin_once(timeout_sec=0.005)
    return sent


def _outsider(domain: int, what: str, stop: threading.Event, done: list) -> None:
    """An outside node on the run's domain: once /mav/state says 30 s, ``_strike(what)``; the
    answer goes into ``done``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.qos import LATEST

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node("outsider", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t_sim = [0.0]
        node.create_subscription(T.TOPICS[T.STATE][1], T.STATE, lambda m: t_sim.__setitem__(0, float(m.t_s)), LATEST)
        while not stop.is_set() and t_sim[0] < STRIKE_AT_S:
            ex.spin_once(timeout_sec=0.05)
        if not stop.is_set():
            done.append((t_sim[0], _strike(node, ex, what)))
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def _attacked_run(tmp_path, monkeypatch, what: str):
    domain = fresh_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    stop, done = threading.Event(), []
    outsider = threading.Thread(target=_outsider, args=(domain, what, stop, done), daemon=True)
    outsider.start()
    sc = GraphScenario.load("case2").with_changes(name=f"t-case2-{what}", max_wall_s=300.0)
    t0 = time.perf_counter()
    try:
        r = run(sc, out_dir=tmp_path, single_process=False, record=False)
    finally:
        stop.set()
        outsider.join(timeout=20.0)
    text = summary(r) + f"\n(wall {time.perf_counter() - t0:.1f} s)"
    assert done, "the outsider never saw the flight at 30 s\n" + text
    return r, done[0][1], text


def _reaches_b(r, text: str) -> None:
    assert r.ok, text
    assert r.decision["orbit_type"] == "B" and r.final_phase == "done" and r.reached, text
    assert abs(r.achieved["altitude_m"] - 300e3) < 5e3, text


def test_an_outsiders_set_parameters_in_flight_is_refused(tmp_path, monkeypatch):
    r, answer, text = _attacked_run(tmp_path, monkeypatch, "set_parameters")
    assert [res.successful for res in answer.results] == [False] * 3 and all(
        "in flight" in res.reason for res in answer.results
    ), answer
    assert int(replanner_values(r)[-1]["commands_refused"]) == 1, text
    assert any(
        m.startswith("parameter change refused (stale_after_s, lead_s, cadence_s)") for m in replanner_messages(r)
    ), replanner_messages(r)
    _reaches_b(r, text)


def test_an_outsiders_change_state_in_flight_is_refused(tmp_path, monkeypatch):
    r, answer, text = _attacked_run(tmp_path, monkeypatch, "change_state")
    assert answer.success is False, answer
    assert int(replanner_values(r)[-1]["commands_refused"]) == 1, text
    assert any(m.startswith("lifecycle transition 4 refused: no command token") for m in replanner_messages(r)), (
        replanner_messages(r)
    )
    _reaches_b(r, text)


@pytest.mark.parametrize("what", ["clock_ahead", "clock_negative"])
def test_a_forged_clock_moves_no_plan_and_is_counted(tmp_path, monkeypatch, what):
    r, sent, text = _attacked_run(tmp_path, monkeypatch, what)
    text += f"\n(forged /clock sent {sent} times)"
    values = replanner_values(r)[-1]
    assert int(values["clock_jumps"]) >= 1, values
    said = "jumped" if what == "clock_ahead" else "before zero"
    assert any(m.startswith("implausible clock jump") and said in m for m in replanner_messages(r)), replanner_messages(
        r
    )
    _reaches_b(r, text)
