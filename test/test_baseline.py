"""The multi-step baseline (downgrade P4 -> P3 -> P2) on the paper's four cases, and its pieces."""

import math

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.planning.baseline import GeneralReplanner
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.core.scp.terminal import p2_spec, plane_elements


@pytest.fixture(scope="module")
def general(cfg):
    return GeneralReplanner(cfg)


@pytest.fixture(scope="module")
def general_plans(cfg, general):
    return {k: general.replan(case_fault(cfg, k)) for k in (1, 2, 3, 4)}


# The steps the paper describes for each case (Tables 3-6).
EXPECTED_STEPS = {
    1: [("P4", "feasible")],
    2: [("P4", "infeasible"), ("P3", "feasible")],
    3: [("P4", "infeasible"), ("P3", "infeasible"), ("P2", "feasible")],
    4: [("P4", "infeasible"), ("P3", "infeasible"), ("P2", "feasible")],
}


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_general_method_types_and_steps(cfg, general_plans, k):
    plan = general_plans[k]
    assert plan.method == "general"
    assert plan.orbit_type == cfg.cases[k].expected_orbit_type
    assert [(s["name"], s["status"]) for s in plan.extra["steps"]] == EXPECTED_STEPS[k]
    assert plan.verified
    assert plan.final_mass >= cfg.vehicle.final_mass_floor - 1e-6
    assert plan.iterations == sum(s["iterations"] for s in plan.extra["steps"])


def test_general_agrees_with_sjtr_on_cases(general_plans, case_plans):
    for k in (1, 2, 3, 4):
        assert general_plans[k].orbit_type == case_plans[k].orbit_type


def test_p2_orbit_is_circular_and_case4_below_safe(cfg, general_plans):
    for k in (3, 4):
        o = general_plans[k].verification.orbit
        assert o.eccentricity < cfg.mission.classification.eccentricity_tol
    assert general_plans[4].verification.orbit.altitude < cfg.mission.safe_altitude
    assert general_plans[3].verification.orbit.altitude >= cfg.mission.safe_altitude


def test_p4_case2_needs_more_propellant_than_available(cfg, general_plans):
    s = general_plans[2].extra["steps"][0]
    assert s["name"] == "P4" and s["final_mass_kg"] < cfg.vehicle.final_mass_floor


def _fd_jac(fn, r, v, ps):
    x = np.concatenate([r, v])
    _, J = fn(r, v, ps)
    fd = np.zeros_like(J)
    for k in range(6):
        h = 1e-7 * max(1.0, abs(x[k]))
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        fd[:, k] = (fn(xp[:3], xp[3:], ps)[0] - fn(xm[:3], xm[3:], ps)[0]) / (2 * h)
    return J, fd


def test_plane_element_and_p2_jacobians(cfg):
    ps = PhaseSetup.build(cfg, case_fault(cfg, 1))
    rng = np.random.default_rng(3)
    r = np.array([0.2, -0.9, 0.1]) + 0.01 * rng.standard_normal(3)
    v = np.array([0.7, 0.2, 0.5]) + 0.01 * rng.standard_normal(3)
    for fn in (plane_elements, p2_spec(1.0, 1.0, cfg.solver.tie_break).functions):
        J, fd = _fd_jac(fn, r, v, ps)
        np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-8)
    pl, _ = plane_elements(r, v, ps)
    h = np.cross(r, v)
    assert pl[0] == pytest.approx(math.acos(h[2] / np.linalg.norm(h)) - cfg.mission.target.inclination)
