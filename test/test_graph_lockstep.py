"""The whole graph on the lockstep clock (separate processes) with a compute scale: the simulator
flies as fast as the CPU allows and never past a replan in flight, and each answer is held K x its
compute time after its state (that a lockstep flight repeats: test_ros_graph.py)."""

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from graph_rig import fresh_domain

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


def test_case2_on_a_flight_computer_30_times_slower_reaches_b(tmp_path, monkeypatch):
    """K = 30: every replan takes effect 30 x its compute time after its state (the fault's ~0.2 s
    solve: ~6 s of flight); the look-ahead grows with it and the vehicle still reaches B."""
    # 22 s alone, 21-28 s in a fresh clone's suite (max_wall_s: a loaded machine's margin)
    r, text = _fly(tmp_path, monkeypatch, "t-lockstep-k30", compute_scale=30.0, max_wall_s=600.0)
    assert "lockstep, compute scale 30" in text and abs(r.achieved["altitude_m"] - 300e3) < 5e3, text
    print(text)
