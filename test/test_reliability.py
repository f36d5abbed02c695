"""Flight-software requirements, each proven by a test. See docs/reliability.md's table.

Node-level tests run real rclpy nodes in an isolated context on their own domain id and wait on
conditions with deadlines (never sleeps)."""

import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import case_fault
from hypothesis import given, settings
from hypothesis import strategies as st

from mav_replan_ros.core.planning.plan import verify
from mav_replan_ros.core.planning.replan import replan

rclpy = pytest.importorskip("rclpy")
from graph_rig import DETECTOR, Driver, fault_msg, fresh_domain, key_file, replanner_rig, spin_until
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import topics as T


# R1 / R6: no unverified plan is ever published; a solve over its budget ends with a declared failure
@pytest.mark.parametrize("params", [{"max_iterations": 1}, {"time_budget_s": 1e-6}])
def test_r1_r6_failed_solve_publishes_no_plan(ctx, cfg, params):
    rp, drv, ex = replanner_rig(ctx, **params)
    fs = case_fault(cfg, 2)
    drv.clock(fs.t)
    drv.state(fs)
    assert spin_until(ex, lambda: rp.latest is not None and rp.clock_s is not None)
    drv.fault(fs.t_fail, fs.eta)
    # the declared reason is the one forced: the iteration cap, or the time budget (R6)
    reason = "max_iterations" if "max_iterations" in params else "time_budget"
    declared = lambda: any(
        s.level[0] == 2 and "replan failed" in s.message and reason in s.message for d in drv.diags for s in d.status
    )
    # the latched nominal decision may reach the driver after the failure on a loaded machine
    assert spin_until(ex, lambda: len(rp.loop.cycle.failures) >= 1 and declared() and drv.decisions, timeout=60), [
        s.message for d in drv.diags for s in d.status
    ]
    assert drv.plans == [] and [d.plan_id for d in drv.decisions] == [0]  # only the nominal ascent's decision
    keys = {kv.key: kv.value for d in drv.diags for s in d.status for kv in s.values}
    assert "latency_p50_s" in keys and "latency_p99_s" in keys


# R4 a state older than the staleness limit (its time since it came, at the sim rate: the vehicle's
# time, not /clock's) is not planned from, recovery when a fresh one comes, and a /clock far ahead
# changes neither; a state going backwards is refused; R5 latched decision for a late subscriber
def test_r4_stale_state_then_recovery_and_r5_latched_decision(ctx, cfg):
    rp, drv, ex = replanner_rig(ctx, stale_after_s=0.3)
    fs = case_fault(cfg, 2)
    drv.state(fs)
    assert spin_until(ex, lambda: rp.latest is not None)
    stale = lambda: any("no replan from the navigation state" in s.message for d in drv.diags for s in d.status)
    assert spin_until(ex, lambda: rp.state_age() > 0.3)
    before = rp.loop.counters["submitted"]  # (a periodic replan from it while it was fresh)
    drv.clock(fs.t + 1000.0)  # a forged clock: the flight time stays the states'
    assert spin_until(ex, lambda: rp.clock_s is not None) and rp.now_s() < fs.t + 10.0
    drv.fault(fs.t_fail, fs.eta)
    assert spin_until(ex, stale)
    assert spin_until(ex, lambda: rp.counters["fault_events"] == 1)
    spin_until(ex, lambda: False, timeout=0.5)
    fault_plans = lambda: [p for p in drv.plans if p.eta == fs.eta]
    assert rp.counters["stale_state"] == 1 and rp.loop.counters["submitted"] == before and fault_plans() == []
    drv.state(fs, t=fs.t + 1.0)  # a fresh state: the fault's replan goes at once
    rescue = ("B", "C")  # case 2: B with nothing kept, C with a rescue orbit's reserve before ignition (0.41 kg)
    assert spin_until(
        ex, lambda: len(fault_plans()) == 1 and drv.decisions and drv.decisions[-1].orbit_type in rescue, timeout=60
    )
    assert fault_plans()[0].verified
    assert "fault estimate" in drv.decisions[-1].reason
    drv.state(fs, t=fs.t + 0.5)  # time going backwards: refused at the boundary
    assert spin_until(ex, lambda: rp.counters["rejected_inputs"] == 1)
    late = rclpy.create_node("late_subscriber", context=ctx)
    got = []
    late.create_subscription(T.TOPICS[T.DECISION][1], T.DECISION, got.append, T.TOPICS[T.DECISION][2])
    ex.add_node(late)
    assert spin_until(ex, lambda: got)
    assert got[0].orbit_type == drv.decisions[-1].orbit_type


# R3 off-nominal fault events are rejected and counted; the node stays alive
@pytest.mark.parametrize("eta", [float("nan"), float("inf"), -0.1, 0.0, 1.5])
def test_r3_bad_fault_events_rejected(ctx, cfg, eta):
    rp, drv, ex = replanner_rig(ctx)
    drv.state(case_fault(cfg, 2))
    assert spin_until(ex, lambda: rp.latest is not None)
    drv.fault(30.0, eta)
    assert spin_until(ex, lambda: rp.counters["rejected_inputs"] == 1)
    assert rp.counters["fault_events"] == 0 and rp.loop.cycle.eta == 1.0 and rp.loop.cycle.t_fail is None


