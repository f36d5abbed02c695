"""SJTR on the paper's four reference fault cases (Table 2): orbit types, verification, physics."""

import math

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.scp.guess import cold_guess
from mav_replan_ros.core.scp.problem import PhaseSetup


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_case_orbit_type_and_verification(cfg, case_plans, k):
    plan = case_plans[k]
    assert plan.converged, plan.message
    assert plan.verified, plan.verification.reason
    assert plan.orbit_type == cfg.cases[k].expected_orbit_type
    # physical bounds: the final mass never goes below stage-2 dry + payload (eq. 13)
    assert plan.final_mass >= cfg.vehicle.final_mass_floor - 1e-6
    assert plan.verification.final[6] >= cfg.vehicle.final_mass_floor - 1e-6
    # relaxation |u| <= 1 is exact on both burns (the P2 rescue of a C plan: 1.6e-4 measured on case 3)
    assert plan.extra["max_thrust_direction_norm_error"] < (1e-4 if "circularise" not in plan.extra else 1e-3)
    if plan.orbit_type == "C":  # C is decided on a circular orbit above the safe altitude
        o = plan.verification.orbit
        assert (
            o.eccentricity <= cfg.mission.classification.eccentricity_tol
            and o.perigee_altitude >= cfg.mission.safe_altitude
        )
    ascent, coast, orbit = plan.phases
    assert ascent.t0 == pytest.approx(cfg.cases[k].t_fail)
    assert ascent.tf <= coast.tf <= orbit.tf


@pytest.mark.parametrize("k", [2, 3, 4])
def test_degraded_cases_burn_stage2_to_depletion(cfg, case_plans, k):
    assert case_plans[k].final_mass == pytest.approx(cfg.vehicle.final_mass_floor, abs=1e-3)


def test_type_a_keeps_propellant_and_reaches_the_target(cfg, case_plans):
    plan = case_plans[1]
    assert plan.final_mass > cfg.vehicle.final_mass_floor + 0.01
    o = plan.verification.orbit
    assert abs(o.delta_h) < 100.0 and o.eccentricity < 1e-4
    assert abs(math.degrees(o.delta_i)) < 1e-3 and abs(math.degrees(o.delta_raan)) < 1e-3


def test_type_b_reaches_target_altitude_but_not_plane(case_plans):
    o = case_plans[2].verification.orbit
    assert abs(o.delta_h) < 100.0 and o.eccentricity < 1e-4
    assert max(abs(math.degrees(o.delta_i)), abs(math.degrees(o.delta_raan))) > 0.1


def test_type_c_between_safe_and_target_altitude(cfg, case_plans):
    o = case_plans[3].verification.orbit
    assert cfg.mission.safe_altitude <= o.altitude < cfg.mission.target.radius - cfg.mars.radius - 1e3


def test_type_d_is_below_safe_altitude(cfg, case_plans):
    assert case_plans[4].verification.orbit.altitude < cfg.mission.safe_altitude


def test_redecision_order_follows_fault_severity(case_plans):
    """More severe faults reach lower orbits: the altitude ordering of C and D cases."""
    assert case_plans[3].verification.orbit.altitude > case_plans[4].verification.orbit.altitude


def test_terminal_sensitivities_match_finite_differences(cfg, solver):
    """d phi / d(u1, u3, t2f, t3f) through all three phases (exact chain rule) vs central differences."""
    ps = PhaseSetup.build(cfg, case_fault(cfg, 2))
    g = cold_guess(ps, solver.ops)
    tr = solver.propagate(ps, g.u1, g.u3, g.t2, g.t3)
    D = solver.terminal_jacobian(ps, tr)
    n1 = len(solver.ops.tau)

    def phi(u1=g.u1, u3=g.u3, t2=g.t2, t3=g.t3):
        return solver.propagate(ps, u1, u3, t2, t3).phi

    eps = 1e-6
    for j, b in [(0, 0), (n1 // 2, 2), (n1 - 1, 1)]:
        d = np.zeros_like(g.u1)
        d[j, b] = eps
        np.testing.assert_allclose(
            D[:, 3 * j + b], (phi(u1=g.u1 + d) - phi(u1=g.u1 - d)) / (2 * eps), rtol=1e-4, atol=1e-9
        )
        np.testing.assert_allclose(
            D[:, 3 * n1 + 3 * j + b], (phi(u3=g.u3 + d) - phi(u3=g.u3 - d)) / (2 * eps), rtol=1e-4, atol=1e-9
        )
    np.testing.assert_allclose(
        D[:, 6 * n1], (phi(t2=g.t2 + eps) - phi(t2=g.t2 - eps)) / (2 * eps), rtol=1e-4, atol=1e-9
    )
    np.testing.assert_allclose(
        D[:, 6 * n1 + 1], (phi(t3=g.t3 + eps) - phi(t3=g.t3 - eps)) / (2 * eps), rtol=1e-4, atol=1e-9
    )
