"""The in-flight stage-2 estimate (core/flight/vehicle_estimate.py) on the truth simulator's IMU:
it converges on a dispersed engine, it takes most of the navigation mass's bias out, its reserve
shrinks as the burn proceeds, and a weak vehicle flown by the closed loop reaches the orbit it
decides."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.dispersions import Dispersion
from mav_replan_ros.core.flight.simulation import ActivePlan, VehicleSim
from mav_replan_ros.core.flight.vehicle_estimate import DeltaV, LineFit, VehicleEstimator
from mav_replan_ros.core.model.orbit import reached
from mav_replan_ros.core.model.propulsion import stage1_mass_flow
from mav_replan_ros.core.planning.nominal_file import load_nominal_phases

ISP2, THRUST2, NAV_MASS_KG = 0.99, 1.015, 0.4  # a weak engine's Isp, a strong one's thrust, a navigation mass 2σ high
PROP2 = 0.999  # the stage-2 propellant load 0.05 kg light
WEAK = Dispersion(
    thrust_scale=(1.0, THRUST2), isp_scale=(1.0, ISP2), prop2_scale=PROP2, imu_noise_mps2=0.02, nav_mass_kg=NAV_MASS_KG
)


def test_the_delta_v_integrates_thrusting_samples_only():
    dv = DeltaV()
    dv.add(9.9, None)  # the coast's last sample
    for t in np.arange(10.0, 20.0 + 1e-9, 0.1):
        dv.add(float(t), 2.0)
    assert dv.t_ignition == pytest.approx(9.95)  # halfway back to the coast's sample
    assert dv.at(20.0, 1.0) == pytest.approx(2.0 * 10.05)
    assert dv.at(20.5, 1.0) == pytest.approx(2.0 * 10.55)  # the last acceleration held
    assert dv.at(21.1, 1.0) is None  # no sample for longer than the stale limit: not used
    assert DeltaV().at(5.0, 1.0) is None


def test_the_chain_gives_way_to_the_navigation_mass_when_silent_or_far_off(cfg):
    """10 s of a steady burn from vehicle.yaml's loaded mass: a navigation mass 0.3 kg off the
    chain's is weighed with it, one 3 kg off (no engine dispersion explains it) or a replan 2 s
    after the IMU's last sample plans from the navigation mass alone."""
    est, m_ign = VehicleEstimator(cfg), cfg.vehicle.upper_mass
    r, v = np.array([cfg.mars.radius + 200e3, 0.0, 0.0]), np.array([0.0, 3400.0, 0.0])
    est.update(99.9, np.zeros(3), r, v, m_ign, "coast")
    for t in np.arange(100.0, 110.0 + 1e-9, 0.1):
        est.update(float(t), np.array([0.0, cfg.vehicle.stage2.thrust / m_ign, 0.0]), r, v, m_ign, "orbit")
    chain = est.mass(110.0, 0.0, "orbit")  # far off: the navigation mass alone, so 0
    assert chain.m == 0.0 and chain.nav_weight == 1.0
    weighed = est.mass(110.0, 123.8 + 0.3, "orbit")
    assert 0.05 < weighed.nav_weight < 0.5 and 123.8 < weighed.m < 123.8 + 0.3 * weighed.nav_weight + 0.05
    assert weighed.sigma < cfg.dispersions.nav_mass_sigma
    assert est.mass(110.0, 123.8 + 3.0, "orbit").m == 123.8 + 3.0
    assert est.mass(112.0, 123.8 + 0.3, "orbit").nav_weight == 1.0


def test_the_stage1_burn_plans_its_propellant_from_the_flow_since_lift_off(cfg):
    """Stage 1's structure 1.2 kg heavy (the lift-off error, dead mass), its propellant load 0.2 kg
    heavy and the navigation mass's bias 0.1 kg: from the navigation mass alone the propellant
    stage 1 still holds (its burn time) is 1.3 kg off; weighed with the flow integrated since the
    pad, 0.31 kg. A flight joined after lift-off has no pad sample: the navigation mass alone."""
    est, veh = VehicleEstimator(cfg), cfg.vehicle
    r, v = np.array([cfg.mars.radius, 0.0, 0.0]), np.zeros(3)
    structure, load, bias, burnt = 1.2, 0.2, 0.1, 80.0
    m_true = veh.liftoff_mass + structure + load - burnt  # 30 s in
    first = veh.liftoff_mass + structure + load - 0.1 * stage1_mass_flow(cfg, 1.0) + bias  # 0.1 s after lift-off
    est.update(0.1, np.zeros(3), r, v, first, "ascent")
    planned = est.mass(30.0, m_true + bias, "ascent").m - veh.stage1_burnout_mass
    true = m_true - veh.stage1_burnout_mass - structure
    assert abs(planned - true) < 0.35 and (m_true + bias) - veh.stage1_burnout_mass - true == pytest.approx(1.3)
    late = VehicleEstimator(cfg)
    late.update(5.0, np.zeros(3), r, v, m_true + bias, "ascent")
    assert late.pad_offset is None and late.mass(30.0, m_true + bias, "ascent").m == m_true + bias


