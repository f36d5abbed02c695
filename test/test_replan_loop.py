"""The replanner node's loop without ROS or a child process (runtime/replan_loop.py): every failed,
lost or hung solve retried from the newest state, cold after cold_after failures in a row, a fault
estimate superseding the solve in progress; flown plans carry the cut-off energy and decisions;
the same scripted answers through it and through the ROS-free loop give the same outcomes."""

from dataclasses import replace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.flight.cycle import GuidanceCycle, Outcome, Request
from mav_replan_ros.core.flight.decision_rules import cutoff_energy
from mav_replan_ros.core.flight.detection import FaultEstimate
from mav_replan_ros.core.planning.nominal_file import load_nominal_phases
from mav_replan_ros.runtime.replan_loop import NavState, ReplanLoop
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


def _loop(cfg, look_ahead_s=2.0):
    cycle = GuidanceCycle(cfg, list(load_nominal_phases(cfg.mars.g0)), fixed_look_ahead_s=look_ahead_s)
    return ReplanLoop(cycle, FakeSolver())


@pytest.fixture
def loop(cfg):
    return _loop(cfg)


def nav(cfg, t):
    """The case-2 state, stamped t (the loop's logic, not the physics, is under test)."""
    fs = case_fault(cfg, 2)
    return NavState(t, fs.r.copy(), fs.v.copy(), fs.m, "ascent")


def test_a_flown_plan_carries_its_cut_off_and_the_fault_replan_revises_the_decision(cfg, loop, case_plans):
    req = loop.submit(nav(cfg, 25.0))
    assert req is not None and not req.urgent and req.previous is None and abs(req.fault.t - 27.0) < 1e-9
    assert loop.submit(nav(cfg, 25.1)) is None  # one solve at a time
    loop.solver.answers.append(case_plans[1])  # A
    out = loop.collect(now_s=25.5)
    assert out.flown and out.decisions == () and out.failure == ""
    assert out.cutoff_energy == cutoff_energy(cfg, case_plans[1])
    loop.on_estimate(FaultEstimate(36.9, 36.78, 0.2412, 1.0, 5))
    req = loop.submit(nav(cfg, 37.0))
    assert req.urgent and req.fault.eta == 0.2412 and req.previous is case_plans[1]
    loop.solver.answers.append(case_plans[2])  # B
    out = loop.collect(now_s=37.4)
    assert out.flown and [d["orbit_type"] for d in out.decisions] == ["B"] and loop.cycle.decided == "B"
    assert loop.cycle.replans == 2 and loop.cycle.failed_replans == 0


@pytest.mark.parametrize(
    "answer, counter",
    [
        ("unverified", "failed"),
        (SolverUnavailable("gave no answer in 6 s"), "lost"),
        (RuntimeError("a solver defect"), "failed"),
    ],
)
def test_a_failed_periodic_solve_is_retried_from_the_newest_state(cfg, loop, case_plans, answer, counter):
    loop.submit(nav(cfg, 25.0))
    loop.solver.answers.append(replace(case_plans[2], verified=False) if answer == "unverified" else answer)
    out = loop.collect(now_s=25.4)
    assert (
        not out.flown
        and out.failure
        and loop.cycle.failed_replans == 1
        and loop.counters["lost"] == int(counter == "lost")
    )
    retry = 25.4 + loop.cycle.params.failures.retry_s
    assert loop.submit(nav(cfg, retry - 0.1)) is None  # not before retry_s
    req = loop.submit(nav(cfg, retry + 0.05))  # and not a whole cadence later
    assert req is not None and abs(req.t_s - (retry + 0.05)) < 1e-9


