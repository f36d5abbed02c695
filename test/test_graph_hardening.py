"""Hardening of the whole graph (separate processes), each attack asserted by the mission outcome:

- the replanner's solver child SIGKILLed, or SIGSTOPped and left stopped, while it solves the
  case-2 fault: the solve is lost (or found hung), retried on the warm spare, and the retry's plan
  decides B and is verified to reach it (the run ends once that plan has flown 3 s: the flight on
  from a verified plan is every case-2 flight's, asserted to its end in test_ros_graph.py);
- an outsider's ``/mav/fault`` with eta 1e-9 (unsigned, and one signed with another key) on the
  no-fault flight: refused and counted by the replanner, and the flight still reaches A.

The solver child is found from the replanner node's process (``/proc``): its children are the
active child and the warm spare, and the active one is always the older (a spare is started after
the child it stands beside), so the test strikes the oldest child once it is running a solve
(state R) after the fault event was seen. Each launch has a domain id of its own (``fresh_domain``).
"""

import os
import signal
import threading
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from graph_rig import fresh_domain, outside_node

from mav_replan_ros.core.config.params import load_config
from mav_replan_ros.ros.launch import launchers, monitor
from mav_replan_ros.ros.launch.graph import run
from mav_replan_ros.ros.launch.result import summary
from mav_replan_ros.ros.launch.scenario import GraphScenario

pytestmark = pytest.mark.slow  # each test launches the whole graph (15-50 s of wall time)


def _stat(pid: int) -> tuple[str, int, int]:
    """(state, parent pid, start time in clock ticks) of a process, from /proc/<pid>/stat."""
    with open(f"/proc/{pid}/stat") as f:
        text = f.read()
    rest = text[text.rindex(")") + 2 :].split()
    return rest[0], int(rest[1]), int(rest[19])


def _children(pid: int) -> list[int]:
    """The living children of ``pid``, oldest first."""
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                state, ppid, start = _stat(int(entry))
            except (OSError, ValueError, IndexError):
                continue
            if ppid == pid and state not in "ZX":
                kids.append((start, int(entry)))
    return [p for _, p in sorted(kids)]


def replanner_values(r) -> list[dict]:
    """The replanner's diagnostics values, in order."""
    return [
        {kv["key"]: kv["value"] for kv in st["values"]}
        for d in r.diagnostics
        for st in d["status"]
        if st["name"] == "mav_replanner"
    ]


def replanner_messages(r) -> list[str]:
    return [st["message"] for d in r.diagnostics for st in d["status"] if st["name"] == "mav_replanner"]


class SolverStrike:
    """Sends ``sig`` to the replanner's active solver child once the launch's monitor has seen the
    first fault event and that child is running a solve (state R in two reads 2 ms apart)."""

    def __init__(self, monkeypatch, sig: int):
        self.sig = sig
        self.fault_seen = threading.Event()
        self.stop = threading.Event()  # set by release: the watcher's pauses end, and so does it
        self.replanner_pid: int | None = None
        self.struck: int | None = None  # pid of the child that got the signal
        self.wall: float | None = None  # perf_counter of the strike
        self.gone_after: float | None = None  # wall seconds from the strike until the node had reaped that child
        real_node, real_on_fault = launchers.node_process, monitor.Monitor.on_fault

        def node_process(name, params, env, *ns):
            proc = real_node(name, params, env, *ns)
            if name == "replanner":
                self.replanner_pid = proc.pid
            return proc

        def on_fault(mon, m):
            real_on_fault(mon, m)
            self.fault_seen.set()

        monkeypatch.setattr(launchers, "node_process", node_process)
        monkeypatch.setattr(monitor.Monitor, "on_fault", on_fault)
        self.thread = threading.Thread(target=self._watch, daemon=True)
        self.thread.start()

    def _busy(self, pid: int) -> bool:
        try:
            if _stat(pid)[0] != "R":
                return False
            self.stop.wait(0.002)
            return _stat(pid)[0] == "R"
        except OSError:
            return False

    def _watch(self) -> None:
        if not self.fault_seen.wait(timeout=120.0) or self.replanner_pid is None:
            return
        deadline = time.perf_counter() + 20.0
        while time.perf_counter() < deadline:
            kids = _children(self.replanner_pid)
            if kids and self._busy(kids[0]):
                os.kill(kids[0], self.sig)
                self.struck, self.wall = kids[0], time.perf_counter()
                break
            if self.stop.wait(0.002):
                return
        while self.struck is not None and time.perf_counter() < deadline + 30.0:
            try:
                if _stat(self.struck)[1] != self.replanner_pid:  # the pid was reaped (and maybe reused)
                    break
            except (OSError, ValueError, IndexError):
                break
            if self.stop.wait(0.01):
                break
        if self.wall is not None:
            self.gone_after = time.perf_counter() - self.wall

    def release(self) -> None:
        """A stopped child that is somehow still there is continued (the node kills it when it finds it hung)."""
        self.thread.join(timeout=1.0)
        self.stop.set()
        self.thread.join(timeout=1.0)
        if self.struck is not None and self.sig == signal.SIGSTOP:
            try:
                os.kill(self.struck, signal.SIGCONT)
            except ProcessLookupError:
                pass


