"""A fault estimate of no thrust (eta 0, or below the floor) is a type-D answer at once: never a
division by the zero flow, never a hang (the eta-0 and eta-1e-9 fault events)."""

import math

import pytest
from conftest import case_fault

from mav_replan_ros.core.flight.prediction import ascent_time_left, predict_state
from mav_replan_ros.core.planning.nominal_file import load_nominal_phases
from mav_replan_ros.core.planning.replan import replan


@pytest.mark.parametrize("eta", [0.0, 1e-9, 0.019])
def test_no_thrust_fault_is_d_at_once(cfg, eta):
    f = case_fault(cfg, 2)
    assert ascent_time_left(cfg, f.m, eta, 0.5) == (
        math.inf if eta == 0.0 else pytest.approx(ascent_time_left(cfg, f.m, 1.0, 0.5) / eta)
    )
    fs = predict_state(cfg, f.t, f.r, f.v, f.m, eta, f.t, load_nominal_phases(cfg.mars.g0)[0], 2.0)
    p = replan(cfg, fs)
    assert p.orbit_type == "D" and p.status == "no_thrust" and p.phases == [] and p.iterations == 0
    assert "below the floor" in p.message


def test_just_above_the_floor_is_attempted_and_ends_declared(cfg):
    """eta 0.05: a 2 700 s ascent the MCPI cannot propagate; a D with its status, not no_thrust."""
    f = case_fault(cfg, 2)
    fs = predict_state(cfg, f.t, f.r, f.v, f.m, 0.05, f.t, load_nominal_phases(cfg.mars.g0)[0], 0.0)
    p = replan(cfg, fs)
    assert p.status == "propagation_failed" and p.orbit_type == "D" and not p.verified
