"""Faults drawn on the nominal ascent (t_fail in [0, burn-out], eta in [0.15, 0.5]) converge and verify."""

import numpy as np
import pytest

from mav_replan_ros.core.model.propulsion import stage1_mass_flow
from mav_replan_ros.core.planning.inputs import fault_from_nominal
from mav_replan_ros.core.planning.nominal_file import stage1_burnout_time
from mav_replan_ros.core.planning.replan import replan

_rng = np.random.default_rng(2024)
_FAULTS = [(float(_rng.uniform(0, 62.5)), float(_rng.uniform(0.15, 0.5))) for _ in range(4)]


@pytest.mark.parametrize("t_fail,eta", _FAULTS)
def test_random_fault_converges_and_verifies(cfg, solver, t_fail, eta):
    assert t_fail < stage1_burnout_time(cfg)
    fault = fault_from_nominal(cfg, t_fail, eta)
    assert fault.m == pytest.approx(cfg.vehicle.liftoff_mass - t_fail * stage1_mass_flow(cfg, 1.0), rel=1e-9)
    plan = replan(cfg, fault, solver=solver)
    assert plan.converged, plan.message
    assert plan.verified, plan.verification.reason
    assert plan.final_mass >= cfg.vehicle.final_mass_floor - 1e-6
    if plan.orbit_type != "A":
        assert plan.final_mass == pytest.approx(cfg.vehicle.final_mass_floor, abs=1e-3)


def test_nominal_ascent_reaches_target_orbit(cfg, solver):
    """The cached nominal plan, flown from the launch pad, is on the target orbit."""
    from mav_replan_ros.core.model.dynamics import Model
    from mav_replan_ros.core.model.orbit import classify, orbit_state
    from mav_replan_ros.core.planning.nominal_file import launch_state, load_nominal_phases
    from mav_replan_ros.core.planning.reintegration import flight_bounds, fly

    x0 = launch_state(cfg)
    xf = fly(
        Model.from_mars(cfg.mars),
        np.concatenate([x0.r, x0.v, [x0.m]]),
        load_nominal_phases(cfg.mars.g0),
        **flight_bounds(cfg),
    )[-1]
    assert classify(cfg, orbit_state(cfg, xf[:3], xf[3:6])) == "A"
    assert xf[6] >= cfg.vehicle.final_mass_floor
