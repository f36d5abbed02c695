"""Commands and time from an outside node on the graph (separate processes), case 2 (B, ~300 km).

An outside node joins the run's domain and, once the flight is 30 s in, does four things, one after
the other: retunes the replanner through ``set_parameters``, deactivates it through ``change_state``
(no token), publishes a ``/clock`` 1000 s ahead, then one at -79 s (each again until the replanner
has said it saw it: it takes the newest /clock only). One flight takes them all (a flight of the
whole graph is most of a minute of wall time): each test asserts that its attack is refused or counted
where it shows (``commands_refused``, ``clock_jumps`` on the replanner's /diagnostics, and its log
line there), and the vehicle still reaches the orbit the unattacked run decides: B, within 5 km of
300 km. The launch has a domain id of its own (``fresh_domain``).
"""

import threading
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from graph_rig import fresh_domain, outside_node
from test_graph_hardening import replanner_messages, replanner_values

from mav_replan_ros.ros.commands import REPORT_PERIOD_S
from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow  # the module launches the whole graph once (about 45 s of wall time)

STRIKE_AT_S = 30.0  # sim time of the first attack
STRIKES = ("set_parameters", "change_state", "clock_ahead", "clock_negative")
CLOCK_TRIES = 150  # forged /clock messages at most, 20 ms apart (a jump is reported at most once a second)
CLOCK_SAYS = {"clock_ahead": "jumped", "clock_negative": "before zero"}  # in its "implausible clock jump" line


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
            st
            for st in arr.status
            if st.name == "mav_replanner"
            and st.message.startswith("implausible clock jump")
            and CLOCK_SAYS[what] in st.message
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


def _outsider(domain: int, stop: threading.Event, done: dict) -> None:
    """An outside node on the run's domain: once /mav/state says 30 s, each of ``STRIKES`` in turn;
    each answer goes into ``done``, by strike."""
    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.qos import LATEST

    with outside_node(domain, "outsider") as (node, ex):
        t_sim = [0.0]
        node.create_subscription(T.TOPICS[T.STATE][1], T.STATE, lambda m: t_sim.__setitem__(0, float(m.t_s)), LATEST)
        while not stop.is_set() and t_sim[0] < STRIKE_AT_S:
            ex.spin_once(timeout_sec=0.05)
        for what in STRIKES:
            if not stop.is_set():
                done[what] = _strike(node, ex, what)
            # the replanner reports a refusal or a clock jump at most once per REPORT_PERIOD_S of
            # wall time: the next strike comes after that, so that each one has its own line
            deadline = time.perf_counter() + REPORT_PERIOD_S + 0.2
            while not stop.is_set() and time.perf_counter() < deadline:
                ex.spin_once(timeout_sec=0.05)
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    """Case 2 attacked by the outsider: (the run, the outsider's answers by strike, the summary)."""
    domain = fresh_domain()
    stop, done = threading.Event(), {}
    outsider = threading.Thread(target=_outsider, args=(domain, stop, done), daemon=True)
    sc = GraphScenario.load("case2").with_changes(name="t-case2-attacked", max_wall_s=300.0)
    t0 = time.perf_counter()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        outsider.start()
        try:
            r = run(sc, out_dir=tmp_path_factory.mktemp("attacked"), single_process=False, record=False)
        finally:
            stop.set()
            outsider.join(timeout=20.0)
    text = summary(r) + f"\n(wall {time.perf_counter() - t0:.1f} s; the outsider's answers {done})"
    return r, done, text


def reaches_b(r, text: str) -> None:
    """The attacked case 2 reached its unattacked decision: B, within 5 km of 300 km."""
    assert r.ok, text
    assert r.decision["orbit_type"] == "B" and r.final_phase == "done" and r.reached, text
    assert abs(r.achieved["altitude_m"] - 300e3) < 5e3, text


def test_the_outsider_struck_four_times_and_the_vehicle_still_reaches_b(attacked):
    r, done, text = attacked
    assert tuple(done) == STRIKES, "the outsider did not strike each time\n" + text
    assert int(replanner_values(r)[-1]["commands_refused"]) == 2, text  # set_parameters, change_state
    reaches_b(r, text)


def test_an_outsiders_set_parameters_in_flight_is_refused(attacked):
    r, done, text = attacked
    answer = done.get("set_parameters")
    assert answer is not None and [res.successful for res in answer.results] == [False] * 3, text
    assert all("in flight" in res.reason for res in answer.results), answer
    assert any(
        m.startswith("parameter change refused (stale_after_s, lead_s, cadence_s)") for m in replanner_messages(r)
    ), replanner_messages(r)


def test_an_outsiders_change_state_in_flight_is_refused(attacked):
    r, done, text = attacked
    answer = done.get("change_state")
    assert answer is not None and answer.success is False, text
    assert any(m.startswith("lifecycle transition 4 refused: no command token") for m in replanner_messages(r)), (
        replanner_messages(r)
    )


@pytest.mark.parametrize("what", ["clock_ahead", "clock_negative"])
def test_a_forged_clock_moves_no_plan_and_is_counted(attacked, what):
    r, done, text = attacked
    assert isinstance(done.get(what), int) and done[what] < CLOCK_TRIES, text  # seen before the tries ran out
    assert int(replanner_values(r)[-1]["clock_jumps"]) >= 2, text  # one ahead, one before zero
    assert any(m.startswith("implausible clock jump") and CLOCK_SAYS[what] in m for m in replanner_messages(r)), (
        replanner_messages(r)
    )
