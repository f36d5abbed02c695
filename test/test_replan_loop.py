"""The replanner node's loop without ROS or a child process (runtime/replan_loop.py): every failed,
lost or hung solve retried from the newest state, cold after max_failures in a row, a fault
estimate superseding the solve in progress; flown plans carry the cut-off energy and decisions."""
from dataclasses import replace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.flight.detection import FaultEstimate
from mav_replan_ros.core.flight.guidance import CycleParams, cutoff_energy
from mav_replan_ros.core.planning.nominal import load_nominal_phases
from mav_replan_ros.runtime.replan_loop import GraphCycle, NavState, ReplanLoop
from mav_replan_ros.runtime.solver_process import SolverUnavailable


class FakeSolver:
    """Answers what the test queues, in order; records submissions and abandons."""

    def __init__(self):
        self.submitted, self.answers, self.abandoned = [], [], 0
        self.pending = False

    def submit(self, fault, previous=None):
        assert not self.pending
        self.submitted.append((fault, previous))
        self.pending = True

    def poll(self):
        if not self.answers:
            return None
        self.pending = False
        answer = self.answers.pop(0)
        if isinstance(answer, Exception):
            raise answer
        return answer

    def abandon(self):
        self.pending = False
        self.abandoned += 1


@pytest.fixture
def loop(cfg):
    cycle = GraphCycle(cfg, list(load_nominal_phases(cfg.mars.g0)), CycleParams())
    return ReplanLoop(cycle, FakeSolver())


def nav(cfg, t):
    """The case-2 state, stamped t (the loop's logic, not the physics, is under test)."""
    fs = case_fault(cfg, 2)
    return NavState(t, fs.r.copy(), fs.v.copy(), fs.m, "ascent")


def test_a_flown_plan_carries_its_cut_off_and_the_fault_replan_revises_the_decision(cfg, loop, case_plans):
    req = loop.submit(nav(cfg, 25.0), look_ahead_s=2.0)
    assert req is not None and not req.urgent and req.previous is None and abs(req.fault.t - 27.0) < 1e-9
    assert loop.submit(nav(cfg, 25.1), 2.0) is None  # one solve at a time
    loop.solver.answers.append(case_plans[1])  # A
    out = loop.collect(now_s=25.5)
    assert out.flown and out.decisions == () and out.failure == ""
    assert out.cutoff_energy == cutoff_energy(cfg, case_plans[1])
    loop.on_estimate(FaultEstimate(36.9, 36.78, 0.2412, 1.0, 5))
    req = loop.submit(nav(cfg, 37.0), 2.0)
    assert req.urgent and req.fault.eta == 0.2412 and req.previous is case_plans[1]
    loop.solver.answers.append(case_plans[2])  # B
    out = loop.collect(now_s=37.4)
    assert out.flown and [d["orbit_type"] for d in out.decisions] == ["B"] and loop.cycle.decided == "B"
    assert loop.counters["flown"] == 2 and loop.counters["failed"] == 0


@pytest.mark.parametrize("answer, counter", [("unverified", "failed"), (SolverUnavailable("gave no answer in 6 s"), "lost"),
                                             (RuntimeError("a solver defect"), "failed")])
def test_a_failed_periodic_solve_is_retried_from_the_newest_state(cfg, loop, case_plans, answer, counter):
    loop.submit(nav(cfg, 25.0), 2.0)
    loop.solver.answers.append(replace(case_plans[2], verified=False) if answer == "unverified" else answer)
    out = loop.collect(now_s=25.4)
    assert not out.flown and out.failure and loop.counters[counter] == 1 and loop.cycle.failed_replans == 1
    retry = 25.4 + loop.cycle.params.retry_s
    assert loop.submit(nav(cfg, retry - 0.1), 2.0) is None  # not before retry_s
    req = loop.submit(nav(cfg, retry + 0.05), 2.0)  # and not a whole cadence later
    assert req is not None and abs(req.t_s - (retry + 0.05)) < 1e-9


