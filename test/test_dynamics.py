"""Dynamics (eq. 2-5): analytic Jacobians against finite differences, physical invariants."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mav_replan_ros.core.model.dynamics import Model, Scaling, accel, accel_jacobians, density, state_derivative
from mav_replan_ros.core.model.propulsion import mass_flow


def _states(cfg, rng, n, alt_km):
    dirs = rng.standard_normal((n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    r = dirs * (cfg.mars.radius + alt_km * 1e3)
    v = rng.standard_normal((n, 3)) * 800.0
    u = rng.standard_normal((n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    m = rng.uniform(100, 350, n)
    return r, v, u, m


@pytest.mark.parametrize("alt_km", [5.0, 60.0, 119.0, 200.0])
@pytest.mark.parametrize("continuous", [False, True])
def test_jacobians_match_finite_differences(cfg, rng, alt_km, continuous):
    sc = Scaling.from_config(cfg)
    mod = Model.from_mars(cfg.mars, continuous_cutoff=continuous).scaled(sc)
    r, v, u, m = _states(cfg, rng, 6, alt_km)
    r, v, m = r / sc.length, v / sc.speed, m / sc.mass
    thrust = 4000.0 / sc.force
    Gr, Gv, Gm, Gu = accel_jacobians(mod, r, v, u, m, thrust)
    eps = 1e-7
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        fd_r = (accel(mod, r + e, v, u, m, thrust) - accel(mod, r - e, v, u, m, thrust)) / (2 * eps)
        fd_v = (accel(mod, r, v + e, u, m, thrust) - accel(mod, r, v - e, u, m, thrust)) / (2 * eps)
        fd_u = (accel(mod, r, v, u + e, m, thrust) - accel(mod, r, v, u - e, m, thrust)) / (2 * eps)
        np.testing.assert_allclose(Gr[:, :, k], fd_r, atol=1e-6, rtol=1e-5)
        np.testing.assert_allclose(Gv[:, :, k], fd_v, atol=1e-6, rtol=1e-5)
        np.testing.assert_allclose(Gu[:, None] * e[None] / eps, fd_u, atol=1e-6, rtol=1e-5)
    fd_m = (accel(mod, r, v, u, m + eps, thrust) - accel(mod, r, v, u, m - eps, thrust)) / (2 * eps)
    np.testing.assert_allclose(Gm, fd_m, atol=1e-6, rtol=1e-5)


def test_drag_jacobian_is_not_trivially_zero(cfg, rng):
    """At 5 km the drag terms carry weight, so the check above is a real one."""
    sc = Scaling.from_config(cfg)
    mod = Model.from_mars(cfg.mars).scaled(sc)
    r, v, u, m = _states(cfg, rng, 3, 5.0)
    _, Gv, _, _ = accel_jacobians(mod, r / sc.length, v / sc.speed, u, m / sc.mass, 0.0)
    assert np.max(np.abs(Gv)) > 1e-3


def test_density_model(cfg):
    mod = Model.from_mars(cfg.mars)
    rho, _ = density(mod, np.array([0.0, 11.1e3, 119.9e3, 120.0e3, 300e3]))
    assert rho[0] == pytest.approx(0.012)
    assert rho[1] == pytest.approx(0.012 / np.e)
    assert rho[2] > 0 and rho[3] == 0 and rho[4] == 0
    cont = Model.from_mars(cfg.mars, continuous_cutoff=True)
    rho_c, _ = density(cont, np.array([119.999e3, 120.0e3]))
    rho_low, _ = density(cont, np.array([60e3]))
    assert rho_low[0] == pytest.approx(0.012 * np.exp(-60 / 11.1), rel=1e-9)
    assert 0.0 < rho_c[0] < 1e-9  # continuous: tends to 0 at the top


def test_scaling_makes_mu_one(cfg):
    sc = Scaling.from_config(cfg)
    mod = Model.from_mars(cfg.mars).scaled(sc)
    assert mod.mu == pytest.approx(1.0)
    assert cfg.mission.target.radius / sc.length == pytest.approx(1.0)


def test_gravity_points_down_and_has_right_magnitude(cfg):
    mod = Model.from_mars(cfg.mars)
    r = np.array([[cfg.mars.radius + 300e3, 0, 0]])
    a = accel(mod, r, np.zeros((1, 3)), np.zeros((1, 3)), np.array([100.0]), 0.0)
    assert a[0, 0] == pytest.approx(-cfg.mars.mu / r[0, 0] ** 2)


@settings(max_examples=30, deadline=None)
@given(eta=st.floats(0.0, 1.0), m=st.floats(80.0, 350.0))
def test_mass_never_increases_and_fault_never_raises_thrust(cfg, eta, m):
    """At eta T1 the mass falls at eta times the rated flow (eq. 5), and the thrust acceleration
    along u is (1 - eta) T1 / m below the rated one (eq. 4), whatever the drag and gravity."""
    s1, g0 = cfg.vehicle.stage1, cfg.mars.g0
    mod = Model.from_mars(cfg.mars)
    rated = mass_flow(s1.thrust, s1.isp, g0)
    thrust, mdot = eta * s1.thrust, mass_flow(eta * s1.thrust, s1.isp, g0)
    x = np.concatenate([cfg.mission.launch_r * 1.01, [100.0, 0, 0], [m]])
    u = np.array([1.0, 0, 0])
    xd = state_derivative(mod, 0.0, x, u, thrust, mdot)
    assert xd[6] <= 0.0
    assert xd[6] == pytest.approx(-eta * rated, rel=1e-12, abs=1e-15)
    xd_rated = state_derivative(mod, 0.0, x, u, s1.thrust, rated)
    drop = (1.0 - eta) * s1.thrust / m * u
    np.testing.assert_allclose(xd_rated[3:6] - xd[3:6], drop, rtol=1e-9, atol=1e-12)


def test_mass_flow_reproduces_the_papers_fault_masses(cfg):
    """Table 2's m_fail is the lift-off mass less t_fail of rated stage-1 flow (to its rounding),
    and the propellant lasts 62.57 s (docs/problem.md, 'Vehicle')."""
    s1 = cfg.vehicle.stage1
    rated = mass_flow(s1.thrust, s1.isp, cfg.mars.g0)
    for case in cfg.cases.values():
        assert cfg.vehicle.liftoff_mass - case.t_fail * rated == pytest.approx(case.m, abs=0.02)
    assert s1.propellant / rated == pytest.approx(62.57, abs=0.01)


@pytest.mark.parametrize("continuous", [False, True])
def test_accel_one_is_accel_for_one_state(cfg, continuous):
    """The one-state fast path writes the same equation: it agrees with the vectorised one to
    rounding, inside and above the atmosphere, with and without thrust and a density scale."""
    from mav_replan_ros.core.model.dynamics import accel_one

    mod = Model.from_mars(cfg.mars, continuous_cutoff=continuous)
    rng = np.random.default_rng(3)
    for _ in range(200):
        h = rng.uniform(0.0, 200e3)
        d = rng.normal(size=3)
        r = d / np.linalg.norm(d) * (cfg.mars.radius + h)
        v, u = rng.normal(0.0, 2000.0, 3), rng.normal(size=3)
        m, thrust, k = rng.uniform(80.0, 350.0), float(rng.choice([0.0, 800.0, 9000.0])), rng.uniform(0.5, 1.5)
        ref = accel(mod, r[None], v[None], u[None], np.array([m]), thrust, density_scale=k)[0]
        np.testing.assert_allclose(
            accel_one(mod, r, v, u, m, thrust, density_scale=k), ref, rtol=1e-12, atol=1e-15 * np.abs(ref).max()
        )