def test_the_coast_ignites_with_the_upper_stages_load_not_the_navigation_mass(cfg):
    """In the coast the navigation mass still carries stage 1's lift-off error (0.5 kg) beside its
    own bias: a coast replan plans from the loaded upper stage and stage 1's dry mass, moved by a
    thirtieth of a navigation mass 0.5 kg high, to the load's sigma."""
    est, veh = VehicleEstimator(cfg), cfg.vehicle
    loaded = veh.upper_mass + veh.stage1.dry_mass
    coast = est.mass(300.0, loaded + 0.5, "coast")
    assert 0.0 < coast.m - loaded < 0.02 and coast.sigma < cfg.dispersions.prop2_load_sigma * veh.stage2.propellant
    assert est.mass(30.0, loaded + 100.5, "ascent").m == loaded + 100.5  # the ascent: the navigation mass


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
    mass, the estimated mass, the knowledge, the Isp's posterior sigma)."""
    sim = VehicleSim.at_launch(cfg, ActivePlan(0, load_nominal_phases(cfg.mars.g0)), dispersion=WEAK)
    est, rng = VehicleEstimator(cfg), np.random.default_rng(1)
    prior = est.knowledge(0.0, sim.m, "ascent", 1.0)[1]
    seen, ignition = [], None
    while sim.phase not in ("done", "impact"):
        sim.step(1.0 if sim.phase == "coast" else 0.02)
        f = WEAK.imu_measurement(sim.specific_force(), rng)
        est.update(sim.t, f, sim.r, sim.v, sim.m + NAV_MASS_KG, sim.phase)
        if sim.phase == "orbit":
            ignition = sim.t if ignition is None else ignition
            if sim.t - ignition >= 5.0 * (len(seen) + 1):
                m_hat, known = est.knowledge(sim.t, sim.m + NAV_MASS_KG, "orbit", 1.0)
                seen.append((sim.t - ignition, sim.m, m_hat, known, est.isp()[1]))
    return prior, seen


def test_the_estimate_converges_on_a_dispersed_engine(cfg, orbit_burn):
    """The Isp within 3 posterior sigma throughout, and within 0.25 % of the truth from 50 s into
    the burn on (the prior's sigma is 0.5 %, the engine 1 % low); the thrust, from 10 s on, the one
    that gives the estimated mass the vehicle's true acceleration, within 0.1 %."""
    prior, seen = orbit_burn
    assert prior.isp_scale == 1.0 and prior.thrust_scale == 1.0 and seen[-1][0] > 180.0
    for dt, m, m_hat, k, sd in seen:
        assert abs(k.isp_scale - ISP2) <= 3.0 * sd, dt
        assert dt < 50.0 or abs(k.isp_scale - ISP2) <= 2.5e-3, dt
        assert dt < 10.0 or k.thrust_scale == pytest.approx(THRUST2 * m_hat / m, rel=1e-3), dt
    assert seen[0][3].thrust_scale == 1.0  # 5 s in: 3 s of samples, short of min_span_s, nothing used yet


def test_the_mass_estimate_takes_most_of_the_navigation_bias_out(cfg, orbit_burn):
    """The navigation mass 0.4 kg (2 sigma) high: from ignition on, the estimate leans on the
    rocket equation from the loaded mass (0.05 kg light here) and is within 0.14 kg of the truth
    (0.10-0.14 measured: a fifth of the bias, the load's error and the Isp's), and the reserve
    covers what is left of the error once the fit has 35 s of burn."""
    _, seen = orbit_burn
    errors = [(dt, m_hat - m, k.reserve_kg) for dt, m, m_hat, k, _ in seen]
    assert all(abs(e) <= 0.35 * NAV_MASS_KG for _, e, _ in errors), errors
    assert all(abs(e) < reserve for dt, e, reserve in errors if dt >= 35.0), errors


