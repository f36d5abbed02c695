"""The guidance cycle and the ROS-free closed loop: the cut-off rule, decision revision and its
anti-flip-flop rule, failures, a second fault, a dispersed flight into orbit."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.flight.closed_loop import Scenario, run_scenario
from mav_replan_ros.core.flight.cycle import GuidanceCycle
from mav_replan_ros.core.flight.decision_rules import cutoff_energy, upgrade_type
from mav_replan_ros.core.flight.detection import FaultEstimate
from mav_replan_ros.core.flight.dispersions import draw_dispersion
from mav_replan_ros.core.flight.faults import FaultProfile
from mav_replan_ros.core.flight.prediction import predict_ahead
from mav_replan_ros.core.flight.replanner import Replanner
from mav_replan_ros.core.model.orbit import orbit_state, reached, specific_energy
from mav_replan_ros.core.planning.nominal import fault_on_nominal
from mav_replan_ros.core.planning.nominal_file import load_nominal_phases
from mav_replan_ros.core.scp.problem import StageKnowledge

STUDY = {"imu_rate_hz": 10.0, "dt": 0.1, "coast_dt": 1.0}


@pytest.fixture(scope="module")
def replanner(cfg):
    return Replanner(cfg)


@pytest.fixture(scope="module")
def nominal(cfg):
    return load_nominal_phases(cfg.mars.g0)


def _plan(nominal, orbit_type, verified=True, start_s=0.0):
    """A stand-in for a solved plan: what the cycle reads of one (``start_s``: its state's time)."""
    fault = SimpleNamespace(t=start_s, eta=1.0, eta2=1.0, r=np.array([3.4e6, 0.0, 0.0]), v=np.zeros(3), m=350.0)
    return SimpleNamespace(
        orbit_type=orbit_type,
        verified=verified,
        phases=nominal,
        status="converged",
        message="",
        iterations=3,
        extra={},
        verification=None,
        final_orbit=None,
        final=np.full(7, np.nan),
        fault=fault,
    )


def _cycle(cfg, nominal, cadence_s=None, max_failures=None, final_hold_s=None):
    g = cfg.guidance
    cad = replace(
        g.cadence, **{k: v for k, v in (("burn_s", cadence_s), ("final_hold_s", final_hold_s)) if v is not None}
    )
    fails = replace(g.failures, cold_after=max_failures) if max_failures is not None else g.failures
    return GuidanceCycle(cfg, list(nominal), replace(g, cadence=cad, failures=fails), fixed_look_ahead_s=0.5)


def _rx(cyc, req, plan):
    """The cycle's answer to ``req`` 0.5 s after its state: whether ``plan`` is flown."""
    return cyc.receive(req, plan, req.t_s + 0.5, 0.5).flown


def _state(cfg, t):
    f = fault_on_nominal(cfg, t, 1.0)
    return f.r, f.v, f.m


def test_cutoff_energy_is_the_target_for_a_and_b_and_the_plan_for_c(cfg, case_plans):
    target = -cfg.mars.mu / (2.0 * cfg.mission.target.radius)
    assert cutoff_energy(cfg, None) == target
    assert cutoff_energy(cfg, case_plans[1]) == target and cutoff_energy(cfg, case_plans[2]) == target
    c = case_plans[3]
    assert cutoff_energy(cfg, c) == pytest.approx(specific_energy(cfg.mars.mu, c.final[:3], c.final[3:6]))
    assert cutoff_energy(cfg, c) < target


def test_a_periodic_downgrade_needs_two_replans_that_agree(cfg, nominal):
    cyc = _cycle(cfg, nominal)
    assert [d["orbit_type"] for d in cyc.decisions] == ["A"]
    req = cyc.request(20.0, *_state(cfg, 20.0), "ascent")
    assert req is not None and not req.urgent and req.previous is None  # no plan yet: cold
    assert _rx(cyc, req, _plan(nominal, "A"))
    req = cyc.request(40.5, *_state(cfg, 40.5), "ascent")
    assert not _rx(cyc, req, _plan(nominal, "B"))  # held: not flown, no decision yet
    assert cyc.decided == "A" and cyc.held == 1
    req = cyc.request(41.0, *_state(cfg, 41.0), "ascent")  # the confirming replan is due at once
    assert req is not None
    assert _rx(cyc, req, _plan(nominal, "C"))  # both worse: the better of the two
    assert cyc.decided == "B" and [d["orbit_type"] for d in cyc.decisions] == ["A", "B"]
    assert "two replans" in cyc.decisions[-1]["reason"]
    req = cyc.request(61.5, *_state(cfg, 55.0), "ascent")
    assert _rx(cyc, req, _plan(nominal, "A")) and cyc.decided == "B"  # one better replan: flown, B stays


def test_a_decision_moves_up_once_on_two_better_replans_in_a_row(cfg, nominal):
    cyc = _cycle(cfg, nominal, cadence_s=1.0)
    t = [20.0]

    def replan(orbit_type):
        t[0] += 1.0
        return _rx(cyc, cyc.request(t[0], *_state(cfg, t[0]), "ascent"), _plan(nominal, orbit_type))

    assert replan("A") and not replan("C") and replan("C")  # down to C on two in a row
    assert cyc.decided == "C"
    assert replan("A") and not replan("D") and replan("A")  # a held worse replan between: no move up
    assert cyc.decided == "C" and not cyc.upgraded
    assert replan("B") and cyc.decided == "B"  # two better in a row: up to the worse of the two
    assert "better than C" in cyc.decisions[-1]["reason"] and cyc.upgraded
    assert not replan("C") and replan("C") and cyc.decided == "C"  # down again, on two in a row
    assert replan("A") and replan("A") and cyc.decided == "C"  # but up only once per flight
    assert [d["orbit_type"] for d in cyc.decisions] == ["A", "C", "B", "C"]


def test_only_a_plane_well_within_the_tolerance_moves_a_decision_up_to_a(cfg, nominal):
    tol = cfg.mission.classification.plane_tol

    def plan_a(off):
        p = _plan(nominal, "A")
        p.final_orbit = SimpleNamespace(delta_i=off, delta_raan=-0.1 * off, altitude=300e3, eccentricity=1e-5)
        return p

    assert upgrade_type(cfg, plan_a(0.9 * cfg.guidance.upgrade_plane_share * tol)) == "A"
    assert upgrade_type(cfg, plan_a(1.1 * cfg.guidance.upgrade_plane_share * tol)) == "B"  # an A, but at the edge
    assert upgrade_type(cfg, _plan(nominal, "A")) == "B"  # no orbit to judge the plane on
    assert upgrade_type(cfg, _plan(nominal, "C")) == "C"
    cyc = _cycle(cfg, nominal, cadence_s=1.0)
    t = [20.0]

    def replan(p):
        t[0] += 1.0
        return _rx(cyc, cyc.request(t[0], *_state(cfg, t[0]), "ascent"), p)

    assert not replan(_plan(nominal, "B")) and replan(_plan(nominal, "B")) and cyc.decided == "B"
    assert replan(plan_a(0.8 * tol)) and replan(plan_a(0.8 * tol)) and cyc.decided == "B"  # flown, no move up
    assert replan(plan_a(0.2 * tol)) and replan(plan_a(0.3 * tol)) and cyc.decided == "A"


def test_a_periodic_replan_waits_for_the_plan_in_force_to_start(cfg, nominal):
    """Its state would be predicted on a plan the vehicle is not flying yet (a long look-ahead)."""
    cyc = _cycle(cfg, nominal)
    req = cyc.request(20.0, *_state(cfg, 20.0), "ascent")
    assert _rx(cyc, req, _plan(nominal, "A", start_s=45.0))
    assert cyc.request(40.5, *_state(cfg, 40.5), "ascent") is None  # due, but the plan starts at 45 s
    assert cyc.request(45.5, *_state(cfg, 45.5), "ascent") is not None
    est = FaultEstimate(20.0, 20.0, 0.6, 1.0, 4)
    cyc2 = _cycle(cfg, nominal)
    assert _rx(cyc2, cyc2.request(20.0, *_state(cfg, 20.0), "ascent"), _plan(nominal, "A", start_s=45.0))
    cyc2.on_estimate(est)
    assert cyc2.request(21.0, *_state(cfg, 21.0), "ascent") is not None  # a fault estimate does not wait


def test_a_replan_on_a_new_fault_estimate_revises_at_once(cfg, nominal):
    cyc = _cycle(cfg, nominal)
    assert cyc.request(5.0, *_state(cfg, 5.0), "ascent") is None  # not due yet
    cyc.on_estimate(FaultEstimate(6.0, 5.8, 0.3, 1.0, 4))
    req = cyc.request(6.0, *_state(cfg, 6.0), "ascent")
    assert req.urgent and req.fault.eta == 0.3 and req.fault.t_fail == 5.8 and req.fault.t == pytest.approx(6.5)
    assert _rx(cyc, req, _plan(nominal, "C"))
    assert cyc.decided == "C" and "new fault estimate" in cyc.decisions[-1]["reason"]
    cyc.on_estimate(FaultEstimate(500.0, 499.8, 0.6, 1.0, 4, stage=2))
    assert cyc.eta == 0.3 and cyc.eta2 == 0.6 and cyc.request(500.0, *_state(cfg, 20.0), "coast").urgent


def test_the_reserve_rule_a_plans_with_the_burn_ends_reserve_and_below_a_replans_at_once(cfg, nominal):
    """While A is decided a replan carries the reserve the burn's end will need (0.17 kg from the
    pad, against 0.41 kg of what is known there); the fault replan that moves the decision to B was
    made with it, so the next replan is due at once, with the reserve of today's knowledge, and the
    one after that on the cadence; a further fault's replan from B moves the decision to C on
    today's reserve, and the next replan is due on the cadence."""
    cyc = _cycle(cfg, nominal)
    cyc.on_estimate(FaultEstimate(6.0, 5.8, 0.3, 1.0, 4))
    req = cyc.request(6.0, *_state(cfg, 6.0), "ascent")
    a_reserve = req.fault.stage2.reserve_kg
    assert req.keeps_a and 0.0 < a_reserve < 0.25
    out = cyc.receive(req, _plan(nominal, "B"), 6.5, 0.5)
    assert out.flown and cyc.decided == "B" and out.next_due_s == 6.5
    again = cyc.request(6.5, *_state(cfg, 6.5), "ascent")
    assert not again.keeps_a and again.fault.stage2.reserve_kg > 2.0 * a_reserve
    out = cyc.receive(again, _plan(nominal, "B"), 7.0, 0.5)
    assert out.flown and out.next_due_s == pytest.approx(6.5 + cfg.guidance.cadence.burn_s)
    cyc.on_estimate(FaultEstimate(30.0, 29.8, 0.25, 1.0, 4))
    third = cyc.request(30.0, *_state(cfg, 30.0), "ascent")
    assert third.urgent and not third.keeps_a
    assert third.fault.stage2.reserve_kg == pytest.approx(again.fault.stage2.reserve_kg)
    out = cyc.receive(third, _plan(nominal, "C"), 30.5, 0.5)
    assert out.flown and cyc.decided == "C" and out.next_due_s == pytest.approx(30.0 + cfg.guidance.cadence.burn_s)


def test_failures_keep_the_plan_in_force_and_fall_back_to_a_cold_start(cfg, nominal):
    cyc = _cycle(cfg, nominal, cadence_s=1.0, max_failures=2)
    req = cyc.request(10.0, *_state(cfg, 10.0), "ascent")
    good = _plan(nominal, "A")
    assert _rx(cyc, req, good)
    for k, t in enumerate((11.0, 13.0)):
        req = cyc.request(t, *_state(cfg, t), "ascent")
        assert req.previous is good
        out = cyc.receive(req, _plan(nominal, "A", verified=False), t + 0.5, 0.5)
        assert (
            not out.flown
            and "not verified" in out.failure
            and out.next_due_s == t + 0.5 + cfg.guidance.failures.retry_s
        )
        assert cyc.plan is good and cyc.failed_replans == k + 1
    req = cyc.request(15.0, *_state(cfg, 15.0), "ascent")
    assert req.previous is None and cyc.cold_starts == 1  # K = 2 failures in a row: cold
    assert _rx(cyc, req, _plan(nominal, "A")) and cyc.failures_in_row == 0


def test_no_replan_in_the_final_hold_nor_in_the_last_of_stage_1(cfg, nominal):
    cyc = _cycle(cfg, nominal, final_hold_s=15.0)
    end = nominal[2].tf
    assert cyc.request(end - 10.0, np.zeros(3) + 4e6, np.zeros(3), 80.0, "orbit") is None and cyc.holding
    # a stage-2 drop in the hold lifts it: at eta2 0.2 the last 10 s of burn are 50 s
    cyc.on_estimate(FaultEstimate(end - 9.0, end - 9.2, 0.2, 1.0, 4, stage=2))
    assert not cyc.holding and cyc.burn_end(end - 9.0) == pytest.approx(end - 9.0 + 9.0 / 0.2)
    from mav_replan_ros.core.flight.prediction import predict_ahead

    t = end - 8.5
    x = np.concatenate(_state(cfg, 10.0)[:2] + (np.array([_state(cfg, 10.0)[2]]),))
    s = predict_ahead(cfg, 10.0, x, "ascent", list(nominal), 1.0, 1.0, 10.0, t - 10.0)  # the nominal's state at t
    assert s.phase == "orbit"
    req = cyc.request(t, s.r, s.v, s.m, "orbit")
    assert req is not None and req.urgent and req.fault.eta2 == 0.2
    cyc = _cycle(cfg, nominal)
    cyc.on_estimate(FaultEstimate(62.0, 61.9, 0.9, 1.0, 4))
    assert cyc.request(62.3, *_state(cfg, 62.3), "ascent") is None  # waits for the coast


def test_the_prediction_flies_the_plan_in_force_into_the_next_phase(cfg, nominal):
    t_bo = nominal[0].tf
    r, v, m = _state(cfg, t_bo - 0.2)
    fs = predict_ahead(cfg, t_bo - 0.2, np.concatenate([r, v, [m]]), "ascent", nominal, 1.0, 1.0, 0.0, 1.0)
    assert (
        fs.phase == "coast"
        and fs.t == pytest.approx(t_bo + 0.8)
        and fs.m == pytest.approx(cfg.vehicle.stage1_burnout_mass, abs=0.05)
    )
    fs = predict_ahead(
        cfg, nominal[1].tf - 0.5, np.concatenate([fs.r, fs.v, [fs.m]]), "coast", nominal, 1.0, 1.0, 0.0, 1.0
    )
    assert fs.phase == "orbit" and fs.m < cfg.vehicle.upper_mass  # dropped stage 1, burning stage 2


def test_a_dispersed_closed_loop_flight_reaches_its_orbit(cfg, replanner):
    """The default dispersions of a fixed seed, no fault: the decided orbit reached, cut off on energy.

    The orbit flown meets A's tolerances; the decision is B, a downgrade the navigation mass
    error (0.5 kg, 1 sigma, against ~0.6 kg of propellant margin) brings about."""
    disp = draw_dispersion(cfg, np.random.default_rng(7))
    res = run_scenario(cfg, Scenario(dispersion=disp, seed=7, lead_s=0.5, **STUDY), replanner)
    r, v, _ = res.final_state
    o = orbit_state(cfg, r, v)
    assert res.final_phase == "done" and res.replans >= 5
    kind = res.decisions[-1]["orbit_type"]
    assert kind in ("A", "B") and reached(cfg, kind, o), o


def test_a_second_fault_is_detected_and_replanned(cfg, replanner):
    fault = FaultProfile(kind="double", stage=1, t_fail_s=20.0, eta=0.7, t_second_s=32.0, eta_second=0.4)
    res = run_scenario(cfg, Scenario(fault=fault, seed=3, lead_s=0.5, t_end_s=60.0, **STUDY), replanner)
    assert len(res.estimates) >= 2
    first, second = res.estimates[0], res.estimates[-1]
    assert abs(first.eta - 0.7) < 0.05 and abs(second.eta - 0.4) < 0.05
    starts = [p.fault.t for p in res.plans]
    assert any(first.detection_time <= t < second.detection_time for t in starts)
    later = [p for p in res.plans if p.fault.t >= second.detection_time]
    assert later and abs(later[0].fault.eta - second.eta) < 1e-12 and later[0].fault.t - second.detection_time < 2.0


def test_open_loop_is_the_product_before_the_cycle(cfg, replanner):
    sc = Scenario(
        t_fail=30.06, eta=0.4684, guidance="open", lead_s=5.0, refine_after_s=None, seed=3, t_end_s=80.0, **STUDY
    )
    res = run_scenario(cfg, sc, replanner)
    assert (
        len(res.plans) == 1
        and res.replans == 1
        and res.fault == FaultProfile(kind="step", stage=1, t_fail_s=30.06, eta=0.4684)
    )
    assert res.plans[0].fault.t == pytest.approx(res.detection.detection_time + 5.0)
    assert [d["orbit_type"] for d in res.decisions] == ["A"]
    assert replace(sc, guidance="closed").guidance_params(cfg) == cfg.guidance


@pytest.mark.parametrize("corruption", ["nan", "backwards"])
def test_a_burst_of_invalid_states_before_the_fault_does_not_lose_the_mission(cfg, monkeypatch, corruption):
    """Invalid and backwards states, by the mission outcome: 1 s of NaN states (or of
    states stamped 5 s in the past) reaches the detector before the case-2 fault; the fault is
    still detected and the flight still reaches the orbit it decides (B)."""
    import math

    from mav_replan_ros.core.flight import closed_loop as cl

    update = cl.FaultDetector.update

    def corrupted(self, t, f, r, v, m, phase):
        if 10.0 <= t < 11.0:
            if corruption == "nan":
                return update(self, t, f, r * math.nan, v, m, phase)
            return update(self, t - 5.0, f, r, v, m, phase)
        return update(self, t, f, r, v, m, phase)

    monkeypatch.setattr(cl.FaultDetector, "update", corrupted)
    res = run_scenario(cfg, Scenario(t_fail=36.78, eta=0.2412, lead_s=1.0, seed=5, imu_rate_hz=10.0))
    assert res.detection is not None and abs(res.detection.eta - 0.2412) < 0.02 and res.detection.fault_time > 30.0
    decided = res.decisions[-1]["orbit_type"]
    assert decided in ("A", "B") and reached(cfg, decided, res.achieved), (res.decisions, res.achieved)


def _monte_carlo_flight(cfg, index: int, **kw) -> Scenario:
    """Flight ``index`` of ``mav-replan montecarlo --seed 1 --faults none`` (default dispersions),
    at a fixed latency of 0.5 s."""
    from mav_replan_ros.core.flight.dispersions import dispersion_settings
    from mav_replan_ros.studies.montecarlo import flight_draws

    disp, fault, noise_seed = flight_draws(cfg, [1, index], "none", dispersion_settings(cfg, "default"))
    return Scenario(fault=fault, dispersion=disp, seed=noise_seed, lead_s=0.5, **kw)


def test_no_c_decision_where_b_is_reachable(cfg, replanner):
    """No-fault flight 14 of seed 1: its stage-1 replan at 60 s ends on P5's C (298.8 km, plane
    1.7 deg off), where P3 reaches B (300 km, plane 2.1 deg off). Before the B check the flight
    decided C there (and P2 then flew a circular orbit 13 km above the target)."""
    res = run_scenario(cfg, _monte_carlo_flight(cfg, 14, t_end_s=100.0), replanner)
    types = [d["orbit_type"] for d in res.decisions]
    assert types[-1] == "B" and "C" not in types, res.decisions


def test_a_no_fault_flight_near_the_floor_is_not_lost(cfg, replanner):
    """No-fault flight 57 of seed 1 (stage-1 Isp 1.6 sigma low, density 1.19): decided D in a
    Monte Carlo without the B check, through P5's C at the orbit burn's start and P2 plans at the floor that
    turned eccentric in the last 40 s. With the B check it decides B and reaches it."""
    res = run_scenario(cfg, _monte_carlo_flight(cfg, 57), replanner)
    types = [d["orbit_type"] for d in res.decisions]
    r, v, _ = res.final_state
    assert types[-1] == "B" and reached(cfg, "B", orbit_state(cfg, r, v)), res.decisions


def test_the_plan_in_force_is_flown_at_the_estimated_stage2_thrust_once(cfg, nominal):
    """A plan made after a stage-2 drop carries eta2 T2 in its orbit phase; the prediction flies
    it at the cycle's eta2 T2, not eta2 times that (it was 0.09 T2 for two estimates of 0.3)."""
    from dataclasses import replace

    from mav_replan_ros.core.flight.prediction import remaining_phases

    t2 = cfg.vehicle.stage2.thrust
    orb = nominal[2]
    assert orb.thrust == pytest.approx(t2)
    made_at_03 = list(nominal[:2]) + [replace(orb, thrust=0.3 * orb.thrust, mdot=0.3 * orb.mdot)]
    for phases in (list(nominal), made_at_03):
        out = remaining_phases(cfg, phases, orb.t0 + 5.0, 200.0, "orbit", 1.0, 0.3)
        assert out[-1].thrust == pytest.approx(0.3 * t2) and out[-1].mdot == pytest.approx(0.3 * orb.mdot)


def test_a_replan_keeps_the_reserve_its_state_carries(cfg, replanner):
    """Case 1 (A with 0.21 kg over the floor): without a reserve the paper's A; from the same state
    carrying a 0.5 kg reserve (the vehicle estimate's), the plan keeps it unburnt and A is out of
    reach (B)."""
    floor = cfg.vehicle.final_mass_floor + cfg.solver.propellant_reserve
    first = replanner.plan(case_fault(cfg, 1))
    assert first.orbit_type == "A" and first.verified and first.final[6] < floor + 0.5
    again = replanner.plan(replace(case_fault(cfg, 1), stage2=StageKnowledge(reserve_kg=0.5)), previous=first)
    assert again.verified and again.orbit_type == "B" and again.final[6] >= floor + 0.5 - 1e-6