def _unattacked_fault_plan_start(tmp_path, rtf: float) -> float:
    """The start [s] of the fault's first plan in case 2 without an attack, at ``rtf`` (the run ends
    once the decision is out and flown)."""
    sc = GraphScenario.load("case2").with_changes(
        name="t-case2-unattacked", real_time_factor=rtf, stop_after_decision=True, max_wall_s=200.0
    )
    r = run(sc, out_dir=tmp_path / "unattacked", single_process=False, record=False)
    k = r.first_fault_plan()
    assert k is not None, summary(r)
    return float(r.plans[k]["initial_time_s"])


# The real-time factor of each: a hung child is found after the solver's 5 s budget plus 1 s of
# wall time, 6 x rtf seconds of flight, and B was lost when the fault's plan started later than
# about 62 s (measured on two loaded cores: starts of 62 to 126 s gave C). With the retry disabled
# these flights still reached B, from the periodic replan cadence_s (20 s) after the lost request;
# a 60 s cadence lost B with the retry too (the plan flown 60 s without a replan). So the test
# tells the retry from the periodic replan by the time the fault's plan was asked for.
@pytest.mark.parametrize("sig, rtf", [(signal.SIGKILL, 3.0), (signal.SIGSTOP, 2.0)], ids=["SIGKILL", "SIGSTOP"])
def test_a_solver_child_lost_mid_solve_is_replaced_and_the_retry_decides_b(tmp_path, monkeypatch, sig, rtf):
    """Case 2 (B, ~300 km): the fault's solve is lost with its child (killed), or its child hangs
    (stopped, left stopped: found hung after the solver's budget plus 1 s); the solve is retried on
    the spare from the newest state, and its plan decides B, verified to reach it."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
    strike = SolverStrike(monkeypatch, sig)
    sc = GraphScenario.load("case2").with_changes(
        name=f"t-case2-{signal.Signals(sig).name}", real_time_factor=rtf, stop_after_decision=True, max_wall_s=300.0
    )
    try:
        r = run(sc, out_dir=tmp_path, single_process=False, record=False)
    finally:
        strike.release()
    text = summary(r)
    assert strike.struck is not None, "no solve was seen running after the fault event\n" + text
    assert not r.node_failures and r.achieved is None, text  # the short scenario: it ends in flight
    values = replanner_values(r)[-1]
    assert int(values["solves_lost"]) >= 1 and int(values["solver_restarts"]) >= 1, values
    lost = "solve lost" if sig == signal.SIGKILL else "gave no answer"
    assert any("replan failed" in m and lost in m for m in replanner_messages(r)), replanner_messages(r)
    # the child was replaced at once (killed) or within its solve's wall limit, the budget + 1 s (stopped)
    assert strike.gone_after is not None and strike.gone_after <= (2.0 if sig == signal.SIGKILL else 6.0 + 2.0), (
        strike.gone_after
    )
    # the strike hit the fault's solve: no plan on the fault estimate came before it
    k = r.first_fault_plan()
    assert k is not None and r.plan_walls[k] > strike.wall, text
    # and the fault's plan was asked for by the retry: before the next periodic replan could be due,
    # the burns' cadence after the lost request (without the retry, measured: it came from that periodic replan)
    pid = r.plans[k]["plan_id"]
    asked = next(
        (
            float(v["plan_from_t_s"])
            for v, m in zip(replanner_values(r), replanner_messages(r))
            if m.startswith(f"plan {pid} published")
        ),
        None,
    )
    cadence = sc.cadence_s or load_config().guidance.cadence.burn_s  # 0: guidance.yaml's
    assert asked is not None and asked < r.fault_event["detection_time_s"] + cadence, (asked, text)
    if (
        sig == signal.SIGKILL
    ):  # the retry comes at once, from the spare: its plan starts within 10 s of an unattacked run's
        start, unattacked = r.plans[k]["initial_time_s"], _unattacked_fault_plan_start(tmp_path, rtf)
        assert start <= unattacked + 10.0, (start, unattacked, text)
    # the outcome: the decision is the fault's B, on the retry's plan, verified to reach it (~300 km)
    assert [d["orbit_type"] for d in r.decisions][:2] == ["A", "B"] and r.decision["orbit_type"] == "B", text
    plan = r.plans[k]
    assert plan["orbit_type"] == "B" and plan["verified"], text
    assert abs(plan["verification"]["altitude_m"] - 300e3) < 5e3, text


def _hostile_fault_events(domain: int, stop: threading.Event, sent: list) -> None:
    """An outside node on the run's domain: once the flight is 5 s in, a /mav/fault with eta 1e-9,
    unsigned; once the replanner has said it refused it, another, signed (as the detector) with a
    key of its own. One after the other: the latched topic keeps one event per reader, so a second
    that came before the first was taken would replace it."""
    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.provenance import new_key, sign
    from mav_replan_ros.ros.qos import LATEST

    with outside_node(domain, "outsider") as (node, ex):
        t_sim, refused = [0.0], [0]
        node.create_subscription(T.TOPICS[T.STATE][1], T.STATE, lambda m: t_sim.__setitem__(0, float(m.t_s)), LATEST)

        def on_diag(arr) -> None:
            refused[0] += sum(
                st.name == "mav_replanner" and st.message.startswith("fault event refused") for st in arr.status
            )

        node.create_subscription(T.TOPICS[T.DIAGNOSTICS][1], T.DIAGNOSTICS, on_diag, T.TOPICS[T.DIAGNOSTICS][2])
        pub = node.create_publisher(T.TOPICS[T.FAULT][1], T.FAULT, T.TOPICS[T.FAULT][2])
        while not stop.is_set() and t_sim[0] < 5.0:
            ex.spin_once(timeout_sec=0.05)
        for key in (b"", new_key().encode()):
            m = T.TOPICS[T.FAULT][1]()
            m.detection_time_s, m.estimated_fault_time_s, m.estimated_eta, m.confidence = (
                t_sim[0],
                t_sim[0] - 0.5,
                1e-9,
                1.0,
            )
            m.stage, m.sequence, m.samples = 1, len(sent) + 1, 5
            m.header.stamp.sec = int(t_sim[0])
            pub.publish(sign(m, key, "/mav_fault_detector") if key else m)
            sent.append(m)
            deadline = time.perf_counter() + 20.0
            while not stop.is_set() and refused[0] < len(sent) and time.perf_counter() < deadline:
                ex.spin_once(timeout_sec=0.05)
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)


def test_outsider_fault_events_are_refused_and_the_flight_reaches_a(tmp_path, monkeypatch):
    domain = fresh_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    stop, sent = threading.Event(), []
    outsider = threading.Thread(target=_hostile_fault_events, args=(domain, stop, sent), daemon=True)
    outsider.start()
    sc = GraphScenario.load("nofault").with_changes(
        name="t-outsider-fault", lockstep=True, warm_start="none", max_wall_s=150.0
    )
    try:
        r = run(sc, out_dir=tmp_path, single_process=False, record=False)
    finally:
        stop.set()
        outsider.join(timeout=10.0)
    text = summary(r)
    assert len(sent) == 2, "the outsider never saw the flight"
    assert r.ok, text
    values = replanner_values(r)[-1]
    assert int(values["fault_events_refused"]) == 2 and int(values["fault_events"]) == 0, values
    refusals = [m for m in replanner_messages(r) if m.startswith("fault event refused")]
    assert len(refusals) == 2 and all("not signed with this run's key" in m for m in refusals), refusals
    # the launch's record keeps the outsider's apart; its reader may see only the second of the two
    # (a latched topic keeps one event per reader: a busy monitor can take the second's place first)
    assert r.fault_events == [] and 1 <= len(r.refused_fault_events) <= 2
    # the outcome: nothing was planned on the forged estimate and the nominal A is reached
    assert r.plans and all(p["eta"] == 1.0 and p["orbit_type"] == "A" for p in r.plans), text
    assert [d["orbit_type"] for d in r.decisions] == ["A"], text
    assert r.final_phase == "done" and r.reached and abs(r.achieved["altitude_m"] - 300e3) < 1e3, text
    assert np.isfinite(r.achieved["eccentricity"])
