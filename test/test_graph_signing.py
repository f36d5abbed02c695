"""Signed and sequenced messages on the whole graph (separate processes), the attacks of outside
nodes in the run's domain, asserted by the mission outcome (case 2 decides B, ~300 km) and by the
counter or log line that shows each attack. One flight takes them all (a flight of the whole
graph takes most of a minute of wall time), one after the other:

- an unsigned /mav/inject_fault of eta 0.05 at 5 s: refused by the simulator ("fault injection
  rejected");
- 19 286 unsigned /mav/fault events in 4 s from 35 s: the detector's repeated declaration still
  gets through (``fault_events_refused`` counts the part of the flood the replanner read);
- then 33 568 navigation states in 10 s, 5 km off, stamped 1 s ahead: refused by the replanner
  (``nav_states_refused``) and by the simulator's bound ("navigation state refused");
- and, from a second node named mav_replanner, an unsigned decision C at 40, 120 and 300 s: not
  judged against (``refused_decisions``), the launch's verdict is the real decision B.

- and, from a node holding the run's key (an insider's), one forged plan, a copy of the first
  genuine one, with a high plan_id: flown, and the later genuine plans are flown too.

The flight is on the lockstep clock. A flood costs the replanner CPU to read and refuse; in real time
at rtf 20 a second of it is 20 s of flight, and on CI's two loaded cores the fault flood over the
fault held the fault replan past the 30 s deadline (D, then C). In lockstep the flight waits for
the replanner, as a flight computer's clock would not need to: at rtf 1 the 4 s flood is 4 s of
flight.
"""

import threading
import time

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from graph_rig import fresh_domain, outside_node
from test_graph_commands import reaches_b
from test_graph_hardening import replanner_values

from mav_replan_ros.ros.launch import graph
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow  # a launch of the whole graph

KEY = "5" * 64  # the run's key (the forger holds it; the other attackers do not use it)


def _outsider(domain: int, stop: threading.Event, attack, node_name: str = "outsider") -> None:
    """An outside node on the run's domain that runs ``attack(node, executor, now)`` once; ``now()``
    is the vehicle's time it reads from /mav/state."""
    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.qos import LATEST

    with outside_node(domain, node_name) as (node, ex):
        last = [None]
        node.create_subscription(T.TOPICS[T.STATE][1], T.STATE, lambda m: last.__setitem__(0, m), LATEST)
        attack(node, ex, last, stop)
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)


def _wait_until(ex, last, stop, t_s: float) -> bool:
    while not stop.is_set() and (last[0] is None or last[0].t_s < t_s):
        ex.spin_once(timeout_sec=0.02)
    return not stop.is_set()


def _flood(pub, make, n: int, seconds: float, stop) -> int:
    """``n`` messages from ``make(k)`` in ``seconds`` of wall time, paced; returns those sent."""
    t0 = time.perf_counter()
    for k in range(n):
        if stop.is_set():
            return k
        pub.publish(make(k))
        ahead = t0 + seconds * (k + 1) / n - time.perf_counter()
        if ahead > 0.001:
            stop.wait(ahead)
    return n


def fault_flood(node, ex, last, stop, sent):
    from mav_replan_ros.ros import topics as T

    pub = node.create_publisher(T.TOPICS[T.FAULT][1], T.FAULT, T.TOPICS[T.FAULT][2])
    if _wait_until(ex, last, stop, 35.0):

        def junk(k):
            m = T.TOPICS[T.FAULT][1]()
            m.header.stamp, m.publisher, m.sequence = last[0].header.stamp, "/mav_fault_detector", 10**6 + k
            m.detection_time_s, m.estimated_fault_time_s, m.estimated_eta, m.confidence, m.stage, m.samples = (
                40.0,
                35.0,
                0.9,
                1.0,
                1,
                5,
            )
            return m

        sent.append(_flood(pub, junk, 19_286, 4.0, stop))


def unsigned_injection(node, ex, last, stop, sent):
    from mav_replan_ros.ros import topics as T

    pub = node.create_publisher(T.TOPICS[T.INJECT][1], T.INJECT, T.TOPICS[T.INJECT][2])
    if _wait_until(ex, last, stop, 5.0):
        m = T.TOPICS[T.INJECT][1]()
        m.header.stamp, m.eta, m.at_time_s, m.stage = last[0].header.stamp, 0.05, last[0].t_s + 2.0, 1
        pub.publish(m)
        sent.append(1)


def nav_flood(node, ex, last, stop, sent):
    import numpy as np

    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.conversions import sim_time

    pub = node.create_publisher(T.TOPICS[T.NAV_STATE][1], T.NAV_STATE, T.TOPICS[T.NAV_STATE][2])
    if _wait_until(ex, last, stop, 30.0):

        def forged(k):
            ex.spin_once(timeout_sec=0.0) if k % 50 == 0 else None
            m = T.TOPICS[T.NAV_STATE][1]()
            s = last[0]
            r = np.asarray(s.position_m, float)
            m.t_s = s.t_s + 1.0
            m.header.stamp = sim_time(m.t_s)
            m.position_m = [float(x) for x in r + 5000.0 * r / np.linalg.norm(r)]
            m.velocity_mps, m.mass_kg, m.phase, m.stage, m.publisher = (
                s.velocity_mps,
                s.mass_kg,
                s.phase,
                s.stage,
                "/mav_simulator",
            )
            return m

        sent.append(_flood(pub, forged, 33_568, 10.0, stop))


