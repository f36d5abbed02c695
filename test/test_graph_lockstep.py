"""The whole graph on the lockstep clock (separate processes): the simulator flies as fast as the
CPU allows and never past a replan in flight, so a flight is the same whatever the machine's load,
and a compute scale K holds each answer K x its compute time after its state."""

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from test_reliability import fresh_domain

from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow  # each test launches the whole graph


def _fly(tmp_path, monkeypatch, name: str, **changes):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
    sc = GraphScenario.load("case2").with_changes(name=name, lockstep=True, **({"max_wall_s": 300.0} | changes))
    r = run(sc, out_dir=tmp_path / name, single_process=False, record=False)
    text = summary(r)
    assert r.ok and r.decision["orbit_type"] == "B" and r.final_phase == "done" and r.reached, text
    return r, text


def _stamp(d) -> float:
    return d["header"]["stamp"]["sec"] + d["header"]["stamp"]["nanosec"] * 1e-9


def _flight(r) -> tuple:
    """What repeats: each decision (type, plan) and each plan (id, type, start, iterations, eta).
    Not the time a decision is stamped with: its plan's answer is held K x its measured compute
    time after the plan's state, so on a loaded machine it comes a sample (0.1 s) later."""
    return (
        [(d["orbit_type"], d["plan_id"]) for d in r.decisions],
        [(p["plan_id"], p["orbit_type"], round(p["initial_time_s"], 6), p["iterations"], p["eta"]) for p in r.plans],
    )


def test_a_lockstep_flight_is_deterministic(tmp_path, monkeypatch):
    """Case 2 twice at K = 1: the same decisions, within a few samples of each other, and the same
    plans starting at the same times (the look-ahead is the 2 s floor: K x a solve is less), the
    same orbit."""
    a, text_a = _fly(tmp_path, monkeypatch, "t-lockstep-a")
    b, text_b = _fly(tmp_path, monkeypatch, "t-lockstep-b")
    assert _flight(a) == _flight(b), text_a + "\n---\n" + text_b
    when = [[_stamp(d) for d in r.decisions] for r in (a, b)]
    assert max(abs(x - y) for x, y in zip(*when)) <= 0.5, when  # a few samples of compute time at most
    assert len(a.plans) >= 5 and "lockstep, compute scale 1" in text_a, text_a
    assert abs(a.achieved["altitude_m"] - b.achieved["altitude_m"]) < 10.0, text_a + "\n---\n" + text_b
    assert abs(a.achieved["delta_i_rad"] - b.achieved["delta_i_rad"]) < 1e-3, text_a + "\n---\n" + text_b


def test_case2_on_a_flight_computer_30_times_slower_reaches_b(tmp_path, monkeypatch):
    """K = 30: every replan takes effect 30 x its compute time after its state (the fault's ~0.2 s
    solve: ~6 s of flight); the look-ahead grows with it and the vehicle still reaches B."""
    # 89 s alone and 148 s in a fresh clone's suite; one run beside other tests took over 300 s
    r, text = _fly(tmp_path, monkeypatch, "t-lockstep-k30", compute_scale=30.0, max_wall_s=600.0)
    assert "lockstep, compute scale 30" in text and abs(r.achieved["altitude_m"] - 300e3) < 5e3, text
    print(text)
