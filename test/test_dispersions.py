"""The truth model: dispersion draws, fault profiles, and the simulator flying them."""

import dataclasses
import json
import math
import shutil

import numpy as np
import pytest

from mav_replan_ros.core.config.params import default_config_dir
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.core.flight.dispersions import (
    DensityPerturbation,
    Dispersion,
    dispersion_at,
    dispersion_from_dict,
    dispersion_settings,
    draw_dispersion,
    nav_error,
    told_config,
)
from mav_replan_ros.core.flight.faults import FaultProfile, random_fault
from mav_replan_ros.core.flight.simulation import CUTOFF_TOL, ActivePlan, VehicleSim
from mav_replan_ros.core.model.propulsion import mass_flow
from mav_replan_ros.core.planning.nominal_file import load_nominal_phases, stage1_burnout_time


def _fly(sim: VehicleSim, until: float, dt: float) -> VehicleSim:
    while sim.t < until - 1e-9 and sim.phase not in ("done", "impact"):
        sim.step(min(dt, until - sim.t))
    return sim


def _trace(sim: VehicleSim, until: float, dt: float) -> np.ndarray:
    rows = []
    while sim.t < until - 1e-9:
        sim.step(dt)
        rows.append(np.concatenate([[sim.t, sim.m, sim.thrust], sim.r, sim.v, sim.specific_force()]))
    return np.array(rows)


def _zero_sigmas(cfg):
    s = cfg.dispersions
    names = (
        "density_scale_sigma",
        "density_sigma_surface",
        "density_sigma_top",
        "liftoff_mass_sigma",
        "prop1_load_sigma",
        "prop2_load_sigma",
        "imu_noise",
        "imu_bias_sigma",
        "nav_position_sigma",
        "nav_velocity_sigma",
        "nav_mass_sigma",
    )
    stage = dataclasses.replace(s.stage1, thrust_sigma=0.0, isp_sigma=0.0)
    return dataclasses.replace(s, **dict.fromkeys(names, 0.0), stage1=stage, stage2=stage)


# -- draws


def test_draws_are_reproducible_from_a_seed(cfg):
    a = draw_dispersion(cfg, np.random.default_rng(7))
    assert a == draw_dispersion(cfg, np.random.default_rng(7))
    assert a != draw_dispersion(cfg, np.random.default_rng(8))
    json.dumps(a.as_dict())  # a record: plain numbers and lists
    assert set(a.as_dict()) == {f.name for f in dataclasses.fields(Dispersion)}


def test_a_record_gives_back_its_dispersion(cfg):
    a = draw_dispersion(cfg, np.random.default_rng(7))
    assert dispersion_from_dict(json.loads(json.dumps(a.as_dict()))) == a


def test_the_told_config_is_the_vehicle_the_truth_model_flies(cfg):
    d = Dispersion(
        density_scale=1.2,
        thrust_scale=(0.98, 1.01),
        isp_scale=(1.004, 0.995),
        liftoff_mass_delta_kg=0.7,
        prop1_scale=0.998,
        prop2_scale=1.003,
    )
    told, sim = told_config(cfg, d), VehicleSim.at_launch(cfg, dispersion=d)
    assert told.vehicle.liftoff_mass == pytest.approx(sim.m, abs=1e-12)
    assert told.vehicle.stage1.propellant == pytest.approx(sim.prop1, abs=1e-12)
    assert told.vehicle.stage2.propellant == pytest.approx(sim.prop2, abs=1e-12)
    g0 = cfg.mars.g0
    for phase, stage in (("ascent", told.vehicle.stage1), ("orbit", told.vehicle.stage2)):
        sim.phase = phase  # what the simulator burns in that phase, at full thrust
        thrust, mdot, _ = sim.burn()
        assert (thrust, mdot) == pytest.approx((stage.thrust, mass_flow(stage.thrust, stage.isp, g0)), rel=1e-14)
    assert told.mars.rho0 == pytest.approx(1.2 * cfg.mars.rho0)
    assert told_config(cfg, d, density_factor=0.9).mars.rho0 == pytest.approx(0.9 * cfg.mars.rho0)
    same = told_config(cfg, Dispersion.none())
    assert (same.vehicle, same.mars.rho0) == (cfg.vehicle, cfg.mars.rho0)