def test_a_solves_wait_for_its_childs_start_up_is_no_latency_to_expect(cfg, case_plans):
    """A solve that waited for a fresh child (no spare ready) gives the cycle its compute time
    less that wait: the look-ahead of the replans after it is not sized on a one-off start-up."""
    ticks = iter([10.0, 13.5])  # submitted at 10 s, answered at 13.5 s of the compute clock
    loop = ReplanLoop(
        GuidanceCycle(cfg, list(load_nominal_phases(cfg.mars.g0))), FakeSolver(), clock=lambda: next(ticks)
    )
    loop.submit(nav(cfg, 25.0))
    loop.solver.startup_s = 3.0  # of the 3.5 s, 3 s went to the child's start-up
    loop.solver.answers.append(case_plans[1])
    la = cfg.guidance.look_ahead  # before its start: half the prior's look-ahead after its state
    assert loop.collect(now_s=25.0 + 0.5 * la.margin_periodic * la.prior_s).flown
    assert loop.cycle.latencies_s == [pytest.approx(0.5)]


def test_with_a_compute_scale_an_answer_waits_until_k_times_its_compute_time_after_its_state(cfg, case_plans):
    """K = 30: a solve of 0.5 s from the state of 25 s reaches the cycle at 40 s of sim time, not
    when it came; the loop stays busy meanwhile, and the look-ahead is sized at 30 sim s per s."""
    ticks = iter([10.0, 10.5])  # submitted at 10 s, answered at 10.5 s of the compute clock
    nominal = list(load_nominal_phases(cfg.mars.g0))
    loop = ReplanLoop(
        GuidanceCycle(cfg, nominal, fixed_look_ahead_s=20.0),  # a plan that starts at 45 s: not late at 40 s
        FakeSolver(),
        clock=lambda: next(ticks),
        compute_scale=30.0,
    )
    assert (
        loop.rate(20.0) == 30.0 and loop.rate(50.0) == 50.0 and ReplanLoop(loop.cycle, FakeSolver()).rate(20.0) == 20.0
    )
    la = cfg.guidance.look_ahead
    assert GuidanceCycle(cfg, nominal).look_ahead(loop.rate(20.0)) == pytest.approx(
        min(la.margin_periodic * 30.0 * la.prior_s, la.max_s)
    )
    loop.submit(nav(cfg, 25.0), rate=loop.rate(20.0))
    loop.solver.answers.append(case_plans[1])
    assert loop.collect(now_s=26.0) is None and loop.busy  # answered, held for its sim time
    assert loop.submit(nav(cfg, 30.0)) is None  # no second solve while one is held
    assert loop.collect(now_s=39.9) is None
    out = loop.collect(now_s=40.0)
    assert out.flown and not loop.busy and loop.cycle.latencies_s == [pytest.approx(0.5)]


def test_a_fault_estimate_drops_an_answer_held_for_its_sim_time(cfg, case_plans):
    ticks = iter([10.0, 10.5])
    loop = ReplanLoop(
        GuidanceCycle(cfg, list(load_nominal_phases(cfg.mars.g0))),
        FakeSolver(),
        clock=lambda: next(ticks),
        compute_scale=30.0,
    )
    loop.submit(nav(cfg, 25.0))
    loop.solver.answers.append(case_plans[1])
    assert loop.collect(now_s=26.0) is None
    loop.on_estimate(FaultEstimate(27.0, 26.9, 0.3, 1.0, 5))
    assert not loop.busy and loop.counters["superseded"] == 1
    assert loop.collect(now_s=41.0) is None and loop.cycle.replans == 0


def test_after_max_failures_in_a_row_the_retry_is_cold(cfg, loop, case_plans):
    loop.submit(nav(cfg, 21.0))
    loop.solver.answers.append(case_plans[1])
    assert loop.collect(21.2).flown
    t = 41.0
    for k in range(loop.cycle.params.failures.cold_after):
        req = loop.submit(nav(cfg, t))
        assert req is not None and req.previous is case_plans[1], k  # warm from the plan in force
        loop.solver.answers.append(SolverUnavailable("solver process died"))
        assert loop.collect(t + 0.2).failure
        t += 1.5
    req = loop.submit(nav(cfg, t))
    assert req is not None and req.previous is None  # the cold-start fallback
    assert loop.cycle.cold_starts == 1