def test_after_max_failures_in_a_row_the_retry_is_cold(cfg, loop, case_plans):
    loop.submit(nav(cfg, 21.0), 2.0)
    loop.solver.answers.append(case_plans[1])
    assert loop.collect(21.2).flown
    t = 41.0
    for k in range(loop.cycle.params.max_failures):
        req = loop.submit(nav(cfg, t), 2.0)
        assert req is not None and req.previous is case_plans[1], k  # warm from the plan in force
        loop.solver.answers.append(SolverUnavailable("solver process died"))
        assert loop.collect(t + 0.2).failure
        t += 1.5
    req = loop.submit(nav(cfg, t), 2.0)
    assert req is not None and req.previous is None  # the cold-start fallback
    assert loop.cycle.cold_starts == 1


def test_a_fault_estimate_supersedes_the_solve_in_progress(cfg, loop, case_plans):
    loop.submit(nav(cfg, 25.0), 2.0)
    loop.on_estimate(FaultEstimate(25.3, 25.1, 0.3, 1.0, 5))
    assert loop.solver.abandoned == 1 and loop.counters["superseded"] == 1 and not loop.busy
    assert loop.collect(25.4) is None  # the abandoned answer never reaches the cycle
    req = loop.submit(nav(cfg, 25.4), 2.0)
    assert req is not None and req.urgent and req.fault.eta == 0.3
    assert loop.cycle.replans == 0 and loop.cycle.failed_replans == 0


def test_a_request_that_raises_is_a_counted_failure_retried_later(cfg, loop, monkeypatch):
    def divides_by_zero(*args):
        raise ZeroDivisionError("float division by zero")

    loop.on_estimate(FaultEstimate(25.3, 25.1, 0.3, 1.0, 5))
    monkeypatch.setattr(loop.cycle, "request", divides_by_zero)
    assert loop.submit(nav(cfg, 25.4), 2.0) is None
    assert loop.counters["failed"] == 1 and "no state to plan from: ZeroDivisionError" in loop.cycle.failures[-1][1]
    monkeypatch.undo()
    assert loop.submit(nav(cfg, 25.5), 2.0) is None  # retried retry_s later, not on every call
    assert loop.submit(nav(cfg, 25.4 + loop.cycle.params.retry_s), 2.0).urgent


def test_a_verified_plan_the_vehicle_would_refuse_is_a_failed_replan(cfg, loop, case_plans):
    plan = case_plans[1]
    orbit = plan.phases[-1]
    off = replace(plan, phases=plan.phases[:-1] + [replace(orbit, u=orbit.u * 1.01)])  # directions 1 % long
    loop.submit(nav(cfg, 25.0), 2.0)
    loop.solver.answers.append(off)
    out = loop.collect(25.3)
    assert not out.flown and "the vehicle would refuse: phase orbit: thrust directions are not unit vectors" in out.failure
    assert loop.cycle.plan is None and loop.cycle.failed_replans == 1


@pytest.mark.parametrize("before_ignition_s, due", [(187.0, "coast cadence"), (87.0, "ignition"), (7.0, "burn cadence")])
def test_the_orbit_burn_is_replanned_from_its_ignition_at_the_burns_cadence(cfg, loop, before_ignition_s, due):
    from mav_replan_ros.core.model.dynamics import Model
    from mav_replan_ros.core.planning.nominal import launch_state
    from mav_replan_ros.core.planning.reintegration import fly

    ignition = next(p.t0 for p in loop.cycle.phases if p.name == "orbit")  # the nominal's coast end
    t = ignition - before_ignition_s
    x0 = launch_state(cfg)
    x = fly(Model.from_mars(cfg.mars), np.concatenate([x0.r, x0.v, [x0.m]]), loop.cycle.phases, rtol=1e-9, t_end=t)[-1]
    req = loop.submit(NavState(t, x[:3], x[3:6], float(x[6]), "coast"), look_ahead_s=15.0)
    assert req.fault.phase == ("coast" if before_ignition_s > 15.0 else "orbit")
    assert loop.cycle.params.coast_cadence_s == 150.0 and loop.cycle.params.cadence_s == 20.0
    expected = {"coast cadence": t + 150.0, "ignition": ignition, "burn cadence": t + 20.0}[due]
    assert loop.cycle._next_due == pytest.approx(expected, abs=0.01)


