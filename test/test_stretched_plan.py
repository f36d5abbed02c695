"""The plan in force stretched to a new fault estimate (core/planning/stretched_plan.py): its
burn lasts the same propellant at the lower flow with the directions stretched in time, the
guidance cycle flies it from the declaration until the fault replan answers, and the vehicle
flies it though it is not verified (and no other unverified plan)."""

import numpy as np
import pytest

from mav_replan_ros.core.flight.cycle import GuidanceCycle
from mav_replan_ros.core.flight.detection import FaultEstimate
from mav_replan_ros.core.model.propulsion import specific_impulse
from mav_replan_ros.core.planning.nominal_file import launch_state, load_nominal_phases
from mav_replan_ros.core.planning.stretched_plan import STRETCHED, stretched_burn, stretched_phases


@pytest.fixture(scope="module")
def nominal(cfg):
    return load_nominal_phases(cfg.mars.g0)


def test_a_stretched_burn_flies_the_planned_directions_on_the_slower_clock(cfg, nominal):
    ascent = nominal[0]
    now, k = 20.0, 2.5
    s = stretched_burn(ascent, now, k)
    assert s.t0 == now and s.tf == pytest.approx(now + k * (ascent.tf - now))
    assert s.thrust == pytest.approx(ascent.thrust / k) and s.mdot == pytest.approx(ascent.mdot / k)
    g0 = cfg.mars.g0
    assert specific_impulse(s.thrust, s.mdot, g0) == pytest.approx(specific_impulse(ascent.thrust, ascent.mdot, g0))
    t = np.linspace(now, s.tf, 41)
    planned = ascent.direction(now + (t - now) / k)
    err = np.degrees(np.arccos(np.clip(np.sum(s.direction(t) * planned, axis=1), -1.0, 1.0)))
    assert err.max() < 0.05  # the new nodes' interpolant against the plan's, in degrees
    assert stretched_burn(ascent, now, 1.0) is ascent and stretched_burn(nominal[1], now, k) is nominal[1]


def test_a_late_stage_1_burn_out_moves_the_orbit_burn_else_the_ignition_is_kept(nominal):
    ascent, coast, orbit = nominal
    short = stretched_phases(list(nominal), ascent.tf - 2.0, 1, 1.5)  # 3 s of burn for 2: before the ignition
    assert short[1].t0 == pytest.approx(ascent.tf + 1.0) and short[1].tf == coast.tf and short[2] is orbit
    assert short[0].u is not ascent.u
    late = stretched_phases(list(nominal), 30.0, 1, 30.0)  # a burn-out long after the planned ignition
    shift = late[0].tf - coast.tf
    assert shift > 0.0 and late[1].t0 == late[0].tf and late[1].tf == pytest.approx(late[0].tf)
    assert late[2].t0 == pytest.approx(orbit.t0 + shift) and late[2].tf == pytest.approx(orbit.tf + shift)
    burn = stretched_phases(list(nominal), orbit.t0 + 10.0, 2, 2.0)  # a stage-2 drop in the orbit burn
    assert burn[0] is ascent and burn[1] is coast
    assert burn[2].tf == pytest.approx(orbit.t0 + 10.0 + 2.0 * (orbit.tf - orbit.t0 - 10.0))


def _cycle_with_state(cfg, nominal, t: float) -> GuidanceCycle:
    cyc = GuidanceCycle(cfg, list(nominal), fixed_look_ahead_s=0.5)
    x = launch_state(cfg)
    cyc.on_imu(t, np.zeros(3), x.r, x.v, x.m, "ascent")
    return cyc


def test_the_cycle_stretches_the_plan_in_force_once_per_lower_thrust(cfg, nominal):
    cyc = _cycle_with_state(cfg, nominal, 10.0)
    out = cyc.on_estimate(FaultEstimate(10.0, 9.8, 0.5, 1.0, 4))
    assert out is not None and out.flown and out.request is None and out.decisions == ()
    plan = out.plan
    assert plan.status == STRETCHED and not plan.verified and plan.orbit_type == "A" and plan.fault.eta == 0.5
    assert plan.fault.t == 10.0 and cyc.phases is plan.phases and cyc.plan is None and cyc.stretched == 1
    assert plan.phases[0].tf == pytest.approx(10.0 + 2.0 * (nominal[0].tf - 10.0))
    assert cyc.request(10.0, plan.fault.r, plan.fault.v, plan.fault.m, "ascent").urgent  # the replan is still due
    again = _cycle_with_state(cfg, nominal, 10.0)
    again.on_estimate(FaultEstimate(10.0, 9.8, 0.5, 1.0, 4))
    assert again.on_estimate(FaultEstimate(10.5, 9.8, 0.5, 1.0, 4, sequence=2)) is None  # already flown for it
    assert again.on_estimate(FaultEstimate(11.0, 9.8, 0.6, 1.0, 4, sequence=3)) is None  # more thrust: as it is
    stretched_end = again.phases[0].tf
    lower = again.on_estimate(FaultEstimate(11.5, 9.8, 0.25, 1.0, 4, sequence=4))  # a deeper drop: by 0.5 / 0.25
    assert lower.plan.phases[0].tf == pytest.approx(11.5 + 2.0 * (stretched_end - 11.5))
    silent = GuidanceCycle(cfg, list(nominal), fixed_look_ahead_s=0.5)  # no navigation state yet
    assert silent.on_estimate(FaultEstimate(10.0, 9.8, 0.5, 1.0, 4)) is None and silent.urgent


def test_the_final_hold_judges_a_stretched_burn_once(cfg, nominal):
    """The burn end of a stretched orbit burn is its end: stretched again by the estimate it is
    already flown for, a stage-2 drop would lift the hold twice as far."""
    end = nominal[2].tf
    cyc = GuidanceCycle(cfg, list(nominal), fixed_look_ahead_s=0.5)
    cyc.on_imu(end - 9.0, np.zeros(3), np.array([3.7e6, 0.0, 0.0]), np.zeros(3), 80.0, "orbit")
    assert cyc.on_estimate(FaultEstimate(end - 9.0, end - 9.2, 0.2, 1.0, 4, stage=2)) is not None
    assert cyc.burn_end(end - 9.0) == pytest.approx(end - 9.0 + 9.0 / 0.2)


def test_the_vehicle_flies_a_stretched_plan_and_no_other_unverified_one(cfg, nominal, ctx):
    pytest.importorskip("mav_replan_msgs")
    from dataclasses import replace

    from mav_replan_ros.ros import conversions as cv
    from mav_replan_ros.ros.nodes.simulator import SimulatorNode
    from mav_replan_ros.ros.provenance import key_file, new_key, sign

    cyc = _cycle_with_state(cfg, nominal, 0.0)
    plan = cyc.on_estimate(FaultEstimate(0.0, 0.0, 0.5, 1.0, 4)).plan
    key = new_key()
    with key_file(key) as path:
        node = SimulatorNode(context=ctx, autostart=True, key_file=str(path))
    try:
        msg = sign(cv.plan_msg(plan, 1, 0.0), key.encode(), "/mav_replanner")
        assert node._plan_refusal(msg) is None
        other = sign(cv.plan_msg(replace(plan, status="max_iterations"), 2, 0.0), key.encode(), "/mav_replanner")
        assert node._plan_refusal(other) == "not verified"
    finally:
        node.destroy_node()