def test_a_fault_estimate_supersedes_the_solve_in_progress(cfg, loop, case_plans):
    loop.submit(nav(cfg, 25.0))
    loop.on_estimate(FaultEstimate(25.3, 25.1, 0.3, 1.0, 5))
    assert loop.solver.abandoned == 1 and loop.counters["superseded"] == 1 and not loop.busy
    assert loop.collect(25.4) is None  # the abandoned answer never reaches the cycle
    req = loop.submit(nav(cfg, 25.4))
    assert req is not None and req.urgent and req.fault.eta == 0.3
    assert loop.cycle.replans == 0 and loop.cycle.failed_replans == 0


def test_a_request_that_raises_is_a_counted_failure_retried_later(cfg, loop, monkeypatch):
    from mav_replan_ros.core.flight import cycle as cycle_module

    def divides_by_zero(*args):
        raise ZeroDivisionError("float division by zero")

    loop.on_estimate(FaultEstimate(25.3, 25.1, 0.3, 1.0, 5))
    monkeypatch.setattr(cycle_module, "predict_ahead", divides_by_zero)
    out = loop.submit(nav(cfg, 25.4))
    assert isinstance(out, Outcome) and out.request is None and "no state to plan from: float division" in out.failure
    assert loop.cycle.failed_replans == 1 and loop.counters["submitted"] == 0
    monkeypatch.undo()
    assert loop.submit(nav(cfg, 25.5)) is None  # retried retry_s later, not on every call
    assert loop.submit(nav(cfg, 25.4 + loop.cycle.params.failures.retry_s)).urgent


def test_a_verified_plan_the_vehicle_would_refuse_is_a_failed_replan(cfg, loop, case_plans):
    plan = case_plans[1]
    orbit = plan.phases[-1]
    off = replace(plan, phases=plan.phases[:-1] + [replace(orbit, u=orbit.u * 1.01)])  # directions 1 % long
    loop.submit(nav(cfg, 25.0))
    loop.solver.answers.append(off)
    out = loop.collect(25.3)
    assert (
        not out.flown and "the vehicle would refuse: phase orbit: thrust directions are not unit vectors" in out.failure
    )
    assert loop.cycle.plan is None and loop.cycle.failed_replans == 1


@pytest.mark.parametrize(
    "before_ignition_s, due", [(187.0, "coast cadence"), (87.0, "ignition"), (7.0, "burn cadence")]
)
def test_the_orbit_burn_is_replanned_from_its_ignition_at_the_burns_cadence(cfg, before_ignition_s, due):
    from mav_replan_ros.core.model.dynamics import Model
    from mav_replan_ros.core.planning.nominal_file import launch_state
    from mav_replan_ros.core.planning.reintegration import flight_bounds, fly

    loop = _loop(cfg, look_ahead_s=15.0)
    ignition = next(p.t0 for p in loop.cycle.phases if p.name == "orbit")  # the nominal's coast end
    t = ignition - before_ignition_s
    x0 = launch_state(cfg)
    x = fly(
        Model.from_mars(cfg.mars),
        np.concatenate([x0.r, x0.v, [x0.m]]),
        loop.cycle.phases,
        rtol=1e-9,
        t_end=t,
        **flight_bounds(cfg),
    )[-1]
    req = loop.submit(NavState(t, x[:3], x[3:6], float(x[6]), "coast"))
    assert req.fault.phase == ("coast" if before_ignition_s > 15.0 else "orbit")
    cad = loop.cycle.params.cadence
    assert cad.coast_s == 150.0 and cad.burn_s == 20.0
    expected = {"coast cadence": t + 150.0, "ignition": ignition, "burn cadence": t + 20.0}[due]
    assert loop.cycle.next_due == pytest.approx(expected, abs=0.01)


