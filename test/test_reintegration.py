"""The re-integration is bounded: a step cap, a wall-time budget and the surface; its RK45 stepper takes
scipy's steps."""

import math

import numpy as np
import pytest
from conftest import case_fault
from scipy.integrate import solve_ivp

from mav_replan_ros.core.model.dynamics import Model, state_derivative
from mav_replan_ros.core.planning.burn_phase import BurnPhase
from mav_replan_ros.core.planning.nominal import fault_on_nominal
from mav_replan_ros.core.planning.plan import verify
from mav_replan_ros.core.planning.reintegration import FlightStopped, flight_bounds, fly, scaled_atol
from mav_replan_ros.core.planning.replan import replan

ATOL = np.array([1e-4] * 3 + [1e-7] * 3 + [1e-9])


def _state(f):
    return np.concatenate([f.r, f.v, [f.m]])


def _up(f, n=9):
    """Radial-up thrust directions at n + 1 nodes."""
    return np.tile(f.r / np.linalg.norm(f.r), (n + 1, 1))


def test_bounded_flight_is_the_solve_ivp_flight(cfg):
    f = fault_on_nominal(cfg, 20.0, 0.3)
    ph = BurnPhase.ascent(cfg, f.t, f.t + 60.0, f.eta, _up(f))
    model = Model.from_mars(cfg.mars)
    # the same right-hand side (direction_at agrees with direction to rounding: test below)
    ref = solve_ivp(
        lambda t, y: state_derivative(model, t, y, ph.direction_at(t), ph.thrust, ph.mdot),
        (ph.t0, ph.tf),
        _state(f),
        method="DOP853",
        rtol=1e-11,
        atol=ATOL,
    )
    assert np.array_equal(fly(model, _state(f), [ph], **flight_bounds(cfg))[-1], ref.y[:, -1])


def test_near_zero_thrust_ends_at_the_surface_at_once(cfg):
    # solve --t-fail 20 --eta 1e-9: an ascent of ~1e11 s that hung the verification
    f = fault_on_nominal(cfg, 20.0, 1e-9)
    ph = BurnPhase.ascent(cfg, f.t, f.t + 1e11, f.eta, _up(f))
    with pytest.raises(FlightStopped) as exc:
        fly(Model.from_mars(cfg.mars), _state(f), [ph], **flight_bounds(cfg))
    assert exc.value.status == "impact" and f.t < exc.value.t < f.t + 1e3
    assert "below the surface" in str(exc.value)
    ver = verify(cfg, f, [ph], _state(f))
    assert not ver.ok and "below the surface" in ver.reason and ver.time < 5.0


def test_step_limit_and_time_budget(cfg):
    f = fault_on_nominal(cfg, 20.0, 0.3)
    r = f.r / np.linalg.norm(f.r) * cfg.mission.target.radius
    v = np.cross(cfg.mission.target.normal, r) / np.linalg.norm(r) * np.sqrt(cfg.mars.mu / np.linalg.norm(r))
    x0 = np.concatenate([r, v, [f.m]])
    coast = BurnPhase.coast(0.0, 1e7)  # ~1400 orbits
    model, ver = Model.from_mars(cfg.mars), cfg.solver.verification
    with pytest.raises(FlightStopped) as exc:
        fly(model, x0, [coast], max_steps=50, wall_budget_s=ver.wall_budget_s)
    assert exc.value.status == "step_limit" and "50 steps" in str(exc.value)
    with pytest.raises(FlightStopped) as exc:
        fly(model, x0, [coast], max_steps=ver.max_steps, wall_budget_s=0.0)
    assert exc.value.status == "time_budget"


def test_shipped_verification_accepts_the_plan_and_rejects_a_small_corruption(cfg, solver):
    """At solver.yaml's verification settings (RK45, chosen by
    benchmarks/verification_tolerance.py): the case-2 plan verifies, agreeing with a DOP853 rtol
    1e-12 flight to 10 % of each tolerance, for fewer evaluations than DOP853 at rtol 1e-11; its
    orbit burn 0.05 s longer (~0.25 m/s more, the tolerance is 0.1 m/s) is refused."""
    from dataclasses import replace

    tol = cfg.solver.verification
    assert (tol.method, tol.rtol) == ("RK45", 1e-9)
    plan = replan(cfg, case_fault(cfg, 2), solver=solver)
    ver = verify(cfg, plan.fault, plan.phases, plan.final)
    assert plan.verified and ver.ok
    ref = fly(
        Model.from_mars(cfg.mars),
        _state(plan.fault),
        plan.phases,
        rtol=1e-12,
        atol=scaled_atol(1e-12),
        **flight_bounds(cfg),
    )[-1]
    assert np.linalg.norm(ver.final[:3] - ref[:3]) <= 0.1 * tol.position_tol
    assert np.linalg.norm(ver.final[3:6] - ref[3:6]) <= 0.1 * tol.velocity_tol
    old = verify(
        cfg.with_solver(verification=replace(tol, method="DOP853", rtol=1e-11)), plan.fault, plan.phases, plan.final
    )
    assert old.ok and ver.evaluations < old.evaluations / 3
    longer = plan.phases[:-1] + [replace(plan.phases[-1], tf=plan.phases[-1].tf + 0.05)]
    bad = verify(cfg, plan.fault, longer, plan.final)
    assert not bad.ok and "velocity differs" in bad.reason


