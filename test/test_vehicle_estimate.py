"""The in-flight stage-2 estimate (core/flight/vehicle_estimate.py) on the truth simulator's IMU:
it converges on a dispersed engine, its reserve shrinks as the burn proceeds, and a weak vehicle
flown by the closed loop reaches the orbit it decides."""

import itertools

import numpy as np
import pytest

from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import Dispersion
from mav_replan_ros.core.flight.simulation import ActivePlan, VehicleSim
from mav_replan_ros.core.flight.vehicle_estimate import LineFit, VehicleEstimator
from mav_replan_ros.core.model.orbit import reached
from mav_replan_ros.core.planning.nominal import load_nominal_phases

ISP2, THRUST2, NAV_MASS_KG = 0.99, 1.015, 0.17  # a weak engine's Isp, a strong one's thrust, a high navigation mass
WEAK = Dispersion(thrust_scale=(1.0, THRUST2), isp_scale=(1.0, ISP2), imu_noise_mps2=0.02, nav_mass_kg=NAV_MASS_KG)


def test_the_line_fit_recovers_a_line_and_its_scatter():
    rng = np.random.default_rng(0)
    fit = LineFit(10.0)
    ts = np.linspace(10.0, 40.0, 301)
    for t, e in zip(ts, rng.normal(0.0, 1e-3, ts.size)):
        fit.add(t, 2.0 - 0.01 * (t - 10.0) + e, 1.0)
    c0, c1, _, v1 = fit.solve()
    assert c0 == pytest.approx(2.0, abs=5e-4) and c1 == pytest.approx(-0.01, abs=5e-5)
    assert np.sqrt(v1) == pytest.approx(1e-3 / (ts.std() * np.sqrt(ts.size)), rel=0.2)  # sigma / (spread sqrt n)
    assert LineFit(0.0).solve() is None


@pytest.fixture(scope="module")
def orbit_burn(cfg):
    """The weak vehicle flown on the nominal plan through its 190 s orbit burn: the estimator fed at
    50 Hz with the navigation mass NAV_MASS_KG high; every 5 s of the burn (time into it, the true
    mass, the knowledge, the Isp's posterior sigma)."""
    sim = VehicleSim.at_launch(cfg, ActivePlan(0, load_nominal_phases(cfg.mars.g0)), dispersion=WEAK)
    est, rng = VehicleEstimator(cfg), np.random.default_rng(1)
    prior = est.knowledge(0.0, sim.m, "ascent", 1.0)
    seen, ignition = [], None
    while sim.phase not in ("done", "impact"):
        sim.step(1.0 if sim.phase == "coast" else 0.02)
        f = WEAK.imu_measurement(sim.specific_force(), rng)
        est.update(sim.t, f, sim.r, sim.v, sim.m + NAV_MASS_KG, sim.phase)
        if sim.phase == "orbit":
            ignition = sim.t if ignition is None else ignition
            if sim.t - ignition >= 5.0 * (len(seen) + 1):
                seen.append(
                    (sim.t - ignition, sim.m, est.knowledge(sim.t, sim.m + NAV_MASS_KG, "orbit", 1.0), est.isp()[1])
                )
    return prior, seen


def test_the_estimate_converges_on_a_dispersed_engine(cfg, orbit_burn):
    """The Isp within 3 posterior sigma throughout, and within 0.25 % of the truth from 50 s into
    the burn on (the prior's sigma is 0.5 %, the engine 1 % low); the thrust, from 10 s on, the one
    that gives the navigation mass the vehicle's true acceleration, within 0.1 %."""
    prior, seen = orbit_burn
    assert prior.isp_scale == 1.0 and prior.thrust_scale == 1.0 and seen[-1][0] > 180.0
    for dt, m, k, sd in seen:
        assert abs(k.isp_scale - ISP2) <= 3.0 * sd, dt
        assert dt < 50.0 or abs(k.isp_scale - ISP2) <= 2.5e-3, dt
        assert dt < 10.0 or k.thrust_scale == pytest.approx(THRUST2 * (m + NAV_MASS_KG) / m, rel=1e-3), dt
    assert seen[0][2].thrust_scale == 1.0  # 5 s in: 3 s of samples, short of min_span_s, nothing used yet


def test_the_reserve_shrinks_as_the_fit_learns_the_isp(cfg, orbit_burn):
    """Below the prior's reserve all through the burn, a third lower 60 s in; near the end it
    grows back towards reserve_sigma x the navigation mass's sigma, which no fit removes."""
    prior, seen = orbit_burn
    reserves = [k.reserve_kg for _, _, k, _ in seen]
    assert prior.reserve_kg < 0.5  # already below the fixed 0.5 kg: one sigma of the prior's spread
    assert all(r <= prior.reserve_kg + 1e-9 for r in reserves)
    assert all(b < a for a, b in itertools.pairwise(reserves[:12])), reserves  # the first 60 s
    assert reserves[11] < 0.7 * prior.reserve_kg
    k, sigma = cfg.guidance.estimate.reserve_sigma, cfg.dispersions.nav_mass_sigma
    assert k * sigma * cfg.vehicle.final_mass_floor / (seen[-1][1] + NAV_MASS_KG) <= reserves[-1] <= 1.05 * k * sigma


def test_a_declaration_restarts_the_line_with_the_fitted_isp_as_prior(cfg, orbit_burn):
    est = VehicleEstimator(cfg)
    est.prior = (ISP2, 2e-4)
    est.on_declaration(600.0)
    assert est.fit is None and est.fit_from == 600.0 + cfg.guidance.estimate.settle_s
    assert est.isp() == (ISP2, 2e-4)


@pytest.mark.parametrize("isp2, decided", [(0.99, "A"), (0.97, "B")])
def test_a_weak_vehicle_reaches_the_orbit_it_decides(cfg, isp2, decided):
    """No fault, the navigation mass 0.17 kg high, stage-2 Isp 1 % low: A is in reach and kept;
    3 % low: a guidance that plans with vehicle.yaml's engine stays A and runs dry (e 0.004); the
    estimate moves the decision to B in the orbit burn (565 s), and B is reached above the floor."""
    disp = Dispersion(isp_scale=(1.0, isp2), imu_noise_mps2=0.02, nav_mass_kg=NAV_MASS_KG)
    res = run_scenario(cfg, Scenario(dispersion=disp, seed=3, imu_rate_hz=10.0))
    types = [d["orbit_type"] for d in res.decisions]
    assert types[-1] == decided and (decided == "A" or types == ["A", decided]), res.decisions
    assert res.final_mass >= cfg.vehicle.final_mass_floor - 1e-3
    assert reached(cfg, decided, res.achieved), (decided, res.achieved)