def test_a_periodic_replan_waits_for_the_plan_in_force_to_start_a_fault_does_not(cfg, loop, case_plans):
    later = replace(case_plans[1], fault=replace(case_plans[1].fault, t=70.0))  # a plan that starts at 70 s
    loop.submit(nav(cfg, 20.0))
    loop.solver.answers.append(later)
    assert loop.collect(20.5).flown
    assert loop.submit(nav(cfg, 45.0)) is None  # due by the cadence (40 s), but the plan has not started
    loop.on_estimate(FaultEstimate(50.0, 49.8, 0.3, 1.0, 5))
    assert loop.submit(nav(cfg, 50.1)).urgent  # a fault does not wait
    loop.solver.answers.append(replace(later, fault=replace(later.fault, t=90.0)))
    assert loop.collect(50.5).flown
    assert loop.submit(nav(cfg, 89.0)) is None and loop.submit(nav(cfg, 90.1)) is not None


def test_the_look_ahead_rule_keeps_periodic_and_fault_replans_apart(cfg):
    """A slow fault replan must not stretch the periodic replans' look-ahead, and a fault replan
    is sized on the machine's current time per iteration (the CI run it was measured on: a
    periodic replan of 7 iterations in 0.58 s, then a fault replan of 25 in 3.2 s). The prior
    counts only until a replan was measured: at K = 30 its 0.6 s held every periodic look-ahead
    at 45 s of flight, where the replans took 0.05-0.2 s."""
    from mav_replan_ros.core.flight.latency import Solved, expected_compute, look_ahead

    p = replace(cfg.guidance.look_ahead, prior_s=0.6)
    n = p.fault_replan_iterations
    assert expected_compute(p, [], urgent=False) == 0.6 == expected_compute(p, [], urgent=True)
    periodic = [Solved(0.58, 7, 0.42, urgent=False)]  # 0.06 s per iteration, 0.16 s besides
    assert expected_compute(p, periodic, urgent=False) == 0.58
    assert expected_compute(p, periodic, urgent=True) == pytest.approx(0.16 + n * 0.06)
    assert expected_compute(p, [Solved(0.05, 2, 0.03, urgent=False)], urgent=False) == 0.05  # below the prior
    after_fault = periodic + [
        Solved(3.2, 25, 3.0, urgent=True),
        Solved(0.16, 2, 0.1, urgent=False),
        Solved(0.37, 5, 0.3, urgent=False),
    ]
    assert expected_compute(p, after_fault, urgent=False) == 0.58  # the fault's 3.2 s stays out
    assert expected_compute(p, after_fault, urgent=True) == pytest.approx(max(3.2, 0.2 + n * 0.12))
    many = after_fault + [Solved(0.1, 2, 0.05, urgent=False)] * 5  # the window: only the last five of a kind count
    assert expected_compute(p, many, urgent=False) == 0.1
    # sim seconds per compute second scale it; the margins are per kind; the bounds hold
    assert look_ahead(p, periodic, False, 10.0) == pytest.approx(p.margin_periodic * 10.0 * 0.58)
    assert look_ahead(p, periodic, True, 10.0) == pytest.approx(p.margin_fault * 10.0 * (0.16 + n * 0.06))
    assert look_ahead(p, periodic, True, 1e3) == p.max_s and look_ahead(replace(p, min_s=5.0), [], False, 1e-3) == 5.0


def test_a_periodic_plan_answered_after_its_start_is_not_flown_a_fault_plan_is(cfg, loop, case_plans):
    """A periodic plan that comes after its start was made for a state already flown past: it is a
    failed replan, retried at once from the newest state. A fault plan that comes late is still
    flown: the plan in force was made for the thrust no longer there."""
    req = loop.submit(nav(cfg, 25.0))  # the 2 s look-ahead: it starts at 27 s
    loop.solver.answers.append(case_plans[1])
    out = loop.collect(now_s=27.5)
    assert not out.flown and out.failure.startswith("late") and loop.cycle.failed_replans == 1
    assert out.next_due_s == 27.5 and loop.cycle.replans == 0 and loop.cycle.failures_in_row == 0
    assert loop.submit(nav(cfg, 27.6)).t_s == 27.6 and req.fault.t == pytest.approx(27.0)
    loop.solver.answers.append(case_plans[1])
    assert loop.collect(now_s=29.0).flown  # a periodic plan before its start (29.6 s) is flown
    loop.on_estimate(FaultEstimate(36.9, 36.78, 0.2412, 1.0, 5))
    late = loop.submit(nav(cfg, 37.0))
    loop.solver.answers.append(case_plans[2])
    assert late.urgent and loop.collect(now_s=late.fault.t + 3.0).flown