def test_a_dispersion_at_given_sigmas_moves_only_those_draws(cfg):
    s = cfg.dispersions
    assert dispersion_at(cfg, {}) == Dispersion.none()
    d = dispersion_at(cfg, {"isp2": 1.0, "liftoff_mass": -2.0})
    assert d.isp_scale == (1.0, 1.0 + s.stage2.isp_sigma) and d.liftoff_mass_delta_kg == -2.0 * s.liftoff_mass_sigma
    assert dataclasses.replace(d, isp_scale=(1.0, 1.0), liftoff_mass_delta_kg=0.0) == Dispersion.none()
    with pytest.raises(ValueError, match="unknown draws"):
        dispersion_at(cfg, {"isp3": 1.0})


def test_draws_have_the_configured_spread_and_are_truncated(cfg):
    s = cfg.dispersions
    draws = [draw_dispersion(cfg, np.random.default_rng(k)) for k in range(400)]
    thrust1 = np.array([d.thrust_scale[0] for d in draws])
    assert np.std(thrust1) == pytest.approx(s.stage1.thrust_sigma, rel=0.15)
    assert np.all(np.abs(thrust1 - 1.0) <= s.truncation * s.stage1.thrust_sigma + 1e-15)
    ln_scale = np.log([d.density_scale for d in draws])
    assert np.std(ln_scale) == pytest.approx(s.density_scale_sigma, rel=0.15)
    # the perturbation's spread over flights grows from sigma_surface to sigma_top
    top = cfg.mars.atmosphere_top
    for h in (1234.0, top + 1234.0):
        sigma = s.density_sigma_surface + (s.density_sigma_top - s.density_sigma_surface) * min(h / top, 1.0)
        assert np.std([d.density(h) for d in draws]) == pytest.approx(sigma, rel=0.2)
    assert all(d.imu_noise_mps2 == s.imu_noise and d.nav_velocity_mps == s.nav_velocity_sigma for d in draws)


def test_none_is_the_planners_model(cfg):
    none = Dispersion.none()
    assert none.density_factor(0.0) == 1.0 and none.density_factor(50e3) == 1.0
    assert none.thrust(cfg, 1) == cfg.vehicle.stage1.thrust and none.isp(cfg, 2) == cfg.vehicle.stage2.isp
    dr, dv, dm = nav_error(none, np.random.default_rng(0))
    assert not dr.any() and not dv.any() and dm == 0.0
    f = np.array([1.0, 2.0, 3.0])
    assert np.array_equal(none.imu_measurement(f, np.random.default_rng(0)), f)


def test_none_and_zero_sigma_draws_fly_the_undispersed_flight_bit_for_bit(cfg):
    fault = FaultProfile.step(20.0, 0.4)
    ref = _trace(VehicleSim.at_launch(cfg, fault=fault), 40.0, 0.1)
    assert np.array_equal(_trace(VehicleSim.at_launch(cfg, dispersion=Dispersion.none(), fault=fault), 40.0, 0.1), ref)
    zero = draw_dispersion(cfg, np.random.default_rng(3), _zero_sigmas(cfg))
    assert np.array_equal(_trace(VehicleSim.at_launch(cfg, dispersion=zero, fault=fault), 40.0, 0.1), ref)
    # the injected step of the ROS simulator node flies the same as the profile
    injected = VehicleSim.at_launch(cfg)
    injected.inject_fault(0.4, 20.0)
    assert injected.pending_fault == (20.0, 0.4)
    assert np.array_equal(_trace(injected, 40.0, 0.1), ref)
    assert injected.pending_fault is None and injected.fault is not None and injected.eta == 0.4


