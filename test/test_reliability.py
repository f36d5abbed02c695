"""Flight-software requirements, each proven by a test. See docs/reliability.md's table.

Node-level tests run real rclpy nodes in an isolated context on their own domain id and wait on
conditions with deadlines (never sleeps)."""

import atexit
import contextlib
import itertools
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import case_fault
from hypothesis import given, settings
from hypothesis import strategies as st

from mav_replan_ros.core.planning.plan import verify
from mav_replan_ros.core.planning.replan import replan

rclpy = pytest.importorskip("rclpy")
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.provenance import sign

_DOMAINS = itertools.count()
_KEY_FILES = contextlib.ExitStack()
atexit.register(_KEY_FILES.close)


def key_file(key: str) -> str:
    """The path of a file holding ``key`` as the launcher writes one (0600, in a private directory;
    removed when the tests end): what a node's ``key_file`` parameter takes."""
    from mav_replan_ros.ros.provenance import key_file as write

    return str(_KEY_FILES.enter_context(write(key)))


def xdist_worker() -> int:
    """This pytest-xdist worker's number (gw0 -> 0), else the pid modulo 8: the range of domain ids
    a worker uses. (By pid alone two workers collided when their pids were equal modulo 8.)"""
    w = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(w[2:]) % 8 if w.startswith("gw") and w[2:].isdigit() else os.getpid() % 8


def fresh_domain() -> int:
    """A domain id no earlier test of this process used (DDS participants of a shut-down context
    can linger and match), distinct across pytest-xdist workers too."""
    return 1 + xdist_worker() * 25 + next(_DOMAINS) % 25


@pytest.fixture
def ctx():
    c = Context()
    c.domain = fresh_domain()
    rclpy.init(context=c, domain_id=c.domain)
    yield c
    rclpy.try_shutdown(context=c)


def spin_until(ex, cond, timeout=30.0):
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        ex.spin_once(timeout_sec=0.05)
        if cond():
            return True
    return False


DETECTOR = "/mav_fault_detector"  # the fault events' publisher the replanner acts on


class Driver:
    """A test node publishing the sim clock, navigation states (signed as the simulator with
    ``key``), faults (signed as the run's detector) and injections, and collecting plans,
    decisions and diagnostics."""

    def __init__(self, ctx, key: str = ""):
        self.key = key.encode()
        self.node = rclpy.create_node("test_driver", context=ctx)
        n = self.node
        self.pub_clock = n.create_publisher(T.TOPICS[T.CLOCK][1], T.CLOCK, T.TOPICS[T.CLOCK][2])
        self.pub_state = n.create_publisher(T.TOPICS[T.NAV_STATE][1], T.NAV_STATE, T.TOPICS[T.NAV_STATE][2])
        self.pub_fault = n.create_publisher(T.TOPICS[T.FAULT][1], T.FAULT, T.TOPICS[T.FAULT][2])
        self.pub_inject = n.create_publisher(T.TOPICS[T.INJECT][1], T.INJECT, T.TOPICS[T.INJECT][2])
        self.plans, self.decisions, self.diags = [], [], []
        n.create_subscription(T.TOPICS[T.PLAN][1], T.PLAN, self.plans.append, T.TOPICS[T.PLAN][2])
        n.create_subscription(T.TOPICS[T.DECISION][1], T.DECISION, self.decisions.append, T.TOPICS[T.DECISION][2])
        n.create_subscription(T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, self.diags.append, T.TOPICS[T.DIAGNOSTICS][2])

    def clock(self, t):
        from rosgraph_msgs.msg import Clock

        from mav_replan_ros.ros.conversions import sim_time

        self.pub_clock.publish(Clock(clock=sim_time(t)))

    def state(self, fs, t=None):
        """The state ``fs``, stamped ``t`` (default: its own time)."""
        from mav_replan_ros.ros.conversions import sim_time

        m = T.TOPICS[T.NAV_STATE][1]()
        m.t_s = float(fs.t if t is None else t)
        m.header.stamp = sim_time(m.t_s)
        m.position_m, m.velocity_mps, m.mass_kg, m.phase, m.stage = (
            list(map(float, fs.r)),
            list(map(float, fs.v)),
            float(fs.m),
            "ascent",
            1,
        )
        self.pub_state.publish(sign(m, self.key, "/mav_simulator") if self.key else m)

    def inject(self, m, t=0.0):
        """Publish the injection ``m``, stamped ``t``, signed with the driver's key (unsigned without one)."""
        from mav_replan_ros.ros.conversions import sim_time

        m.header.stamp = sim_time(t)
        self.pub_inject.publish(sign(m, self.key, "/test_driver") if self.key else m)

    def fault(self, t_fail, eta, detection_delay=0.2, key=None, publisher=DETECTOR):
        """Publish a fault event signed with ``key`` (default: the driver's; b"": unsigned) as ``publisher``."""
        self.pub_fault.publish(fault_msg(t_fail, eta, self.key if key is None else key, publisher, detection_delay))