# R19: only the run's detector's fault events are acted on; others are refused, counted
# and said why, before their content is looked at; a replanner without a key acts on none
def test_r19_fault_events_not_from_the_runs_detector_are_refused(ctx, cfg):
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.provenance import new_key

    rp, drv, ex = replanner_rig(ctx)
    fs = case_fault(cfg, 2)
    drv.clock(fs.t)
    drv.state(fs)
    assert spin_until(ex, lambda: rp.latest is not None and rp.clock_s is not None)
    hostile = [
        (b"", DETECTOR, "not signed with this run's key"),
        (new_key().encode(), DETECTOR, "not signed with this run's key"),
        (drv.key, "/outsider", "not by the detector '/mav_fault_detector'"),
    ]
    for k, (key, publisher, why) in enumerate(hostile, start=1):
        drv.fault(fs.t_fail, 1e-9, key=key, publisher=publisher)

        def said(k=k):
            return [
                s
                for d in drv.diags
                for s in d.status
                if s.message.startswith("fault event refused") and s.level[0] == 1
            ][k - 1 :]

        assert spin_until(ex, lambda k=k, said=said: rp.counters["fault_events_refused"] == k and said())
        assert why in said()[0].message, said()[0].message
    refused = [
        {kv.key: kv.value for kv in s.values}
        for d in drv.diags
        for s in d.status
        if s.message.startswith("fault event refused")
    ]
    assert [int(v["fault_events_refused"]) for v in refused] == [1, 2, 3]  # counted in /diagnostics
    spin_until(ex, lambda: False, timeout=0.3)
    assert rp.counters["fault_events"] == 0 and rp.counters["rejected_inputs"] == 3
    assert rp.loop.cycle.eta == 1.0 and rp.loop.cycle.t_fail is None and not any(p.eta < 1.0 for p in drv.plans)
    tampered = fault_msg(fs.t_fail, fs.eta, drv.key)
    tampered.estimated_eta = 1e-9  # the detector's signed event, altered on the way
    rp.on_fault(tampered)
    assert rp.counters["fault_events_refused"] == 4 and rp.loop.cycle.eta == 1.0
    drv.fault(fs.t_fail, fs.eta)  # the detector's own: acted on
    assert spin_until(ex, lambda: rp.counters["fault_events"] == 1)
    assert spin_until(ex, lambda: rp.loop.cycle.eta == fs.eta)  # handed to the cycle at its next tick
    assert rp.loop.cycle.t_fail == fs.t_fail
    keyless = ReplannerNode(context=ctx, autostart=True, warm_up=False, warm_start="none", solver_process=False)
    keyless.on_fault(fault_msg(fs.t_fail, fs.eta, drv.key))  # a genuine event, but no key to check it
    assert (
        keyless.counters["fault_events_refused"] == 1
        and keyless.counters["fault_events"] == 0
        and keyless.loop.cycle.eta == 1.0
    )
    keyless.destroy_node()


# R10 gated injection; R3 bad injections rejected with a reason, then a valid one is accepted
def test_r10_injection_is_gated_and_validated(ctx):
    from mav_replan_ros.core.flight.faults import FaultProfile
    from mav_replan_ros.ros.conversions import injection_msg
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.provenance import new_key

    key = new_key()
    off = SimulatorNode(
        context=ctx, autostart=True, enable_fault_injection=False, real_time_factor=1.0, key_file=key_file(key)
    )
    drv = Driver(ctx, key)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (off, drv.node):
        ex.add_node(n)
    m = T.TOPICS[T.INJECT][1]()
    m.eta, m.at_time_s = 0.3, 5.0  # no profile, no stage: a stage-1 step
    assert spin_until(ex, lambda: drv.pub_inject.get_subscription_count() >= 1)
    drv.inject(m)
    assert spin_until(ex, lambda: off.rejected["injection"] == 1)
    assert off.sim.fault is None
    ex.remove_node(off)
    off.destroy_node()
    on = SimulatorNode(
        context=ctx, autostart=True, enable_fault_injection=True, real_time_factor=1.0, key_file=key_file(key)
    )
    ex.add_node(on)
    # the injection topic is latched: the enabled simulator receives the last valid request
    assert spin_until(ex, lambda: on.sim.fault == FaultProfile.step(5.0, 0.3))
    bad = [(float("nan"), 6.0), (-0.1, 6.0), (1.5, 6.0), (0.3, float("nan")), (0.3, 1e300)]
    for k, (eta, at) in enumerate(bad, 1):
        m = T.TOPICS[T.INJECT][1]()
        m.eta, m.at_time_s = eta, at
        drv.inject(m)
        assert spin_until(ex, lambda k=k: on.rejected["injection"] == k)
    unsigned = T.TOPICS[T.INJECT][1]()
    unsigned.eta, unsigned.at_time_s = 0.05, 6.0
    drv.pub_inject.publish(unsigned)  # not signed with the run's key: refused like a bad one
    assert spin_until(ex, lambda: on.rejected["injection"] == len(bad) + 1)
    assert on.sim.fault == FaultProfile.step(5.0, 0.3)  # bad requests change nothing
    decay = FaultProfile("progressive", 2, 600.0, 0.4, duration_s=3.0)  # a stage-2 decay in the orbit burn
    drv.inject(injection_msg(decay))
    assert spin_until(ex, lambda: on.sim.fault == decay)