def test_nav_error_is_reproducible_with_the_drawn_sigmas(cfg):
    d = draw_dispersion(cfg, np.random.default_rng(1))
    errs = [nav_error(d, np.random.default_rng(k)) for k in range(300)]
    a, b = nav_error(d, np.random.default_rng(5)), errs[5]
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
    assert np.std([e[0] for e in errs]) == pytest.approx(d.nav_position_m, rel=0.1)
    assert np.std([e[1] for e in errs]) == pytest.approx(d.nav_velocity_mps, rel=0.1)
    assert all(e[2] == d.nav_mass_kg for e in errs)  # the mass error is the flight's bias
    sigma = cfg.dispersions.nav_mass_sigma
    biases = [draw_dispersion(cfg, np.random.default_rng(k)).nav_mass_kg for k in range(300)]
    assert np.std(biases) == pytest.approx(sigma, rel=0.15)


def test_dispersion_choices(cfg, tmp_path):
    assert dispersion_settings(cfg, "default") == cfg.dispersions
    assert dispersion_settings(cfg, "none") is None
    f = tmp_path / "mine.yaml"
    shutil.copy(default_config_dir() / "dispersions.yaml", f)
    assert dispersion_settings(cfg, str(f)) == cfg.dispersions
    f.write_text(f.read_text().replace("truncate_sigma: 3.0", "truncate_sigma: -1"))
    with pytest.raises(InputError, match=r"mine.yaml: 'truncate_sigma' must be > 0"):
        dispersion_settings(cfg, str(f))
    with pytest.raises(InputError, match="dispersion file not found"):
        dispersion_settings(cfg, str(tmp_path / "absent.yaml"))


# -- the truth model flies them


def _drag(sim: VehicleSim) -> np.ndarray:
    return sim.specific_force() - sim.thrust / sim.m * sim.direction


def test_a_dispersed_density_changes_drag_by_the_drawn_factor(cfg):
    sim = _fly(VehicleSim.at_launch(cfg), 25.0, 0.1)
    base = _drag(sim)
    assert np.linalg.norm(base) > 0.1  # in the atmosphere, moving
    scaled = dataclasses.replace(sim, dispersion=Dispersion(density_scale=1.3))
    np.testing.assert_allclose(_drag(scaled), 1.3 * base, rtol=1e-9, atol=1e-12)
    wave = DensityPerturbation((10e3,), (0.8,), (0.3,), 0.1, 0.3, cfg.mars.atmosphere_top)
    h = sim.altitude
    expected = 0.9 * math.exp((0.1 + 0.2 * h / cfg.mars.atmosphere_top) * 0.8 * math.sin(2 * math.pi * h / 10e3 + 0.3))
    perturbed = dataclasses.replace(sim, dispersion=Dispersion(density_scale=0.9, density=wave))
    np.testing.assert_allclose(_drag(perturbed), expected * base, rtol=1e-9, atol=1e-12)
    # and with the drag scale of the ROS simulator node on top
    both = dataclasses.replace(sim, dispersion=Dispersion(density_scale=1.3), drag_scale=0.5)
    np.testing.assert_allclose(_drag(both), 0.65 * base, rtol=1e-9, atol=1e-12)


def test_dispersed_engines_and_masses_are_flown(cfg):
    s1, s2 = cfg.vehicle.stage1, cfg.vehicle.stage2
    d = Dispersion(
        thrust_scale=(1.02, 0.97),
        isp_scale=(0.99, 1.01),
        liftoff_mass_delta_kg=0.7,
        prop1_scale=1.01,
        prop2_scale=0.998,
    )
    sim = VehicleSim.at_launch(cfg, dispersion=d)
    assert sim.m == pytest.approx(
        cfg.vehicle.liftoff_mass + 0.7 + 0.01 * s1.propellant - 0.002 * s2.propellant, abs=1e-12
    )
    sim.step(0.1)
    assert sim.thrust == pytest.approx(1.02 * s1.thrust, rel=1e-15)
    mdot1 = mass_flow(1.02 * s1.thrust, 0.99 * s1.isp, cfg.mars.g0)
    while sim.phase == "ascent":
        sim.step(0.5)
    assert sim.t == pytest.approx(1.01 * s1.propellant / mdot1, abs=1e-9)  # burn-out lands on the propellant
    assert sim.t != pytest.approx(stage1_burnout_time(cfg), abs=0.1)
    while sim.phase == "coast":
        sim.step(5.0)
    assert sim.m == pytest.approx(
        s2.dry_mass + cfg.vehicle.payload + 0.998 * s2.propellant, abs=1e-9
    )  # stage 1 took the 0.7 kg; stage 2 carries its own load
    sim.step(0.1)
    assert sim.thrust == pytest.approx(0.97 * s2.thrust, rel=1e-15)