def fault_msg(t_fail, eta, key: bytes, publisher=DETECTOR, detection_delay=0.2):
    """A stage-1 fault event, stamped at its detection; signed as ``publisher`` with ``key`` (unsigned when it
    is empty)."""
    from mav_replan_ros.ros.conversions import sim_time

    m = T.TOPICS[T.FAULT][1]()
    m.detection_time_s, m.estimated_fault_time_s, m.estimated_eta, m.confidence = (
        float(t_fail) + detection_delay,
        float(t_fail),
        float(eta),
        1.0,
    )
    m.stage, m.sequence, m.samples = 1, 1, 5
    m.header.stamp = sim_time(m.detection_time_s)
    return sign(m, key, publisher) if key else m


def _graph(ctx, **replanner_params):
    from mav_replan_ros.ros.nodes.replanner import ReplannerNode
    from mav_replan_ros.ros.provenance import new_key

    key = new_key()
    rp = ReplannerNode(
        context=ctx,
        autostart=True,
        warm_up=False,
        warm_start="none",
        lead_s=0.0,
        expected_solve_s=0.0,
        key_file=key_file(key),
        **replanner_params,
    )
    drv = Driver(ctx, key)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(rp)
    ex.add_node(drv.node)
    assert spin_until(
        ex, lambda: min(p.get_subscription_count() for p in (drv.pub_fault, drv.pub_state, drv.pub_clock)) >= 1
    )
    return rp, drv, ex


# R1 / R6: no unverified plan is ever published; a solve over its budget ends with a declared failure
@pytest.mark.parametrize("params", [{"max_iterations": 1}, {"time_budget_s": 1e-6}])
def test_r1_r6_failed_solve_publishes_no_plan(ctx, cfg, params):
    rp, drv, ex = _graph(ctx, **params)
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
    rp, drv, ex = _graph(ctx, stale_after_s=0.3)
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
    rp, drv, ex = _graph(ctx)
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

    rp, drv, ex = _graph(ctx)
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


# R7 a SIGKILLed recorder loses at most its flush window; the file reads back (streaming and replay)
@pytest.mark.slow  # a recorder process and 30 s of sim time
def test_r7_killed_recorder_loses_little(tmp_path):
    import signal

    from rclpy.executors import SingleThreadedExecutor as Ex
    from rosgraph_msgs.msg import Clock

    from mav_replan_ros.ros.bag.bagio import iter_raw
    from mav_replan_ros.ros.bag.replay import replan_check

    out = tmp_path / "killed.mcap"
    dom = str(fresh_domain())
    env = dict(os.environ, ROS_DOMAIN_ID=dom, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.recorder",
            "--ros-args",
            "-p",
            "autostart:=true",
            "-p",
            f"output:={out}",
            "-p",
            "flush_period_s:=0.5",
        ],
        env=env,
    )
    c = Context()
    rclpy.init(context=c, domain_id=int(dom))
    try:
        node = rclpy.create_node("feeder", context=c)
        ex = Ex(context=c)
        ex.add_node(node)
        pc = node.create_publisher(Clock, T.CLOCK, T.TOPICS[T.CLOCK][2])
        ps = node.create_publisher(T.TOPICS[T.STATE][1], T.STATE, T.TOPICS[T.STATE][2])
        assert spin_until(ex, lambda: ps.get_subscription_count() >= 1 and pc.get_subscription_count() >= 1, timeout=30)
        t = 0.0
        for _ in range(300):  # 30 s of sim time at 10 Hz, paced by the executor (no sleeps)
            t += 0.1
            m = Clock()
            m.clock.sec, m.clock.nanosec = int(t), round((t - int(t)) * 1e9) % 1_000_000_000
            pc.publish(m)
            s = T.TOPICS[T.STATE][1]()
            s.t_s = t
            ps.publish(s)
            ex.spin_once(timeout_sec=0.01)
        spin_until(ex, lambda: False, timeout=0.5)  # let the recorder take the last messages in
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        node.destroy_node()
    finally:
        if proc.poll() is None:
            proc.kill()
        rclpy.try_shutdown(context=c)
    times = [log * 1e-9 for topic, _, log, _ in iter_raw(out) if T.key(topic) == T.STATE]
    assert times, "nothing readable"
    lost = t - max(times)
    assert lost <= 1.0, f"lost {lost:.2f} s of sim time"
    assert replan_check(out) == []  # the project's replay reads the truncated file too


