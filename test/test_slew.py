"""The slew limit (core/scp/slew.py): a replan's burn starts from the direction in force and turns
from it no faster than vehicle.yaml's slew rate; without a direction in force nothing changes."""

import dataclasses
import math

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.flight.prediction import direction_in_force, predict_ahead
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.layout import Layout
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.core.scp.slew import H_MIN, Slew


def _angle(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return math.acos(float(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))


def _rotated(d: np.ndarray, deg: float) -> np.ndarray:
    """``d`` turned by ``deg`` about an axis normal to it."""
    axis = np.cross(d, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    a = math.radians(deg)
    return d * math.cos(a) + np.cross(axis, d) * math.sin(a) + axis * (axis @ d) * (1 - math.cos(a))


@pytest.fixture(scope="module")
def turned(cfg, solver, case_plans):
    """Case 2 replanned from its fault state with a direction in force 20 deg off the plan's own."""
    free = case_plans[2]
    ascent = free.phases[0]
    d = _rotated(ascent.direction(ascent.t0)[0], 20.0)
    fs = dataclasses.replace(case_fault(cfg, 2), direction=d)
    return free, d, replan(cfg, fs, solver=solver)


def test_a_replan_starts_from_the_direction_in_force(turned):
    free, d, plan = turned
    ascent = plan.phases[0]
    assert math.degrees(_angle(free.phases[0].direction(ascent.t0)[0], d)) == pytest.approx(20.0, abs=1e-6)
    assert math.degrees(_angle(ascent.direction(ascent.t0)[0], d)) < 0.01


def test_it_turns_from_it_no_faster_than_the_slew_rate(cfg, turned):
    _, d, plan = turned
    ascent = plan.phases[0]
    t = ascent.node_times()
    chord = np.linalg.norm(ascent.u / np.linalg.norm(ascent.u, axis=1, keepdims=True) - d, axis=1)
    allowed = cfg.vehicle.slew_rate * (t - t[0]) + math.sqrt(3.0) * H_MIN
    assert np.all(chord <= allowed * (1.0 + 1e-6) + 1e-5)
    assert np.any(chord[1:6] >= 0.5 * allowed[1:6]), "the limit binds on the first nodes of a 20 deg turn"


def test_the_limited_replan_still_reaches_its_orbit(turned):
    free, _, plan = turned
    assert plan.verified and plan.orbit_type == free.orbit_type
    assert plan.final[6] == pytest.approx(free.final[6], abs=0.05)  # the turn costs little propellant [kg]


def test_without_a_direction_in_force_nothing_is_bounded(cfg, solver):
    ps = PhaseSetup.build(cfg, case_fault(cfg, 2))
    lay = solver.layout_for(ps.phases)
    z = np.zeros(lay.nc)
    assert Slew.build(lay, ps, solver.ops, z).nodes == 0
    steered = dataclasses.replace(case_fault(cfg, 2), direction=np.array([1.0, 0.0, 0.0]))
    box = Slew.build(lay, PhaseSetup.build(cfg, steered), solver.ops, z)
    assert 0 < box.nodes < lay.n1 and np.array_equal(box.cols, lay.u1.start + np.arange(3 * box.nodes))


def test_clamp_moves_a_direction_towards_d_into_the_box_and_the_unit_ball(rng):
    lay = Layout(10, 5, ("orbit",))
    d = np.array([0.0, 0.6, 0.8])
    n = 4
    box = Slew(lay.u3.start + np.arange(3 * n), np.tile(d, n), np.repeat([1e-4, 0.05, 0.2, 0.5], 3), n)
    z = rng.normal(size=lay.nc)
    u = z[lay.u].reshape(-1, 3)
    z[lay.u] = (u / np.linalg.norm(u, axis=1, keepdims=True)).ravel()
    out = box.clamp(z)
    gap = np.abs(out[box.cols] - box.centre)
    assert np.all(gap <= box.half * (1 + 1e-12))
    assert np.all(np.linalg.norm(out[lay.u].reshape(-1, 3), axis=1) <= 1.0 + 1e-12)
    assert np.array_equal(out[3 * n :], z[3 * n :])
    inside = box.clamp(out)
    assert np.allclose(inside, out, rtol=0.0, atol=1e-15), "a point inside stays where it is"
    lo, hi = box.bounds(out, np.full(lay.nc, 0.1))
    assert np.all(lo <= out) and np.all(out <= hi)
    assert np.all(hi[box.cols] <= box.centre + box.half) and np.all(lo[box.cols] >= box.centre - box.half)


@pytest.mark.parametrize("direction", [[1.0, 0.0], [2.0, 0.0, 0.0], [np.nan, 0.0, 1.0]])
def test_a_direction_that_is_no_unit_vector_is_an_input_error(cfg, direction):
    fs = dataclasses.replace(case_fault(cfg, 2), direction=np.array(direction))
    with pytest.raises(InputError, match="unit 3-vector"):
        PhaseSetup.build(cfg, fs)


def test_the_predicted_state_carries_the_plan_in_forces_direction(cfg, case_plans):
    plan = case_plans[2]
    f = plan.fault
    x = np.concatenate([f.r, f.v, [f.m]])
    fs = predict_ahead(cfg, f.t, x, "ascent", plan.phases, f.eta, 1.0, f.t_fail, 5.0)
    assert fs.phase == "ascent"
    assert np.allclose(fs.direction, plan.phases[0].direction(f.t + 5.0)[0])
    coast = plan.phases[1]
    assert direction_in_force(plan.phases, "coast", 0.5 * (coast.t0 + coast.tf)) is None