# -- fault profiles


def test_each_fault_profile_eta_at():
    step = FaultProfile.step(10.0, 0.3)
    assert [step.eta_at(t) for t in (9.99, 10.0, 50.0)] == [1.0, 0.3, 0.3] and step.corners == (10.0,)
    prog = FaultProfile("progressive", 1, 10.0, 0.4, duration_s=3.0)
    assert [prog.eta_at(t) for t in (9.0, 10.0, 11.5, 13.0, 20.0)] == pytest.approx([1.0, 1.0, 0.7, 0.4, 0.4])
    assert prog.corners == (10.0, 13.0)
    double = FaultProfile("double", 2, 500.0, 0.5, t_second_s=506.0, eta_second=0.2)
    assert [double.eta_at(t) for t in (499.0, 500.0, 505.9, 506.0, 600.0)] == [1.0, 0.5, 0.5, 0.2, 0.2]
    assert double.corners == (500.0, 506.0)
    assert double.as_dict() == {
        "profile": "double",
        "stage": 2,
        "t_fail_s": 500.0,
        "eta": 0.5,
        "duration_s": None,
        "t_second_s": 506.0,
        "eta_second": 0.2,
    }


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"kind": "ramp", "stage": 1, "t_fail_s": 1.0, "eta": 0.5}, "kind must be one of"),
        ({"kind": "step", "stage": 3, "t_fail_s": 1.0, "eta": 0.5}, "stage must be 1 or 2"),
        ({"kind": "step", "stage": 1, "t_fail_s": float("nan"), "eta": 0.5}, "t_fail_s must be"),
        ({"kind": "step", "stage": 1, "t_fail_s": 1.0, "eta": 1.5}, "eta must be in"),
        ({"kind": "progressive", "stage": 1, "t_fail_s": 1.0, "eta": 0.5}, "duration_s is given"),
        ({"kind": "progressive", "stage": 1, "t_fail_s": 1.0, "eta": 0.5, "duration_s": 0.0}, "duration_s must be > 0"),
        (
            {"kind": "double", "stage": 1, "t_fail_s": 5.0, "eta": 0.5, "t_second_s": 4.0, "eta_second": 0.2},
            "after t_fail_s",
        ),
        (
            {"kind": "step", "stage": 1, "t_fail_s": 1.0, "eta": 0.5, "t_second_s": 4.0, "eta_second": 0.2},
            "and only for one",
        ),
    ],
)
def test_bad_fault_profiles_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        FaultProfile(**kwargs)


def test_random_faults_are_reproducible_with_the_stated_mix(cfg):
    assert random_fault(cfg, np.random.default_rng(4)) == random_fault(cfg, np.random.default_rng(4))
    faults = [random_fault(cfg, np.random.default_rng(k)) for k in range(1500)]
    share = lambda pred: np.mean([pred(f) for f in faults])
    mix = cfg.dispersions.faults
    assert (mix.stage2_share, mix.kind_shares) == (0.15, (0.60, 0.25, 0.15))  # dispersions.yaml's faults
    assert share(lambda f: f.stage == 2) == pytest.approx(mix.stage2_share, abs=0.03)
    assert share(lambda f: f.kind == "progressive") == pytest.approx(mix.progressive_share, abs=0.035)
    assert share(lambda f: f.kind == "double") == pytest.approx(mix.double_share, abs=0.03)
    burn = next(p for p in load_nominal_phases(cfg.mars.g0) if p.name == "orbit")
    for f in faults:
        lo, hi = (0.0, stage1_burnout_time(cfg)) if f.stage == 1 else (burn.t0, burn.tf)
        assert lo <= f.t_fail_s <= hi and mix.eta_range[0] <= f.eta <= mix.eta_range[1]
        if f.kind == "double":
            assert f.eta_second < f.eta and f.t_second_s > f.t_fail_s


