"""Two vehicles in one ROS domain at once, each under a namespace of its own, each on its own
lockstep clock (its simulator waits for its own replanner only): paper case 2 under /veh1 (every
node its own process, ``-r __ns:=/veh1``) and the fault-free flight under /veh2 (a second
``mav-replan launch --single-process``, its nodes namespaced through their context, started once
/veh1/clock ticks: so the two fly at once however long either takes to start (started first, it
can land before a loaded machine has brought veh1 up). Each reaches its own decided orbit;
neither acts on, or even receives, the other's plans, faults or clock (each launch has its key,
so a vehicle would refuse the other's messages: the counters of refused messages stay 0 because
none arrive). The recordings hold their vehicle's topics under its namespace, with rosbag2's
``offered_qos_profiles``, and what the best-effort telemetry subscriptions lost is measured
(qos.py states it)."""

import functools
import os
import subprocess
import sys
import threading
import time

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from graph_rig import fresh_domain, outside_node, spin_until

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow


DECODED = ("/mav/state", "/mav/plan", "/mav/decision", "/mav/fault")  # of each vehicle, for the tests below


@functools.lru_cache(maxsize=4)
def _read(mcap):
    """(channels: recorded name -> (schema, offered QoS rows), counts: recorded name -> messages,
    decoded: [(recorded name, message)] of /diagnostics and the ``DECODED`` topics only: decoding
    all of a flight's messages took ~40 s a recording). Read once per recording."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        s = reader.get_summary()
        channels = {
            c.topic: (s.schemas[c.schema_id].name, yaml.safe_load(c.metadata["offered_qos_profiles"]))
            for c in s.channels.values()
        }
        counts = {c.topic: s.statistics.channel_message_counts.get(i, 0) for i, c in s.channels.items()}
        wanted = [t for t in channels if t == T.DIAGNOSTICS or t.endswith(DECODED)]
        decoded = [(ch.topic, m) for _, ch, _, m in reader.iter_decoded_messages(topics=wanted)]
    return channels, counts, decoded


def _lost(counts, decoded, ns) -> dict:
    """Samples the recorder missed: the states' sequence has no gap when none is lost, and every
    state has its IMU sample."""
    seqs = sorted({m.sequence for t, m in decoded if t == f"{ns}/mav/state"})
    return {"states": seqs[-1], "states_lost": seqs[-1] - len(seqs), "imu_lost": seqs[-1] - counts[f"{ns}/mav/imu"]}


def _statuses(messages, name):
    return [
        {kv.key: kv.value for kv in st.values}
        for t, m in messages
        if t == "/diagnostics"
        for st in m.status
        if st.name == name
    ]


def _when_flying(domain: int, clock: str, start, started: list, timeout_s: float = 300.0) -> None:
    """Call ``start()`` (its result into ``started``) once ``clock`` ticks on ``domain``."""
    with outside_node(domain, "veh2_starter") as (node, ex):
        ticks: list = []
        node.create_subscription(T.TOPICS[T.CLOCK][1], clock, ticks.append, T.TOPICS[T.CLOCK][2])
        if spin_until(ex, lambda: bool(ticks), timeout=timeout_s):
            started.append(start())


@pytest.fixture(scope="module")
def two_vehicles(tmp_path_factory):
    domain = fresh_domain()
    out1, out2 = tmp_path_factory.mktemp("veh1"), tmp_path_factory.mktemp("veh2")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    launch2 = [sys.executable, "-m", "mav_replan_ros.cli.main", "launch", "--scenario", "nofault"]
    launch2 += ["--namespace", "veh2", "--single-process", "--lockstep", "--out", str(out2)]
    with open(out2 / "stdout", "w") as so, open(out2 / "stderr", "w") as se:
        started: list = []
        starter = threading.Thread(
            target=_when_flying,
            args=(domain, "/veh1/clock", lambda: subprocess.Popen(launch2, env=env, stdout=so, stderr=se), started),
            daemon=True,
        )
        starter.start()
        try:
            with pytest.MonkeyPatch.context() as mp:
                mp.setenv("ROS_DOMAIN_ID", str(domain))
                sc = GraphScenario.load("case2").with_changes(name="t-veh1", lockstep=True, max_wall_s=400.0)
                t0 = time.perf_counter()
                r1 = run(sc, out_dir=out1, single_process=False, namespace="veh1")
                wall1 = time.perf_counter() - t0
            starter.join(timeout=30.0)
            assert started, "veh2 was never started: /veh1/clock did not tick"
            rc2 = started[0].wait(timeout=400.0)
        finally:
            for other in started:
                if other.poll() is None:
                    other.kill()
                    other.wait()
    stdout2 = (out2 / "stdout").read_text()
    (mcap2,) = out2.glob("veh2-*.mcap")
    return r1, wall1, rc2, stdout2, mcap2


def test_two_vehicles_in_one_domain_each_reach_their_own_decided_orbit(two_vehicles):
    r1, wall1, rc2, stdout2, _ = two_vehicles
    print(
        f"\nveh1 (case 2, lockstep, multi-process): {wall1:.1f} s wall\n{summary(r1)}\n"
        f"veh2 (no fault, lockstep, one process):\n{stdout2}"
    )
    assert r1.ok, summary(r1)
    assert (
        r1.decisions[0]["orbit_type"] == "A" and r1.decision["orbit_type"] in ("B", "C") and r1.fault_event is not None
    )
    assert r1.namespace == "/veh1" and r1.mcap.name.startswith("veh1-t-veh1-")
    assert rc2 == 0 and stdout2.strip().splitlines()[-1] == "result:    ok: the decided orbit A was reached", stdout2
    assert "(topics under /veh2)" in stdout2


def test_neither_vehicle_sees_the_others_plans_faults_or_clock(two_vehicles):
    r1, _, _, _, mcap2 = two_vehicles
    # veh1: every plan and fault event its own, nothing refused (nothing of veh2's arrived)
    assert not r1.refused_fault_events and not r1.refused_decisions
    assert {p["publisher"] for p in r1.plans} == {"/veh1/mav_replanner"}
    assert {e["publisher"] for e in r1.fault_events} == {"/veh1/mav_fault_detector"}
    mine = [
        {kv["key"]: kv["value"] for kv in st["values"]}
        for d in r1.diagnostics
        for st in d["status"]
        if st["name"] == "veh1/mav_replanner"
    ]
    assert mine and all(
        st["name"].startswith("veh1/") for d in r1.diagnostics for st in d["status"]
    )  # the monitor keeps its own vehicle's
    last = mine[-1]
    assert (last["nav_states_refused"], last["clock_jumps"]) == ("0", "0"), last
    assert (
        int(last["fault_events"]) == len({e["sequence"] for e in r1.fault_events}) >= 1
    )  # it acted on its own detector's declarations
    said = [st["message"] for d in r1.diagnostics for st in d["status"]]
    refusals = [m for m in said if "refused" in m]
    print(f"\nveh1's replanner: {last['fault_events_refused']} fault events refused: {refusals}")
    assert not [m for m in said if "/veh2" in m], "veh1 heard of veh2"
    # veh2 flew no fault: its recording has no fault event and only its own fault-free plans
    _, _, messages2 = _read(mcap2)
    assert not [m for t, m in messages2 if t == "/veh2/mav/fault"]
    plans2 = [m for t, m in messages2 if t == "/veh2/mav/plan"]
    assert (
        plans2
        and {p.publisher for p in plans2} == {"/veh2/mav_replanner"}
        and {p.orbit_type for p in plans2} == {"A"}
        and {p.eta for p in plans2} == {1.0}
    )
    assert {m.orbit_type for t, m in messages2 if t == "/veh2/mav/decision"} == {"A"}
    last2 = _statuses(messages2, "veh2/mav_replanner")[-1]
    assert (
        last2["fault_events"],
        last2["fault_events_refused"],
        last2["nav_states_refused"],
        last2["clock_jumps"],
    ) == ("0", "0", "0", "0"), last2
    said2 = [st.message for t, m in messages2 if t == T.DIAGNOSTICS for st in m.status if st.name.startswith("veh2/")]
    assert said2 and not [m for m in said2 if "/veh1" in m], "veh2 heard of veh1"


def test_each_recording_holds_its_vehicle_under_its_namespace_with_offered_qos(two_vehicles):
    r1, _, _, _, mcap2 = two_vehicles
    for mcap, ns, other in ((r1.mcap, "/veh1", "/veh2"), (mcap2, "/veh2", "/veh1")):
        channels, counts, decoded = _read(mcap)
        shared = (
            T.DIAGNOSTICS,
            T.TF,
        )  # absolute: both vehicles' statuses, one tf tree (frames prefixed by the namespace)
        assert set(channels) == set(shared) | {
            f"{ns}/{t.lstrip('/')}" for t in T.TOPICS if t not in shared
        }  # its clock: /NS/clock
        assert {T.topic_of(c)[0] for c in channels if c not in shared} == {ns}
        assert all(
            counts[f"{ns}/{t}"] > 0
            for t in (
                "clock",
                "mav/state",
                "mav/imu",
                "mav/plan",
                "mav/decision",
                "mav/achieved_orbit",
                "mav/viz/scene",
            )
        )
        # the shared /diagnostics carries both vehicles' statuses (each detector reports every second):
        # they flew at once in one domain
        names = {st.name for t, m in decoded if t == T.DIAGNOSTICS for st in m.status}
        assert {
            f"{ns[1:]}/mav_fault_detector",
            f"{ns[1:]}/mav_replanner",
            f"{other[1:]}/mav_fault_detector",
        } <= names, names
        # rosbag2's offered_qos_profiles: latched plan and decision (reliable 1, transient local 1), volatile telemetry
        for t in (T.PLAN, T.DECISION):
            (q,) = channels[f"{ns}/{t}"][1]
            assert (q["reliability"], q["durability"], q["depth"]) == (1, 1, 1), (t, q)
        (q,) = channels[f"{ns}/mav/state"][1]
        assert (q["reliability"], q["durability"]) == (1, 2)
    assert r1.layout is not None and '"/veh1/mav/state.altitude_m"' in r1.layout.read_text()


def test_best_effort_telemetry_subscriptions_lose_nothing_on_localhost(two_vehicles):
    """The detector and the recorder subscribe to the simulator's reliable telemetry best effort:
    what they lost (measured; qos.py quotes it)."""
    r1, _, _, _, mcap2 = two_vehicles
    det = [
        {kv["key"]: kv["value"] for kv in st["values"]}
        for d in r1.diagnostics
        for st in d["status"]
        if st["name"] == "veh1/mav_fault_detector"
    ][-1]
    rec1, rec2 = _lost(*_read(r1.mcap)[1:], "/veh1"), _lost(*_read(mcap2)[1:], "/veh2")
    print(
        f"\ndetector veh1: {int(det['paired'])} paired, states lost {det['states_lost']}, IMU lost (states without "
        f"IMU) {det['state_without_imu']}, "
        f"IMU without state {det['imu_without_state']}\nrecorder veh1: {rec1}\nrecorder veh2: {rec2}"
    )
    assert int(det["states_lost"]) + int(det["state_without_imu"]) <= 0.001 * int(det["paired"]) + 1, det
    for rec in (rec1, rec2):
        assert rec["states_lost"] + rec["imu_lost"] <= 0.001 * rec["states"] + 1, rec