def test_direction_at_one_time_is_the_interpolant(rng):
    from mav_replan_ros.core.planning.burn_phase import BurnPhase

    u = rng.normal(size=(31, 3))
    ph = BurnPhase("ascent", 10.0, 60.0, 1e4, 3.0, u)
    times = np.concatenate([rng.uniform(5.0, 65.0, 50), ph.node_times()])  # outside, inside, on the nodes
    for t in times:
        np.testing.assert_allclose(ph.direction_at(float(t)), ph.direction(t)[0], rtol=0, atol=1e-14)
    assert BurnPhase.coast(0.0, 5.0).direction_at(1.0) == (0.0, 0.0, 0.0)


def _same_steps(ref, ours) -> int:
    """Step scipy's stepper ``ref`` and ours side by side to the end; the number of steps."""
    assert ours.h_abs == pytest.approx(ref.h_abs, rel=1e-12)
    steps = 0
    while ref.status == "running":
        ref.step()
        ours.step()
        steps += 1
        # the step control raises the error norm to -1/5: rounding apart, the steps agree to 1e-8
        assert ours.t == pytest.approx(ref.t, rel=1e-8)
        np.testing.assert_allclose(ours.y, ref.y, rtol=1e-8, atol=1e-6)
    assert ours.status == "finished" and ours.nfev == ref.nfev
    return steps


def test_the_verification_stepper_takes_scipys_rk45_steps(cfg):
    """dormand_prince.DormandPrince45 (the verification's RK45) against scipy's RK45 on the same
    right-hand side: the same steps and states to rounding (1e-8) on a burn at the verification's
    tolerance, and on y' = -50 (y - cos t), whose steps grow until some are rejected."""
    from scipy.integrate import RK45

    from mav_replan_ros.core.model.dynamics import state_derivative_floats
    from mav_replan_ros.core.planning.dormand_prince import DormandPrince45

    f = fault_on_nominal(cfg, 20.0, 0.3)
    ph = BurnPhase.ascent(cfg, f.t, f.t + 60.0, f.eta, _up(f))
    model = Model.from_mars(cfg.mars)
    atol = scaled_atol(1e-9)
    ref = RK45(
        lambda t, y: state_derivative(model, t, y, ph.direction_at(t), ph.thrust, ph.mdot),
        ph.t0,
        _state(f),
        ph.tf,
        rtol=1e-9,
        atol=atol,
    )
    ours = DormandPrince45(
        lambda t, y: state_derivative_floats(model, y, ph.direction_at(t), ph.thrust, ph.mdot),
        ph.t0,
        _state(f),
        ph.tf,
        1e-9,
        atol,
    )
    assert _same_steps(ref, ours) > 5
    ref = RK45(lambda t, y: -50.0 * (y - np.cos(t)), 0.0, [0.0], 10.0, rtol=1e-6, atol=1e-9)
    ours = DormandPrince45(lambda t, y: (-50.0 * (y[0] - math.cos(t)),), 0.0, [0.0], 10.0, 1e-6, [1e-9])
    steps = _same_steps(ref, ours)
    assert ref.nfev > 6 * steps + 2  # rejected steps were retried, by both


def test_the_verification_stepper_reports_a_step_size_underflow():
    """A right-hand side that blows up at t = 1 (y' = 1 / (1 - t)^2): the step shrinks until it
    is below the spacing of the numbers, and the stepper fails with a message, as scipy's does."""
    from mav_replan_ros.core.planning.dormand_prince import DormandPrince45

    ode = DormandPrince45(lambda t, y: (1.0 / (1.0 - t) ** 2,), 0.0, [1.0], 2.0, 1e-9, [1e-12])
    message = None
    for _ in range(10_000):
        message = ode.step()
        if ode.status != "running":
            break
    assert ode.status == "failed" and "step size" in message and ode.t < 1.0


def test_the_verification_stepper_checks_its_tolerances():
    """A scalar atol stands for every component, one of the wrong length or negative is refused
    (zip would cut it short), and rtol is floored at 100 machine epsilons as scipy floors it."""
    import sys

    from mav_replan_ros.core.planning.dormand_prince import DormandPrince45

    def rhs(t, y):
        return (y[1], -y[0])

    assert DormandPrince45(rhs, 0.0, [1.0, 0.0], 1.0, 1e-9, 1e-12).atol == [1e-12, 1e-12]
    for atol in ([1e-12], [1e-12, 1e-12, 1e-12], [1e-12, -1.0]):
        with pytest.raises(ValueError, match="atol"):
            DormandPrince45(rhs, 0.0, [1.0, 0.0], 1.0, 1e-9, atol)
    assert DormandPrince45(rhs, 0.0, [1.0, 0.0], 1.0, 0.0, 1e-12).rtol == 100 * sys.float_info.epsilon