def test_a_progressive_decay_burns_its_exact_impulse(cfg):
    s1 = cfg.vehicle.stage1
    sim = _fly(VehicleSim.at_launch(cfg, fault=FaultProfile("progressive", 1, 10.0, 0.4, duration_s=3.0)), 10.0, 0.07)
    p0 = sim.prop1
    _fly(sim, 13.0, 0.07)
    rated = mass_flow(s1.thrust, s1.isp, cfg.mars.g0)
    assert p0 - sim.prop1 == pytest.approx(rated * 0.5 * (1.0 + 0.4) * 3.0, rel=1e-12)
    assert sim.eta == pytest.approx(0.4) and sim.thrust == pytest.approx(0.4 * s1.thrust)


def test_a_stage2_fault_acts_in_the_orbit_burn_only(cfg):
    burn = next(p for p in load_nominal_phases(cfg.mars.g0) if p.name == "orbit")
    t_fail = burn.t0 + 50.0
    sim = _fly(VehicleSim.at_launch(cfg, fault=FaultProfile.step(t_fail, 0.5, stage=2)), 30.0, 0.5)
    assert sim.eta == 1.0 and sim.thrust == pytest.approx(cfg.vehicle.stage1.thrust)
    _fly(sim, t_fail + 1.0, 2.0)
    assert sim.phase == "orbit" and sim.eta2 == 0.5
    assert sim.thrust == pytest.approx(0.5 * cfg.vehicle.stage2.thrust)


def test_an_injection_after_burnout_changes_nothing(cfg):
    sim = _fly(VehicleSim.at_launch(cfg), 70.0, 0.5)
    sim.inject_fault(0.3)
    sim.step(0.5)
    assert sim.fault is None and sim.pending_fault is None


# -- cut-off on energy


def _nominal_energy(cfg) -> tuple[float, float]:
    sim = _fly(VehicleSim.at_launch(cfg), 2000.0, 0.5)
    return sim.energy, sim.t


def test_the_orbit_burn_ends_on_the_cutoff_energy(cfg):
    e_end, t_end = _nominal_energy(cfg)
    nominal = load_nominal_phases(cfg.mars.g0)
    tf = next(p for p in nominal if p.name == "orbit").tf
    assert t_end == pytest.approx(tf)  # without a cut-off energy: the plan's clock
    # reached before the plan's end: the burn stops there
    early = _fly(VehicleSim.at_launch(cfg, ActivePlan(0, nominal, cutoff_energy=e_end - 2000.0)), 2000.0, 0.5)
    assert early.phase == "done" and early.t < tf - 0.01
    assert abs(early.energy - (e_end - 2000.0)) <= CUTOFF_TOL
    # past the plan's end: the last direction is held until the energy is reached
    late = _fly(VehicleSim.at_launch(cfg, ActivePlan(0, nominal, cutoff_energy=e_end + 2000.0)), 2000.0, 0.5)
    assert late.phase == "done" and late.t > tf and late.prop2 > 0.0
    assert abs(late.energy - (e_end + 2000.0)) <= CUTOFF_TOL
    # out of reach: the propellant ends the burn
    dry = _fly(VehicleSim.at_launch(cfg, ActivePlan(0, nominal, cutoff_energy=e_end + 1e6)), 2000.0, 0.5)
    assert dry.phase == "done" and dry.prop2 == pytest.approx(0.0, abs=1e-9)
    assert dry.energy < e_end + 1e6
