"""The ROS 2 graph: a dispersed fault scenario flown through the guidance cycle into its decided
orbit, the MCAP recording read back with mcap_ros2 (every plan and decision in it), replay
through the replanner, a multi-process no-fault flight, a one-process run with an isolated
context. No sleeps: runs end on events (the achieved-orbit message) with wall-time limits."""

import os
import sys
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from mav_replan_ros.core.model.orbit import orbit_state, reached
from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import FaultSpec, GraphScenario

# every test here launches the ROS graph (tens of seconds to minutes each)
pytestmark = pytest.mark.slow


def _domain(k: int) -> str:
    # distinct per test and per xdist worker, away from test_reliability's range
    from graph_rig import xdist_worker

    assert 0 <= k < 8  # 8 ids per worker (201..232: four workers); a test's own k, never shared
    return str(201 + (xdist_worker() % 4) * 8 + k)


def _replanner_counters(r) -> dict:
    """The replanner's last diagnostics values."""
    values = [
        {kv["key"]: kv["value"] for kv in st["values"]}
        for d in r.diagnostics
        for st in d["status"]
        if st["name"] == "mav_replanner"
    ]
    return values[-1]


def _reaches_its_decision(cfg, r) -> bool:
    a = r.achieved
    return reached(
        cfg, r.decision["orbit_type"], orbit_state(cfg, np.array(a["position_m"]), np.array(a["velocity_mps"]))
    )


DISPERSED = GraphScenario.load(None).with_changes(name="t-case2-dispersed", lockstep=True, max_wall_s=400.0)


@pytest.fixture(scope="module")
def fault_run(tmp_path_factory):
    """The default scenario (paper case 2's fault on a dispersed vehicle, a fixed seed) on the
    lockstep clock: a replan takes effect its own compute time after its state whatever the load.

    In real time it needs rtf 5 or less: on CI's two loaded cores a fault replan takes ~3 s of
    wall time, 30 s of flight at rtf 10, and this flight's B is lost from a look-ahead of ~40 s
    (ROS-free loop, fixed look-ahead: B from 5 and 20 s, C from 40 s)."""
    os.environ["ROS_DOMAIN_ID"] = _domain(0)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    assert DISPERSED.dispersions == "default" and DISPERSED.fault == FaultSpec(36.78, 0.2412)
    return run(DISPERSED, out_dir=tmp_path_factory.mktemp("bags"), single_process=False)


def test_graph_flies_a_dispersed_fault_into_its_decided_orbit(cfg, fault_run):
    r = fault_run
    assert r.ok, summary(r)
    assert 0.0 < r.fault_event["detection_time_s"] - 36.78 < 1.0  # detected within a second of sim time
    assert abs(r.fault_event["estimated_eta"] - 0.2412) < 0.02  # against the nominal thrust; the flown one is dispersed
    assert r.plans and all(p["verified"] for p in r.plans if p["status"] != "stretched")
    # the plan in force, stretched to the estimate, flown from the declaration until the fault replan
    stretched = [p for p in r.plans if p["status"] == "stretched"]
    assert len(stretched) == 1 and stretched[0]["eta"] == r.fault_event["estimated_eta"], stretched
    assert stretched[0]["plan_id"] < r.plans[r.first_fault_plan()]["plan_id"]
    # the cycle replans in every phase (before the fault too: test_multi_process_launch_no_fault;
    # here the periodic replan before the fault may be superseded by the fault's)
    assert {p["initial_phase"] for p in r.plans} == {"ascent", "coast", "orbit"}
    assert r.first_fault_plan() is not None
    assert all(p["cutoff_energy_j_kg"] < 0.0 for p in r.plans)  # every plan flies the energy cut-off
    # paper case 2 is a B; the decisions are the nominal A, then the fault's revision
    assert [d["orbit_type"] for d in r.decisions][:2] == ["A", "B"] and r.decision["verified"]
    assert r.final_phase == "done" and r.reached and _reaches_its_decision(cfg, r), summary(r)