def test_a_periodic_replan_waits_for_the_plan_in_force_to_start_a_fault_does_not(cfg, loop, case_plans):
    later = replace(case_plans[1], fault=replace(case_plans[1].fault, t=70.0))  # a plan that starts at 70 s
    loop.submit(nav(cfg, 20.0), 2.0)
    loop.solver.answers.append(later)
    assert loop.collect(20.5).flown
    assert loop.submit(nav(cfg, 45.0), 2.0) is None  # due by the cadence (40 s), but the plan has not started
    loop.on_estimate(FaultEstimate(50.0, 49.8, 0.3, 1.0, 5))
    assert loop.submit(nav(cfg, 50.1), 2.0).urgent  # a fault does not wait
    loop.solver.answers.append(replace(later, fault=replace(later.fault, t=90.0)))
    assert loop.collect(50.5).flown
    assert loop.submit(nav(cfg, 89.0), 2.0) is None and loop.submit(nav(cfg, 90.1), 2.0) is not None


def test_the_look_ahead_rule_keeps_periodic_and_fault_replans_apart():
    """A slow fault replan must not stretch the periodic replans' look-ahead, and a fault replan
    is sized on the machine's current time per iteration (the CI run it was measured on: a
    periodic replan of 7 iterations in 0.58 s, then a fault replan of 25 in 3.2 s)."""
    from mav_replan_ros.core.flight.guidance import (
        FAULT_REPLAN_ITERATIONS,
        Solved,
        expected_latency,
    )

    prior = 0.6
    assert expected_latency([], urgent=False, prior_s=prior) == prior == expected_latency([], urgent=True, prior_s=prior)
    periodic = [Solved(0.58, 7, 0.42, urgent=False)]  # 0.06 s per iteration, 0.16 s besides
    assert expected_latency(periodic, urgent=False, prior_s=prior) == 0.6
    assert expected_latency(periodic, urgent=True, prior_s=prior) == pytest.approx(0.16 + FAULT_REPLAN_ITERATIONS * 0.06)  # 1.96 s, not 0.6
    after_fault = periodic + [Solved(3.2, 25, 3.0, urgent=True), Solved(0.16, 2, 0.1, urgent=False), Solved(0.37, 5, 0.3, urgent=False)]
    assert expected_latency(after_fault, urgent=False, prior_s=prior) == 0.6  # the fault's 3.2 s stays out
    assert expected_latency(after_fault, urgent=True, prior_s=prior) == pytest.approx(0.2 + FAULT_REPLAN_ITERATIONS * 0.12)
    # the window: only the last five of a kind count
    many = after_fault + [Solved(0.1, 2, 0.05, urgent=False)] * 5
    assert expected_latency(many, urgent=False, prior_s=0.0) == 0.1


def test_the_node_sizes_its_look_ahead_by_the_kind_of_replan():
    """ReplannerNode.look_ahead through the rule, without DDS traffic: after a slow fault replan
    the periodic look-ahead stays at its own history's; the fault's is scaled by its margin."""
    pytest.importorskip("rclpy")
    import rclpy
    from rclpy.context import Context

    from mav_replan_ros.core.flight.guidance import LOOK_AHEAD_MARGIN, Solved
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode

    ctx = Context()
    from test_reliability import fresh_domain, key_file

    rclpy.init(context=ctx, domain_id=fresh_domain())
    try:
        node = ReplannerNode(context=ctx, solver_process=False, lead_s=0.0, expected_solve_s=0.1, key_file=key_file("k"), autostart=True, warm_up=False)
        node.sim_rate = 10.0
        node.solved = [Solved(0.3, 5, 0.25, urgent=False), Solved(3.0, 25, 2.9, urgent=True)]
        assert node.look_ahead(False) == pytest.approx(LOOK_AHEAD_MARGIN[False] * 10.0 * 0.3)
        assert node.look_ahead(True) == pytest.approx(LOOK_AHEAD_MARGIN[True] * 10.0 * (0.1 + 30 * 2.9 / 25))
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