# R2 the independent check bites on a corrupted plan
def test_r2_verification_rejects_corrupted_plans(cfg, solver):
    from dataclasses import replace

    plan = replan(cfg, case_fault(cfg, 2), solver=solver)
    assert plan.verified
    phases = list(plan.phases)
    u = phases[2].u.copy()
    k = len(u) // 2
    u[k] = -u[k]  # one control node flipped (the middle one, whatever the node count)
    bad1 = phases[:2] + [replace(phases[2], u=u)]
    assert not verify(cfg, plan.fault, bad1, plan.final).ok
    bad2 = phases[:2] + [replace(phases[2], tf=phases[2].tf + 3.0)]  # a phase time moved
    assert not verify(cfg, plan.fault, bad2, plan.final).ok


# R3 plan messages with malformed content are refused before they can be flown
@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 8), m=st.integers(0, 30), bad=st.sampled_from(["ok", "nan", "order", "names"]))
def test_r3_plan_message_validation(n, m, bad):
    from mav_replan_msgs.msg import PlanPhase

    from mav_replan_ros.ros.conversions import phases_from_msg

    msg = T.TOPICS[T.PLAN][1]()
    for name in ("ascent", "coast", "orbit"):
        ph = PlanPhase()
        ph.name = name if bad != "names" else "x"
        k = n + 2
        ph.t_s = list(np.linspace(0, 10, k))
        if bad == "order":
            ph.t_s = ph.t_s[::-1]
        if name != "coast":
            u = np.ones(3 * k if m % 2 == 0 else m)  # odd m: an arbitrary length, valid only if 3k
            if bad == "nan":
                u[0] = np.nan
            ph.u = list(u)
            ph.thrust_n, ph.isp_s = 800.0, 315.0
        msg.phases.append(ph)
    ok = bad == "ok" and (m % 2 == 0 or m == 3 * (n + 2))
    if ok:
        assert len(phases_from_msg(msg, 9.80665)) == 3
    else:
        with pytest.raises(ValueError):
            phases_from_msg(msg, 9.80665)


# R11 deterministic: same scenario and seed, same decision and plan
def test_r11_closed_loop_is_deterministic(cfg):
    from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario

    sc = Scenario(t_fail=30.06, eta=0.4684, guidance="open", lead_s=5.0, imu_rate_hz=10.0, seed=3, refine_after_s=None)
    a, b = run_scenario(cfg, sc), run_scenario(cfg, sc)
    assert [p.orbit_type for p in a.plans] == [p.orbit_type for p in b.plans]
    for pa, pb in zip(a.plans, b.plans):
        for x, y in zip(pa.phases, pb.phases):
            assert abs(x.tf - y.tf) < 1e-9
            if x.u is not None:
                assert np.max(np.abs(x.u - y.u)) < 1e-9
    assert abs(a.achieved.altitude - b.achieved.altitude) < 1e-6


# R9 no false alarms on nominal flights with sensor noise and +-20 % drag
@pytest.mark.parametrize("seed,drag", [(1, 0.8), (2, 1.2), (3, 1.0)])
def test_r9_no_false_alarm_on_nominal_flights(cfg, seed, drag):
    from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario

    r = run_scenario(
        cfg, Scenario(t_fail=None, guidance="open", imu_rate_hz=10.0, imu_noise=0.05, drag_scale=drag, seed=seed)
    )
    assert r.detection is None and r.plans == []
    assert r.final_phase == "done"


# R13 security: with SROS2 enforcement and no keystore, node creation fails closed
def test_r13_security_enforcement_fails_closed(tmp_path):
    env = dict(
        os.environ,
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY="Enforce",
        ROS_SECURITY_KEYSTORE=str(tmp_path / "no-keystore"),
        ROS_DOMAIN_ID=str(fresh_domain()),
    )
    code = "import rclpy; rclpy.init(); rclpy.create_node('secure_probe'); print('RAN UNSECURED')"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode != 0
    assert "RAN UNSECURED" not in r.stdout


# R3 (configuration): a bad node parameter ends the node with one line and status 2, no traceback
def test_r3_bad_replanner_parameter_is_a_one_line_error():
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.replanner",
            "--ros-args",
            "-p",
            "autostart:=true",
            "-p",
            "warm_start:=oracle",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 2
    assert "unknown warm start 'oracle'" in r.stderr and "Traceback" not in r.stderr