def test_the_reserve_shrinks_as_the_fit_learns_the_isp(cfg, orbit_burn):
    """Below the prior's reserve all through the burn, and falling as the fit learns the Isp: under
    half of it 60 s in and at the end, where reserve_sigma x the navigation mass's sigma alone would
    keep it."""
    prior, seen = orbit_burn
    reserves = [k.reserve_kg for _, _, _, k, _ in seen]
    k, sigma = cfg.guidance.estimate.reserve_sigma, cfg.dispersions.nav_mass_sigma
    assert prior.reserve_kg < 0.5  # already below the fixed 0.5 kg: one sigma of the prior's spread
    assert all(r <= prior.reserve_kg + 1e-9 for r in reserves)
    assert all(b < a + 1e-3 for a, b in itertools.pairwise(reserves)), reserves
    assert reserves[11] < 0.5 * prior.reserve_kg and reserves[-1] < 0.5 * k * sigma


def test_the_reserve_a_flight_keeping_a_carries_is_the_one_its_burn_ends_with(cfg, orbit_burn):
    """What the pad predicts for the burn's end (the Isp to the accelerometer bias's floor, the
    mass from the chain) is within a fifth of the reserve the burn's last replan carries with what
    it knows then, and well below the pad's own."""
    prior, seen = orbit_burn
    est = VehicleEstimator(cfg)
    m, known = est.knowledge(0.0, cfg.vehicle.liftoff_mass, "ascent", 1.0, keeps_a=True)
    sigmas = cfg.guidance.estimate  # the two reserves are in sigmas of their own
    end = seen[-1][3].reserve_kg / sigmas.reserve_sigma
    assert known.reserve_kg / sigmas.keep_a_reserve_sigma == pytest.approx(end, rel=0.2)
    assert known.reserve_kg < 0.5 * prior.reserve_kg
    assert m == cfg.vehicle.liftoff_mass  # no sample from the pad: the navigation mass


def test_the_reserve_a_flight_keeping_a_carries_is_keep_a_reserve_sigma_of_its_sigma(cfg):
    g = cfg.guidance
    m0 = cfg.vehicle.liftoff_mass

    def reserves(keep_a_sigma):
        told = replace(cfg, guidance=replace(g, estimate=replace(g.estimate, keep_a_reserve_sigma=keep_a_sigma)))
        est = VehicleEstimator(told)
        return [est.knowledge(0.0, m0, "ascent", 1.0, keeps_a=keeps)[1].reserve_kg for keeps in (True, False)]

    (a1, now1), (a2, now2) = reserves(0.5), reserves(1.0)
    assert a2 == pytest.approx(2.0 * a1) and now1 == now2 and a2 < now2  # below A: reserve_sigma's


def test_a_declaration_restarts_the_line_with_the_fitted_isp_as_prior(cfg, orbit_burn):
    est = VehicleEstimator(cfg)
    est.prior = (ISP2, 2e-4)
    est.on_declaration(600.0)
    assert est.fit is None and est.fit_from == 600.0 + cfg.guidance.estimate.settle_s
    assert est.isp() == (ISP2, 2e-4)


@pytest.mark.parametrize("isp2, decided", [(0.99, "A"), (0.97, "B")])
def test_a_weak_vehicle_reaches_the_orbit_it_decides(cfg, isp2, decided):
    """No fault, the navigation mass 0.4 kg high, stage-2 Isp 1 % low: A is in reach and kept
    (0.61 kg left); 3 % low: a guidance that plans with vehicle.yaml's engine stays A and runs dry;
    the estimate moves the decision to B in the orbit burn (546 s), and B is reached above the floor."""
    disp = Dispersion(isp_scale=(1.0, isp2), imu_noise_mps2=0.02, nav_mass_kg=NAV_MASS_KG)
    res = run_scenario(cfg, Scenario(dispersion=disp, seed=3, imu_rate_hz=10.0))
    types = [d["orbit_type"] for d in res.decisions]
    assert types[-1] == decided and (decided == "A" or types == ["A", decided]), res.decisions
    assert res.final_mass >= cfg.vehicle.final_mass_floor - 1e-3
    assert reached(cfg, decided, res.achieved), (decided, res.achieved)