class ScriptedReplanner:
    """The in-process solver of the ROS-free loop, answering a script (a plan, or an exception)."""

    def __init__(self, script):
        self.script = list(script)

    def plan(self, fault, previous=None):
        a = self.script.pop(0)
        if isinstance(a, Exception):
            raise a
        return a


def test_the_closed_loop_and_the_replan_loop_carry_the_cycle_alike(cfg, case_plans):
    """The same navigation states, fault estimate and scripted answers (plans, an unverified plan,
    a refused plan, a solver defect, latencies) through the ROS-free loop's in-process solve and
    through the replan loop give the same outcomes: flown plans, decisions, failures, due times."""
    from mav_replan_ros.core.flight.closed_loop import solve_in_process

    orbit = case_plans[1].phases[-1]
    refused = replace(case_plans[1], phases=case_plans[1].phases[:-1] + [replace(orbit, u=orbit.u * 1.01)])
    script = [
        case_plans[1],
        replace(case_plans[2], verified=False),
        refused,
        RuntimeError("a solver defect"),
        case_plans[2],
        case_plans[3],
        case_plans[3],
        case_plans[2],
    ]
    latency = [0.3, 0.2, 0.4, 0.1, 0.5, 0.3, 0.2, 0.6]
    events = [(t, None) for t in np.arange(20.0, 60.0, 0.5)]
    events.insert(30, (35.0, FaultEstimate(35.0, 34.8, 0.3, 1.0, 5)))

    def ros_free():
        cyc, rp, k, out = (
            GuidanceCycle(cfg, list(load_nominal_phases(cfg.mars.g0)), fixed_look_ahead_s=2.0),
            ScriptedReplanner(script),
            [0],
            [],
        )
        busy_until = -1.0
        for t, est in events:
            if est is not None:
                cyc.on_estimate(est)
                continue
            if t < busy_until:
                continue
            n = nav(cfg, t)
            req = cyc.request(n.t, n.r, n.v, n.m, n.phase)
            if isinstance(req, Request):
                o, busy_until = solve_in_process(cyc, rp, req, lead_s=latency[k[0]])
                k[0] += 1
                out.append(o)
            elif req is not None:
                out.append(req)
        return cyc, out

    def through_loop():
        lp = _loop(cfg)
        k, out, due = [0], [], None
        for t, est in events:
            if est is not None:
                lp.on_estimate(est)
                continue
            if due is not None and t >= due:
                a = script[k[0]]
                lp.solver.answers.append(a)
                out.append(lp.collect(now_s=due))
                k[0] += 1
                due = None
            if lp.busy:
                continue
            req = lp.submit(nav(cfg, t))
            if isinstance(req, Request):
                due = req.t_s + latency[k[0]]
            elif req is not None:
                out.append(req)
        if due is not None:  # the solve in progress at the end answers
            lp.solver.answers.append(script[k[0]])
            out.append(lp.collect(now_s=due))
        return lp.cycle, out

    (c1, o1), (c2, o2) = ros_free(), through_loop()
    assert len(o1) == len(o2) >= 6

    def strip(o):
        return o.flown, o.held, o.failure, o.next_due_s, o.cutoff_energy, o.decisions, o.plan and id(o.plan)

    assert [strip(o) for o in o1] == [strip(o) for o in o2]
    assert c1.decisions == c2.decisions and c1.failures == c2.failures and c1.next_due == c2.next_due
    assert {"refuse", "not verified", "a solver defect"} <= {
        w for o in o1 for w in ("refuse", "not verified", "a solver defect") if w in o.failure
    }
    assert any(o.flown for o in o1) and len(c1.decisions) >= 2
