"""Honest reporting: ``mav-replan launch`` exits non-zero, and says why on its last line, when the
decided orbit is not reached or a node died; a replayed fault event of the run's detector is a
refused fault event, counted as every other."""

import pytest

pytest.importorskip("rclpy")

from mav_replan_ros.cli.main import main
from mav_replan_ros.ros.launch.result import RunResult, summary
from mav_replan_ros.ros.launch.scenario import GraphScenario


def _result(reached=None, failures=(), flown=True) -> RunResult:
    """A run of the no-fault scenario that decided A and ended in orbit (``flown``), or did not."""
    r = RunResult(GraphScenario.load("nofault"), None)
    r.decisions = [
        {
            "orbit_type": "A",
            "description": "the target orbit",
            "plan_id": 0,
            "reason": "nominal",
            "header": {"stamp": {"sec": 0, "nanosec": 0}},
        }
    ]
    if flown:
        r.achieved = {
            "altitude_m": 250e3,
            "eccentricity": 0.01,
            "delta_i_rad": 0.0,
            "delta_raan_rad": 0.0,
            "mass_kg": 100.0,
        }
        r.final_phase, r.reached = "done", reached
    r.node_failures = list(failures)
    return r


@pytest.mark.parametrize(
    "r, last",
    [
        (_result(reached=True), "result:    ok: the decided orbit A was reached"),
        (_result(reached=False), "result:    FAILED: the decided orbit A was not reached (done)"),
        (
            _result(flown=False, failures=["node recorder exited early with status 1"]),
            "result:    FAILED: node recorder exited early with status 1",
        ),
        (
            _result(flown=False),
            "result:    FAILED: no orbit: the flight did not end within the wall-time limit (180 s)",
        ),
    ],
    ids=["reached", "not-reached", "node-died", "wall-time"],
)
def test_launch_exits_non_zero_unless_the_decided_orbit_is_reached_and_says_why_last(r, last, monkeypatch, capsys):
    from mav_replan_ros.ros.launch import graph

    monkeypatch.setattr(graph, "run", lambda sc, **kw: r)
    rc = main(["launch", "--scenario", "nofault"])
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1] == last, out
    assert rc == (0 if last.startswith("result:    ok") else 1)
    assert r.ok == (rc == 0)


def test_a_node_that_died_is_named_not_the_wall_time_limit():
    text = summary(_result(flown=False, failures=["node detector exited early with status 3"]))
    assert "wall-time limit" not in text
    assert "achieved:  no orbit: the flight was cut short: node detector exited early with status 3" in text


def test_a_replayed_fault_event_of_the_detector_is_a_refused_fault_event():
    import rclpy
    from graph_rig import fault_msg, fresh_domain, key_file
    from rclpy.context import Context

    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.provenance import new_key

    ctx = Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    key = new_key()
    rp = ReplannerNode(
        context=ctx, autostart=True, warm_up=False, warm_start="none", solver_process=False, key_file=key_file(key)
    )
    try:
        genuine = fault_msg(36.78, 0.25, key.encode())
        rp.on_fault(genuine)
        assert (
            rp.counters["fault_events"] == 1
            and rp.counters["fault_events_refused"] == 0
            and rp.counters["rejected_inputs"] == 0
        )
        rp.on_fault(genuine)  # the same event again: replayed
        older = fault_msg(30.0, 0.5, key.encode())  # signed by the detector, but declared before the last one acted on
        rp.on_fault(older)
        assert (
            rp.counters["fault_events"] == 1
            and rp.counters["fault_events_refused"] == 2
            and rp.counters["rejected_inputs"] == 2
        )
        assert rp.loop.cycle.eta == 1.0  # the accepted estimate waits for the cycle's tick
        rp.tick()  # no navigation state yet: the tick hands the estimate over and submits nothing
        assert rp.loop.cycle.eta == 0.25 and not rp.loop.busy
    finally:
        rp.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_the_summary_reads_the_achieved_orbit_in_si_and_prints_km_and_deg():
    import math

    r = _result(reached=True)
    r.achieved |= {"delta_i_rad": math.radians(0.5), "delta_raan_rad": -math.radians(0.25)}
    assert (
        "achieved:  done: altitude 250.000 km, e 0.01000, di +0.5000 deg, dRAAN -0.2500 deg, mass 100.00 kg"
        in summary(r)
    )