def test_recording_holds_every_topic_plan_and_decision(fault_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(fault_run.mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary_ = reader.get_summary()
        topics = {T.key(c.topic): summary_.schemas[c.schema_id].name for c in summary_.channels.values()}
        assert all(T.topic_of(c.topic)[0] == "/" for c in summary_.channels.values())  # the graph at the root
        # the counts from the summary's statistics; only plans and decisions decoded (all of a
        # flight's messages take ~40 s to decode)
        n = summary_.statistics.channel_message_counts
        counts = {T.key(c.topic): n.get(i, 0) for i, c in summary_.channels.items()}
        wanted = [c.topic for c in summary_.channels.values() if T.key(c.topic) in (T.DECISION, T.PLAN)]
        plan_ids, decisions = [], []
        for _, channel, _, ros_msg in reader.iter_decoded_messages(topics=wanted):
            if T.key(channel.topic) == T.DECISION:
                decisions.append((ros_msg.orbit_type, ros_msg.plan_id, ros_msg.reason))
            else:
                plan_ids.append(ros_msg.plan_id)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    for topic, (tname, _, _) in T.TOPICS.items():
        assert topics[topic] == tname
    for topic in (
        T.CLOCK,
        T.STATE,
        T.NAV_STATE,
        T.IMU,
        T.TF,
        T.ODOM,
        T.INJECT,
        T.FAULT,
        T.PLAN,
        T.DECISION,
        T.ACHIEVED,
        T.PLANNED_PATH,
        T.FLOWN_PATH,
        T.SCENE,
    ) + T.TRANSITION_EVENTS:
        assert counts.get(topic, 0) > 0, topic  # the managed nodes' lifecycle transitions too
    published = _replanner_counters(fault_run)
    assert (
        plan_ids == list(range(1, int(published["published"]) + 1)) == [p["plan_id"] for p in fault_run.plans]
    )  # every plan, in order
    assert len(decisions) == int(published["decisions"]) == len(fault_run.decisions)  # every decision
    assert [(d["orbit_type"], d["plan_id"], d["reason"]) for d in fault_run.decisions] == decisions
    assert "run" in meta and "t-case2-dispersed" in meta["run"]["name"]


def test_replay_replan_reaches_the_recorded_plans(fault_run):
    from mav_replan_ros.ros.bag.replay import replan_check

    rows = replan_check(fault_run.mcap)  # every solved plan (a stretched plan in force was not solved)
    assert len(rows) == len([p for p in fault_run.plans if p["status"] != "stretched"]) > 0
    assert all(r["same"] for r in rows), rows
    assert rows[0]["verified"]


def _stamp(d) -> float:
    return d["header"]["stamp"]["sec"] + d["header"]["stamp"]["nanosec"] * 1e-9


def _flight(r) -> tuple:
    """What repeats: each decision (type, plan) and each plan (id, type, start, iterations, eta).
    Not the time a decision is stamped with: its plan's answer is held its measured compute time
    after the plan's state, so on a loaded machine it comes a sample (0.1 s) later."""
    return (
        [(d["orbit_type"], d["plan_id"]) for d in r.decisions],
        [(p["plan_id"], p["orbit_type"], round(p["initial_time_s"], 6), p["iterations"], p["eta"]) for p in r.plans],
    )


def test_a_lockstep_flight_is_deterministic(fault_run, tmp_path, monkeypatch):
    """The fault run flown again, unrecorded (the recorder is not in the lockstep pace): the same
    decisions, within a few samples of each other, the same plans starting at the same times (the
    look-ahead is the 2 s floor: a solve is less), and the same orbit."""
    monkeypatch.setenv("ROS_DOMAIN_ID", _domain(5))
    a, b = fault_run, run(DISPERSED.with_changes(name="t-case2-again"), out_dir=tmp_path, record=False)
    text_a, text_b = summary(a), summary(b)
    assert a.ok and b.ok and b.reached, text_a + "\n---\n" + text_b
    assert _flight(a) == _flight(b), text_a + "\n---\n" + text_b
    when = [[_stamp(d) for d in r.decisions] for r in (a, b)]
    assert max(abs(x - y) for x, y in zip(*when)) <= 0.5, when  # a few samples of compute time at most
    assert len(a.plans) >= 5 and "lockstep, compute scale 1" in text_a, text_a
    assert abs(a.achieved["altitude_m"] - b.achieved["altitude_m"]) < 10.0, text_a + "\n---\n" + text_b
    assert abs(a.achieved["delta_i_rad"] - b.achieved["delta_i_rad"]) < 1e-3, text_a + "\n---\n" + text_b


def test_multi_process_launch_no_fault(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", _domain(1))
    sc = GraphScenario(name="t-nofault", fault=None, lockstep=True, warm_start="none", max_wall_s=120.0)
    r = run(sc, out_dir=tmp_path, single_process=False, record=False)  # (the fault run's recording is read above)
    assert r.fault_event is None
    assert r.plans and all(p["orbit_type"] == "A" for p in r.plans)  # the nominal flight is guided too
    assert [d["orbit_type"] for d in r.decisions] == ["A"]  # and its decision never changes
    assert r.achieved is not None and abs(r.achieved["altitude_m"] - 300e3) < 1e3 and r.reached
    assert all(code is not None for code in r.exit_codes.values()), r.exit_codes  # every process ended


def test_whole_graph_in_one_process_short_scenario(tmp_path, monkeypatch):
    """All nodes in this process, on one isolated context (own domain id, localhost discovery):
    the fault is detected, a verified plan and its decision arrive, and the simulator flies it."""
    monkeypatch.setenv("ROS_DOMAIN_ID", _domain(2))
    sc = GraphScenario(
        name="t-single",
        fault=FaultSpec(36.78, 0.2412),
        real_time_factor=20.0,
        stop_after_decision=True,
        max_wall_s=120.0,
    )
    r = run(sc, out_dir=tmp_path, single_process=True)
    assert r.fault_event is not None
    assert 0.0 < r.fault_event["detection_time_s"] - 36.78 < 1.0
    assert abs(r.fault_event["estimated_eta"] - 0.2412) < 0.01
    assert r.plans and all(p["verified"] for p in r.plans if p["status"] != "stretched")
    # the plan in force, stretched to the estimate, flown from the declaration until the fault replan
    stretched = [p for p in r.plans if p["status"] == "stretched"]
    assert len(stretched) == 1 and stretched[0]["eta"] == r.fault_event["estimated_eta"], stretched
    assert stretched[0]["plan_id"] < r.plans[r.first_fault_plan()]["plan_id"]
    assert r.decision is not None and r.decision["verified"] and r.decision["orbit_type"] == "B"
    # the simulator follows the fault's plan: its thrust direction is the plan's, from the plan's
    # start (or from its arrival, if it came late and was joined) on, until a next plan starts
    k = r.first_fault_plan()
    first = r.plans[k]
    ascent = r.plan_phases[first["plan_id"]][0]
    start = max(first["initial_time_s"], r.plan_received_sim_s[k]) + 0.3
    end = min([ascent.tf - 0.2] + [p["initial_time_s"] for p in r.plans[k + 1 :]])
    flown = [(t, np.array(d)) for t, d in r.flown if start <= t < end]  # at the next start, the next plan flies
    # the ~1.7 s until the next plan holds 17 samples; the monitor's newest-only subscription, in
    # one process at rtf 20 beside another worker's tests, was seen to take 5 of them
    assert len(flown) >= 3, "too few states flown on the plan"
    err = max(float(np.linalg.norm(d - ascent.direction(t)[0])) for t, d in flown)
    assert err < 1e-5, err  # a loaded fresh clone's run: 4.3e-6 (the nominal differs by > 1e-3)
    # and before the plan, the nominal ascent (a different direction): the check can fail
    assert any(
        float(np.linalg.norm(np.array(d) - ascent.direction(t)[0])) > 1e-3
        for t, d in r.flown
        if t < first["initial_time_s"] - 1.0
    )


def test_launch_fails_fast_naming_a_node_that_died(tmp_path, monkeypatch):
    """A node process that ends on its own ends the launch at once, named, with a failed status and
    the last line of its traceback: here the detector dies at start-up, before the simulator is
    activated."""
    from mav_replan_ros.ros.launch import launchers
    from mav_replan_ros.ros.launch.stderr_tail import with_stderr_tail

    monkeypatch.setenv("ROS_DOMAIN_ID", _domain(3))
    real = launchers.node_process
    dies = "import sys; print('[INFO] [0.0] [mav_fault_detector]: up', file=sys.stderr); raise SystemExit('no IMU')"

    def dying_detector(name, params, env, *ns):
        if name == "detector":
            return with_stderr_tail([sys.executable, "-c", dies], env)
        return real(name, params, env, *ns)

    monkeypatch.setattr(launchers, "node_process", dying_detector)
    sc = GraphScenario(name="t-dies", fault=None, real_time_factor=60.0, warm_start="none", max_wall_s=120.0)
    t0 = time.perf_counter()
    r = run(sc, out_dir=tmp_path, single_process=False)
    assert r.node_failures == ["node detector exited early with status 1 (its last words: no IMU)"]
    assert not r.ok and r.achieved is None and not r.plans  # the flight never started
    # ended by the failure, not by max_wall_s (120 s): starting the other node processes took up to
    # 32 s with the suite on both CI cores, so the bound is loose
    assert time.perf_counter() - t0 < 0.5 * sc.max_wall_s
    assert "FAILED:    node detector exited early with status 1 (its last words: no IMU)" in summary(r)


def test_launch_fails_naming_a_node_that_does_not_reach_its_lifecycle_state(tmp_path, monkeypatch):
    """The launch drives the managed nodes through their lifecycle services: a
    replanner whose configure is refused (its config_dir does not exist) ends the launch with one
    line naming it and the state it did not reach; the simulator is never activated."""
    from mav_replan_ros.ros.launch import launchers

    monkeypatch.setenv("ROS_DOMAIN_ID", _domain(4))
    real = launchers.node_process
    monkeypatch.setattr(
        launchers,
        "node_process",
        lambda name, params, env, *ns: real(
            name, dict(params, config_dir=str(tmp_path / "missing")) if name == "replanner" else params, env, *ns
        ),
    )
    sc = GraphScenario(name="t-unconfigured", fault=None, real_time_factor=60.0, warm_start="none", max_wall_s=120.0)
    r = run(sc, out_dir=tmp_path, single_process=False)
    assert len(r.node_failures) == 1 and r.node_failures[0].startswith(
        "mav_replanner did not reach inactive: configure refused"
    ), r.node_failures
    assert not r.ok and r.achieved is None and "\n" not in r.node_failures[0]
