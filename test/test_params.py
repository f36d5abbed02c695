"""Configuration: SI conversion and clear errors for bad files."""

import shutil
from pathlib import Path

import pytest

from mav_replan_ros.core.config.params import default_config_dir, load_config, load_dispersion_settings
from mav_replan_ros.core.errors import InputError


def test_si_units(cfg):
    assert cfg.mars.mu == pytest.approx(42828.37e9)
    assert cfg.mars.radius == pytest.approx(3396.19e3)
    assert cfg.mission.target.radius == pytest.approx(3696.19e3)
    assert cfg.vehicle.liftoff_mass == pytest.approx(350.0)
    assert cfg.vehicle.stage1_burnout_mass == pytest.approx(154.0)
    assert cfg.vehicle.final_mass_floor == pytest.approx(75.4)
    assert cfg.solver.trust.t0 == pytest.approx(6.0)
    assert cfg.solver.weights == (1e7, 1e7, 1e7, 6e5, 6e5)
    assert cfg.mission.launch_r == pytest.approx([-303.103e3, -3374.249e3, 238.074e3])
    assert cfg.solver.pitch == pytest.approx(20.0 * 3.141592653589793 / 180.0)


def test_types_are_kept(cfg):
    assert type(cfg.solver.nodes) is int and type(cfg.solver.picard_max_iter) is int
    assert cfg.solver.iterative_refinement is False and cfg.solver.early_exit is True
    assert cfg.solver.linearisation == "exact"
    assert sorted(cfg.cases) == [1, 2, 3, 4] and cfg.cases[2].number == 2
    assert [cfg.cases[k].expected_orbit_type for k in (1, 2, 3, 4)] == ["A", "B", "C", "D"]


def test_detector_defaults_come_from_config(cfg):
    assert (cfg.detector.threshold, cfg.detector.persistence, cfg.detector.min_time_s) == (0.9, 4, 0.5)
    assert cfg.detector.redeclare_delta == 0.03
    # the ROS-free closed loop's detector is the configured one, as the node's is
    from mav_replan_ros.core.flight.closed_loop import Scenario
    from mav_replan_ros.core.flight.detection import FaultDetector

    assert FaultDetector(cfg, Scenario().detector).settings == cfg.detector


def test_reached_eta_floor_and_dispersion_settings_in_si(cfg):
    r = cfg.mission.reached
    assert (r.altitude_tol, r.eccentricity_tol, r.perigee_min) == (1000.0, 1e-3, 250e3)
    assert r.plane_tol == pytest.approx(0.05 * 3.141592653589793 / 180.0)
    assert cfg.solver.eta_floor == 0.02
    d = cfg.dispersions
    assert d.density_wavelengths == (10e3, 30e3) and d.truncation == 3.0
    assert (d.stage1.thrust_sigma, d.stage2.isp_sigma) == (0.01, 0.005)
    assert (d.imu_noise, d.nav_position_sigma, d.nav_velocity_sigma, d.nav_mass_sigma) == (0.02, 100.0, 0.1, 0.2)


def test_a_dispersion_file_is_validated_like_the_configured_one(tmp_path):
    d = _copy(tmp_path)
    assert load_dispersion_settings(d / "dispersions.yaml") == load_config(d).dispersions
    with pytest.raises(InputError, match="dispersion file not found"):
        load_dispersion_settings(tmp_path / "none.yaml")


def _copy(tmp_path):
    d = tmp_path / "cfg"
    shutil.copytree(default_config_dir(), d)
    return d


@pytest.mark.parametrize(
    "file, old, new, message",
    [
        (
            "solver.yaml",
            "penalty_weights: [1.0e+7, 1.0e+7, 1.0e+7, 6.0e+5, 6.0e+5]",
            "penalty_weights: [1, 2]",
            "penalty_weights",
        ),
        ("solver.yaml", "linearisation: exact", "linearisation: sloppy", "linearisation"),
        ("mars.yaml", "radius_km: 3396.19", "radius_km: -1", "radius_km"),
        ("vehicle.yaml", "isp_s: 293.0", "isp_s: fast", "isp_s"),
    ],
)
def test_bad_values_are_reported(tmp_path, file, old, new, message):
    d = _copy(tmp_path)
    p = Path(d) / file
    text = p.read_text()
    assert old in text
    p.write_text(text.replace(old, new))
    with pytest.raises(InputError, match=message):
        load_config(d)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_config(tmp_path)
