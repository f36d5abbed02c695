"""The Replan action (/mav/replan): a client in this process, the replanner node
in another. The case-2 state gives a verified B with feedback on the way; a new goal pre-empts
the running one; a cancel ends the goal canceled; a goal no replan can start from is refused with
its reason, without a solve."""

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import case_fault

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

import rclpy
from action_msgs.msg import GoalStatus
from graph_rig import fresh_domain, key_file
from mav_replan_msgs.action import Replan
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import conversions as cv
from mav_replan_ros.ros.provenance import authentic
from mav_replan_ros.ros.replan_action import ACTION

KEY = "replan-action-test-key"
pytestmark = pytest.mark.slow  # a replanner process and its solver children (~15 s)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The replanner node in its own process, on a domain of its own (its log: replanner.log)."""
    domain = fresh_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    log = tmp_path_factory.mktemp("replan_action") / "replanner.log"
    args = ["--ros-args", "-p", "autostart:=true", "-p", f"key_file:={key_file(KEY)}"]
    with open(log, "wb") as fh:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mav_replan_ros.ros.nodes.replanner", *args],
            env=env,
            stdout=fh,
            stderr=subprocess.STDOUT,
        )
    yield domain
    print(log.read_text()[-4000:])
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def client(server):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=server)
    node = rclpy.create_node("replan_action_test_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ac = ActionClient(node, Replan, ACTION)
    assert ac.wait_for_server(timeout_sec=60.0), "no /mav/replan server"
    yield ac, ex
    ac.destroy()
    node.destroy_node()
    rclpy.shutdown(context=ctx)


def goal_of(fs, warm_start: str = "") -> Replan.Goal:
    g = Replan.Goal()
    g.state.t_s, g.state.phase, g.state.mass_kg = float(fs.t), fs.phase, float(fs.m)
    g.state.header.stamp = cv.sim_time(fs.t)
    g.state.position_m, g.state.velocity_mps = fs.r.tolist(), fs.v.tolist()
    g.t_fail_s, g.eta, g.eta2, g.warm_start = float(fs.t_fail), float(fs.eta), float(fs.eta2), warm_start
    return g


def wait(ex, future, timeout_s: float = 60.0):
    ex.spin_until_future_complete(future, timeout_sec=timeout_s)
    assert future.done(), "no answer in time"
    return future.result()


def send(client, goal, feedback=None, tries: int = 3, timeout_s: float = 20.0):
    """The goal sent and accepted. A request that gets no answer in ``timeout_s`` is sent again: one
    sent before the server's reply writer has matched this client's reader is lost to DDS discovery
    (a loaded fresh clone's first goal had no answer in 60 s, the module's later goals at once). A
    second request pre-empts the first should that one have come through; only the feedback of the
    request last sent reaches ``feedback``."""
    ac, ex = client
    sent = [0]

    def of(k: int):
        return None if feedback is None else lambda m: feedback(m) if sent[0] == k else None

    for k in range(tries):
        sent[0] = k
        future = ac.send_goal_async(goal, feedback_callback=of(k))
        ex.spin_until_future_complete(future, timeout_sec=timeout_s)
        if future.done():
            break
    assert future.done(), f"no answer to {tries} goal requests"
    handle = future.result()
    assert handle.accepted
    return handle


def test_the_case2_state_gives_a_verified_b_with_feedback(cfg, client):
    _, ex = client
    fed = []
    handle = send(client, goal_of(case_fault(cfg, 2)), feedback=lambda m: fed.append(m.feedback))
    res = wait(ex, handle.get_result_async())
    r = res.result
    assert res.status == GoalStatus.STATUS_SUCCEEDED and r.success, r.reason
    assert r.decision.orbit_type == "B" and r.plan.orbit_type == "B" and r.plan.verified and r.decision.verified
    assert authentic(r.plan, KEY.encode())  # signed as /mav/plan's are
    assert [p.name for p in r.plan.phases] == ["ascent", "coast", "orbit"] and np.isfinite(r.plan.cutoff_energy_j_kg)
    its = [f.iteration for f in fed]
    assert (
        its
        and its == sorted(its)
        and its[-1] <= r.plan.iterations
        and all(np.isfinite(f.merit) and f.trust_radius_u > 0 for f in fed)
    )
    assert r.latency_s >= r.plan.solve_time_s > 0.0


def test_a_new_goal_preempts_the_running_one(cfg, client):
    _, ex = client
    first = send(client, goal_of(case_fault(cfg, 3), warm_start="none"))  # cold: tens of iterations
    second = send(client, goal_of(case_fault(cfg, 1)))
    r1 = wait(ex, first.get_result_async())
    r2 = wait(ex, second.get_result_async())
    assert r1.status == GoalStatus.STATUS_ABORTED and r1.result.status == "preempted" and not r1.result.success
    assert r2.status == GoalStatus.STATUS_SUCCEEDED and r2.result.success and r2.result.decision.orbit_type == "A"


def test_a_cancelled_goal_ends_canceled(cfg, client):
    _, ex = client
    fed = []
    handle = send(client, goal_of(case_fault(cfg, 3), warm_start="none"), feedback=lambda m: fed.append(m))
    t0 = time.monotonic()
    while not fed and time.monotonic() - t0 < 30.0:  # cancel mid-solve, once it reports
        ex.spin_once(timeout_sec=0.01)
    assert fed, "no feedback before the solve ended"
    cancel = wait(ex, handle.cancel_goal_async())
    assert len(cancel.goals_canceling) == 1
    res = wait(ex, handle.get_result_async())
    assert res.status == GoalStatus.STATUS_CANCELED and res.result.status == "canceled" and not res.result.success
    # the server is free again: the next goal is answered
    again = wait(ex, send(client, goal_of(case_fault(cfg, 1), warm_start="previous")).get_result_async())
    assert again.result.success


@pytest.mark.parametrize(
    "spoil, why",
    [
        (lambda g: setattr(g, "eta", 0.0), "thrust fractions"),
        (lambda g: setattr(g.state, "mass_kg", float("nan")), "non finite"),
        (lambda g: setattr(g.state, "phase", "done"), "phase"),
        (lambda g: setattr(g, "t_fail_s", 1e9), "fault time"),
        (lambda g: setattr(g, "warm_start", "magic"), "unknown warm start"),
    ],
)
def test_a_goal_no_replan_can_start_from_is_refused_with_its_reason(cfg, client, spoil, why):
    _, ex = client
    g = goal_of(case_fault(cfg, 2))
    spoil(g)
    res = wait(ex, send(client, g).get_result_async(), timeout_s=10.0)
    assert res.status == GoalStatus.STATUS_ABORTED and res.result.status == "rejected" and not res.result.success
    assert why in res.result.reason and "\n" not in res.result.reason


def test_the_external_simulator_example_flies_the_fault_to_orbit():
    """examples/external_sim_client.py as a user runs it, from the repository root: it starts
    its own replanner, flies case 2 in its own simulator (1.3x the planner's air density) by
    asking for replans, and exits 0 only when each came back verified and the orbit was reached."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, ROS_DOMAIN_ID=str(fresh_domain()))
    out = subprocess.run(
        [sys.executable, "examples/external_sim_client.py"],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("fault: t_fail 36.78 s, eta 0.2412") and len(lines) >= 4
    assert "reached; 0 failed replans" in lines[-1] and "NOT" not in lines[-1]
