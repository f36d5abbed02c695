"""Requirement 15 (docs/reliability.md's table): only this run's replanner's plans are flown, each
once, and only from where the vehicle is."""

import numpy as np
import pytest

from mav_replan_ros.core.planning.replan import replan

rclpy = pytest.importorskip("rclpy")
from graph_rig import key_file, spin_until
from rclpy.executors import SingleThreadedExecutor

from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.provenance import sign


# R15: only this run's replanner's plans are flown; an outsider's is refused
def _plan_from_here(cfg, sim, plan_id):
    """A genuine SJTR plan from the simulated vehicle's current state (no fault: eta 1)."""
    from mav_replan_ros.core.scp.problem import FaultState
    from mav_replan_ros.ros import conversions as cv

    fs = FaultState(sim.t, sim.r.copy(), sim.v.copy(), sim.m, 1.0, sim.t)
    return cv.plan_msg(replan(cfg, fs), plan_id, sim.t)


def test_r15_outsider_plans_are_refused_and_the_flight_reaches_its_orbit(ctx, cfg):
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.provenance import new_key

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
    from mav_replan_ros.ros.provenance import new_key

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