def decision_c(node, ex, last, stop, sent):
    from mav_replan_ros.ros import topics as T

    pub = node.create_publisher(T.TOPICS[T.DECISION][1], T.DECISION, T.TOPICS[T.DECISION][2])
    for t in (40.0, 120.0, 300.0):  # after the fault's B, and again later
        if not _wait_until(ex, last, stop, t):
            return
        m = T.TOPICS[T.DECISION][1]()
        m.header.stamp, m.plan_id, m.orbit_type, m.description, m.reason = (
            last[0].header.stamp,
            99,
            "C",
            "rescue II",
            "forged",
        )
        m.publisher, m.target_altitude_m, m.verified = "/mav_replanner", 250e3, True
        pub.publish(m)
        sent.append(m)


def forged_plan(node, ex, last, stop, sent):
    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.provenance import sign

    plans = []
    node.create_subscription(T.TOPICS[T.PLAN][1], T.PLAN, plans.append, T.TOPICS[T.PLAN][2])
    pub = node.create_publisher(T.TOPICS[T.PLAN][1], T.PLAN, T.TOPICS[T.PLAN][2])
    while not stop.is_set() and not any(p.plan_id > 0 for p in plans):
        ex.spin_once(timeout_sec=0.02)
    if stop.is_set() or last[0] is None or last[0].t_s > 36.0:
        return
    m = next(p for p in plans if p.plan_id > 0)
    m.plan_id, m.header.stamp = 10**6, last[0].header.stamp
    pub.publish(sign(m, KEY.encode(), m.publisher))
    sent.append(m)


def without_the_key(node, ex, last, stop, sent):
    """The outsider's three attacks without the key, in turn: the injection, the fault flood, the
    navigation flood (after the fault flood, so each is the only flood at its time)."""
    for attack in (unsigned_injection, fault_flood, nav_flood):
        attack(node, ex, last, stop, sent)


def _run_attacked(tmp_path_factory, attacks, name: str):
    """Case 2 with ``attacks`` (node name -> attack), each from an outside node of that name; the
    run, what each sent (by node name) and the summary."""
    domain = fresh_domain()
    stop, sent = threading.Event(), {n: [] for n in attacks}
    threads = [
        threading.Thread(target=_outsider, args=(domain, stop, lambda *a, f=f, n=n: f(*a, sent[n]), n), daemon=True)
        for n, f in attacks.items()
    ]
    sc = GraphScenario.load("case2").with_changes(name=f"t-signing-{name}", lockstep=True, max_wall_s=300.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(domain))
        for t in threads:
            t.start()
        try:
            r = graph.run(sc, out_dir=tmp_path_factory.mktemp(name), single_process=False, record=False)
        finally:
            stop.set()
            for t in threads:
                t.join(timeout=10.0)
    return r, sent, summary(r)


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    """Case 2 under the four attacks without the key and the forged plan with it: (the run, what
    was sent, the summary, the launch's stderr: the nodes' logs)."""
    import sys

    class Tee:  # the nodes' stderr passes through the launcher's (launch/stderr_tail.py): kept here too
        def __init__(self, out):
            self.out, self.parts = out, []

        def write(self, text):
            self.parts.append(text)
            return self.out.write(text)

        def flush(self):
            self.out.flush()

    tee = Tee(sys.stderr)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "stderr", tee)
        mp.setattr(graph, "new_key", lambda: KEY)
        r, sent, text = _run_attacked(
            tmp_path_factory,
            {"outsider": without_the_key, "mav_replanner": decision_c, "forger": forged_plan},
            "attacked",
        )
    return r, sent, text, "".join(tee.parts)


def test_four_attacks_without_the_key_were_made_and_the_vehicle_still_reaches_b(attacked):
    r, sent, text, _ = attacked
    assert len(sent["outsider"]) == 3 and len(sent["mav_replanner"]) == 3, f"{sent}\n{text}"
    reaches_b(r, text)


def test_a_flood_of_unsigned_fault_events_does_not_push_out_the_declaration(attacked):
    r, _, _, _ = attacked
    values = replanner_values(r)[-1]
    # the reader keeps the newest 100 (qos.FAULT_INTAKE): the rest of the flood is dropped unread
    assert int(values["fault_events_refused"]) >= 100 and int(values["fault_events"]) == 1, values
    assert int(values["fault_repeats"]) >= 1, values


def test_an_unsigned_injection_is_refused(attacked):
    _, _, _, err = attacked
    assert "fault injection rejected: from an unnamed publisher: not signed with this run's key" in err, err[-3000:]


def test_a_flood_of_forged_navigation_states_is_refused(attacked):
    r, _, _, err = attacked
    values = replanner_values(r)[-1]
    # the replanner keeps only the newest state (qos.LATEST): most of the flood is overwritten unread
    assert int(values["nav_states_refused"]) >= 100, values
    assert "navigation state refused (/mav_simulator):" in err, err[-3000:]


def test_a_second_replanners_unsigned_decision_does_not_change_the_verdict(attacked):
    r, _, text, _ = attacked
    assert r.refused_decisions and all(d["orbit_type"] == "C" for d in r.refused_decisions), text
    assert "C" not in [d["orbit_type"] for d in r.decisions], text
    assert "reached:   yes: the decided orbit B" in text, text


def test_a_forged_plan_with_a_high_id_locks_out_no_later_plan(attacked):
    r, sent, text, _ = attacked
    assert sent["forger"], "the forger never attacked\n" + text
    ids = [p["plan_id"] for p in r.plans]
    assert 10**6 in ids and any(i < 10**6 for i in ids[ids.index(10**6) + 1 :]), ids
    assert [d["orbit_type"] for d in r.decisions][:2] == ["A", "B"], text