# R8 a killed or hung replanner: the loss is visible within the liveliness lease; the simulator flies on
@pytest.mark.slow  # a replanner process, waits on discovery and the liveliness lease
@pytest.mark.parametrize("how", ["SIGSTOP", "SIGKILL"])
def test_r8_lost_replanner_is_visible_and_the_vehicle_flies_on(ctx, how):
    import signal

    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.qos import LIVELINESS_LEASE_S

    dom = str(ctx.domain)
    env = dict(os.environ, ROS_DOMAIN_ID=dom, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mav_replan_ros.ros.nodes.replanner",
            "--ros-args",
            "-p",
            "autostart:=true",
            "-p",
            "warm_start:=none",
        ],
        env=env,
    )
    try:
        sim = SimulatorNode(context=ctx, autostart=True, real_time_factor=20.0)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(sim)
        assert spin_until(ex, lambda: sim.replanner_alive is True, timeout=30)
        os.kill(proc.pid, getattr(signal, how))
        t0 = time.perf_counter()
        assert spin_until(ex, lambda: sim.replanner_alive is False, timeout=10)
        # visible within the lease plus DDS slack: 3.0 s measured under the suite's two xdist
        # workers (2026-12-14), 3.05 s in a fresh clone's CI run (2026-12-18, SIGKILL)
        assert time.perf_counter() - t0 <= LIVELINESS_LEASE_S + 4.0
        # still flying its last valid plan (a periodic replan may have landed before the kill)
        t_lost, in_force = sim.sim.t, sim.sim.plan.plan_id
        assert spin_until(ex, lambda: sim.sim.t > t_lost + 1.0, timeout=10)
        assert sim.sim.plan.plan_id == in_force
    finally:
        if how == "SIGSTOP":
            os.kill(proc.pid, signal.SIGCONT)
        proc.kill()
        proc.wait(timeout=10)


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


# R15: only this run's replanner's plans are flown; an outsider's is refused
def _plan_from_here(cfg, sim, plan_id):
    """A genuine SJTR plan from the simulated vehicle's current state (no fault: eta 1)."""
    from mav_replan_ros.core.planning.replan import replan
    from mav_replan_ros.core.scp.problem import FaultState
    from mav_replan_ros.ros import conversions as cv

    fs = FaultState(sim.t, sim.r.copy(), sim.v.copy(), sim.m, 1.0, sim.t)
    return cv.plan_msg(replan(cfg, fs), plan_id, sim.t)


def test_r15_outsider_plans_are_refused_and_the_flight_reaches_its_orbit(ctx, cfg):
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.provenance import new_key, sign

    key = new_key()
    sim_node = SimulatorNode(context=ctx, autostart=True, real_time_factor=1.0, key_file=key_file(key))
    outsider = rclpy.create_node("outsider", context=ctx)
    pub = outsider.create_publisher(T.TOPICS[T.PLAN][1], T.PLAN, T.TOPICS[T.PLAN][2])
    ex = SingleThreadedExecutor(context=ctx)
    for n in (sim_node, outsider):
        ex.add_node(n)
    sim = sim_node.sim
    while sim.t < 10.0:
        sim.step(0.1)
    down = _plan_from_here(cfg, sim, 7)
    down.verified = True
    r_hat = sim.r / np.linalg.norm(sim.r)
    down.phases[0].u = np.tile(-r_hat, len(down.phases[0].t_s)).tolist()  # thrust pointing down
    forged = sign(_plan_from_here(cfg, sim, 8), new_key().encode(), "/mav_replanner")  # another key
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1)
    for k, msg in enumerate((down, forged), start=1):  # one at a time: the plan topic keeps the latest only
        pub.publish(msg)
        assert spin_until(ex, lambda k=k: sim_node.rejected["plan"] >= k)
    assert sim.plan.plan_id == 0  # still the nominal plan
    while sim.phase not in ("done", "impact"):
        sim.step(0.1)
    o = sim.orbit()
    assert sim.phase == "done" and abs(o.delta_h) <= 1e3 and o.eccentricity <= 1e-3  # orbit A reached
    ex.shutdown()
    outsider.destroy_node()
    sim_node.destroy_node()


def test_r15_the_replanners_signed_plan_is_flown_once(ctx, cfg):
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.provenance import new_key, sign

    key = new_key()
    sim_node = SimulatorNode(context=ctx, autostart=True, real_time_factor=1.0, key_file=key_file(key))
    sim = sim_node.sim
    while sim.t < 10.0:
        sim.step(0.1)
    msg = sign(_plan_from_here(cfg, sim, 1), key.encode(), "/mav_replanner")
    sim_node.on_plan(msg)
    assert sim_node.rejected["plan"] == 0 and sim.plan.plan_id == 1
    sim_node.on_plan(msg)  # the same signed plan again: a replay
    assert sim_node.rejected["plan"] == 1 and sim.plan.plan_id == 1
    keyless = SimulatorNode(context=ctx, autostart=True, real_time_factor=1.0)
    keyless.sim.t, keyless.sim.r, keyless.sim.v, keyless.sim.m = sim.t, sim.r, sim.v, sim.m
    keyless.on_plan(sign(_plan_from_here(cfg, sim, 2), key.encode(), "/mav_replanner"))
    assert keyless.rejected["plan"] == 1 and keyless.sim.plan.plan_id == 0  # no key: fails closed
    sim_node.destroy_node()
    keyless.destroy_node()
