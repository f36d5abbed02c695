"""Terminal constraints (eq. 8-12), orbit elements and the orbit-type decision."""

import math
from dataclasses import replace

import numpy as np
import pytest

from mav_replan_ros.core.model.orbit import classify, classify_with_reason, orbit_state, reached, terminal_constraints


def _target_point(cfg, alt_offset=0.0, di=0.0):
    t = cfg.mission.target
    inc = t.inclination + di
    n = np.array([math.sin(t.raan) * math.sin(inc), -math.cos(t.raan) * math.sin(inc), math.cos(inc)])
    r = np.cross(n, [1.0, 0.0, 0.0])
    a = t.radius + alt_offset
    r = r / np.linalg.norm(r) * a
    v = np.cross(n, r) / a * math.sqrt(cfg.mars.mu / a)
    return r, v


def test_constraints_vanish_on_target_orbit(cfg):
    r, v = _target_point(cfg)
    t = cfg.mission.target
    phi, _ = terminal_constraints(r, v, t.radius, math.sqrt(cfg.mars.mu / t.radius), t.normal)
    np.testing.assert_allclose(phi, 0.0, atol=1e-12)


def test_constraint_jacobian_matches_finite_differences(cfg, rng):
    r = rng.standard_normal(3) * 3.7e6
    v = rng.standard_normal(3) * 3e3
    t = cfg.mission.target
    args = (t.radius, math.sqrt(cfg.mars.mu / t.radius), t.normal)
    _, J = terminal_constraints(r, v, *args)
    x = np.concatenate([r, v])
    fd = np.zeros((5, 6))
    for k in range(6):
        h = 1e-3 * max(1.0, abs(x[k]))
        xp, xm = x.copy(), x.copy()
        xp[k] += h
        xm[k] -= h
        fd[:, k] = (terminal_constraints(xp[:3], xp[3:], *args)[0] - terminal_constraints(xm[:3], xm[3:], *args)[0]) / (
            2 * h
        )
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-14)


def test_elements_of_target_orbit(cfg):
    r, v = _target_point(cfg)
    o = orbit_state(cfg, r, v)
    assert o.altitude == pytest.approx(300e3)
    assert o.eccentricity < 1e-12
    assert math.degrees(o.inclination) == pytest.approx(29.5)
    assert math.degrees(o.raan) == pytest.approx(253.2)


def test_classification(cfg):
    assert classify(cfg, orbit_state(cfg, *_target_point(cfg))) == "A"
    assert classify(cfg, orbit_state(cfg, *_target_point(cfg, di=math.radians(0.5)))) == "B"
    assert classify(cfg, orbit_state(cfg, *_target_point(cfg, alt_offset=-20e3))) == "C"
    assert classify(cfg, orbit_state(cfg, *_target_point(cfg, alt_offset=-60e3))) == "D"
    assert classify(cfg, orbit_state(cfg, *_target_point(cfg)), feasible=False) == "D"


def test_classification_thresholds_come_from_config(cfg):
    o = orbit_state(cfg, *_target_point(cfg, alt_offset=-0.3e3))
    assert classify(cfg, o) == "A"
    tight = replace(
        cfg, mission=replace(cfg.mission, classification=replace(cfg.mission.classification, altitude_tol=0.1e3))
    )
    assert classify(tight, o) == "C"


def _decide(cfg, r, v, **kw):
    return classify_with_reason(cfg, orbit_state(cfg, r, v), **kw)


def test_decision_on_an_orbit_a_b_and_c(cfg):
    assert _decide(cfg, *_target_point(cfg))[0] == "A"
    kind, why = _decide(cfg, *_target_point(cfg, di=math.radians(0.5)))
    assert kind == "B" and "plane off" in why
    kind, why = _decide(cfg, *_target_point(cfg, alt_offset=-20e3))
    assert kind == "C" and "circular at 280.0 km" in why


def test_escape_state_is_d_with_its_reason(cfg):
    r, v = _target_point(cfg)
    o = orbit_state(cfg, r, 10.0 * v)  # the review's escape state: v x 10
    assert o.eccentricity > 1.0
    kind, why = classify_with_reason(cfg, o)
    assert kind == "D" and why.startswith("escape trajectory")
    assert not reached(cfg, "C", o)


def test_suborbital_state_is_d_with_its_reason(cfg):
    # at 400 km and moving horizontally at 60 % of the circular speed: apoapsis here, periapsis
    # far below the surface (the terminal altitude alone said C)
    r, v = _target_point(cfg, alt_offset=100e3)
    o = orbit_state(cfg, r, 0.6 * v)
    assert o.altitude > cfg.mission.safe_altitude and o.perigee_altitude < 0.0
    kind, why = classify_with_reason(cfg, o)
    assert kind == "D" and why.startswith("suborbital")
    assert not reached(cfg, "C", o)


def test_eccentric_or_low_perigee_orbit_is_d(cfg):
    r, v = _target_point(cfg, alt_offset=-17e3)  # case 3's SJTR orbit: 283 km, e = 0.0046
    o = orbit_state(cfg, r, 0.9977 * v)
    assert 0.004 < o.eccentricity < 0.005
    kind, why = classify_with_reason(cfg, o)
    assert kind == "D" and why.startswith("not circular")
    r, v = _target_point(cfg, alt_offset=-51e3)  # circular at 249 km
    kind, why = _decide(cfg, r, v)
    assert kind == "D" and "below the safe altitude" in why
    assert _decide(cfg, *_target_point(cfg), feasible=False) == ("D", "no feasible plan")
    assert classify_with_reason(cfg, None)[0] == "D"


def test_reached_by_orbit_type(cfg):
    tol = cfg.mission.reached
    on_target = orbit_state(cfg, *_target_point(cfg, alt_offset=0.9 * tol.altitude_tol))
    assert reached(cfg, "A", on_target) and reached(cfg, "B", on_target)
    off_plane = orbit_state(cfg, *_target_point(cfg, di=2.0 * tol.plane_tol))
    assert not reached(cfg, "A", off_plane) and reached(cfg, "B", off_plane)
    low = orbit_state(cfg, *_target_point(cfg, alt_offset=-2.0 * tol.altitude_tol))
    assert not reached(cfg, "B", low) and reached(cfg, "C", low)
    r, v = _target_point(cfg, alt_offset=-40e3)
    eccentric = orbit_state(cfg, r, 0.99 * v)
    assert eccentric.eccentricity > tol.eccentricity_tol and not reached(cfg, "C", eccentric)
    below = orbit_state(
        cfg, *_target_point(cfg, alt_offset=tol.perigee_min - cfg.mission.target.radius + cfg.mars.radius - 1e3)
    )
    assert not reached(cfg, "C", below)
    assert not reached(cfg, "D", on_target) and not reached(cfg, "A", None)
