"""Rescue orbit II decided on an orbit: SJTR's eccentric C plans circularised by P2."""

import pytest

from mav_replan_ros.core.model.orbit import classify_with_reason
from mav_replan_ros.core.planning.inputs import fault_from_nominal
from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.planning.rescue import circularise, decided_orbit, needs_circularising
from mav_replan_ros.core.planning.step_solvers import step_solver


@pytest.fixture(scope="module")
def solver_p2(cfg):
    return step_solver(cfg, "P2")


@pytest.fixture(scope="module")
def sjtr3(cfg, solver):
    """Case 3 as SJTR alone decides it, before the rescue that replan() applies."""
    from conftest import case_fault

    from mav_replan_ros.core.planning.plan import result_to_plan

    return result_to_plan(cfg, solver.solve(case_fault(cfg, 3)))


def test_case3_sjtr_orbit_is_not_c_on_an_orbit(cfg, sjtr3):
    o = decided_orbit(sjtr3)
    kind, why = classify_with_reason(cfg, o)
    assert o.eccentricity > cfg.mission.classification.eccentricity_tol
    assert kind == "D" and why.startswith("not circular")
    assert needs_circularising(cfg, sjtr3)


def test_case3_circularised_is_c(cfg, sjtr3, case_plans, solver_p2):
    sjtr = sjtr3
    plan = circularise(cfg, sjtr, solver_p2)
    o = plan.verification.orbit
    assert plan.orbit_type == "C" and plan.verified
    assert o.eccentricity <= 1e-3 and o.perigee_altitude >= cfg.mission.safe_altitude
    assert o.altitude == pytest.approx(
        283.85e3, abs=0.15e3
    )  # 284.0 km at the rows' own stopping fraction (test_stopping.py)
    assert plan.verification.final[6] >= cfg.vehicle.final_mass_floor - 1e-6
    info = plan.extra["circularise"]
    assert info["sjtr_orbit"]["eccentricity"] == pytest.approx(sjtr.verification.orbit.eccentricity)
    assert plan.iterations == sjtr.iterations + info["iterations"]
    assert plan.extra["decision_reason"].startswith(f"circular at {o.altitude / 1e3:.1f} km")
    assert [ph.name for ph in plan.phases] == [ph.name for ph in sjtr.phases]
    assert case_plans[3].orbit_type == "C" and "circularise" in case_plans[3].extra  # replan() applies it


def test_plans_on_an_orbit_or_below_the_safe_altitude_are_kept(cfg, case_plans, solver_p2):
    for k in (1, 2, 4):  # A, B, and D at 244 km (nothing to circularise above the safe altitude)
        assert not needs_circularising(cfg, case_plans[k])
        assert circularise(cfg, case_plans[k], solver_p2) is case_plans[k]


def test_failed_rescue_keeps_the_sjtr_plan_as_d(cfg, solver, solver_p2):
    # SJTR: 255 km, e = 0.012 (the old rule's C); P2's highest circular orbit is 249.4 km
    sjtr = replan(cfg, fault_from_nominal(cfg, 11.8074, 0.2558), solver=solver)
    assert needs_circularising(cfg, sjtr)
    plan = circularise(cfg, sjtr, solver_p2)
    assert plan is sjtr and plan.orbit_type == "D"
    assert "below the safe altitude" in plan.extra["decision_reason"]
    assert plan.extra["circularise"]["status"] == "converged"


def test_an_unverified_sjtr_plan_is_verified_only_when_it_is_kept(cfg, solver, solver_p2):
    """replan() hands circularise() the SJTR plan unverified (result_to_plan verified=False): a
    plan that needs no rescue, or whose rescue gives D, comes back verified and decided exactly as
    the verified one; a rescued plan's SJTR part stays unverified (it is never flown)."""
    from conftest import case_fault

    from mav_replan_ros.core.planning.plan import result_to_plan

    for fault in (case_fault(cfg, 1), fault_from_nominal(cfg, 11.8074, 0.2558)):  # kept as A; kept as D after P2 gave D
        res = solver.solve(fault)
        ref = circularise(cfg, result_to_plan(cfg, res), solver_p2)
        lazy = result_to_plan(cfg, res, verified=False)
        assert lazy.verification is None and not lazy.verified
        out = circularise(cfg, lazy, solver_p2)
        assert out is lazy and out.verification is not None and out.verified == ref.verified
        assert (out.orbit_type, out.extra["decision_reason"]) == (ref.orbit_type, ref.extra["decision_reason"])
        assert out.extra["timing"]["verification_s"] == out.verification.time > 0.0
    lazy3 = result_to_plan(cfg, solver.solve(case_fault(cfg, 3)), verified=False)
    rescued = circularise(cfg, lazy3, solver_p2)
    assert (
        rescued.orbit_type == "C" and rescued.verified and rescued.rescued_from is lazy3 and lazy3.verification is None
    )


def test_a_rescue_that_gave_d_counts_in_the_latency_split(cfg, solver):
    """The P2 attempt is no part of the plan kept, but its build, conic and verification time
    are part of the replan's latency and of its split, not of ``other_s``."""
    plan = replan(cfg, fault_from_nominal(cfg, 11.8074, 0.2558), solver=solver)
    assert plan.orbit_type == "D" and "circularise" in plan.extra
    attempt, split = plan.extra["circularise"]["timing"], plan.extra["timing"]
    for k in ("build_s", "conic_s", "verification_s"):
        assert split[k] > attempt[k] > 0.0, k  # the SJTR solve's own part and the attempt's
    parts = sum(split[k] for k in ("guess_s", "build_s", "conic_s", "verification_s"))
    assert parts <= plan.latency and split["other_s"] == pytest.approx(plan.latency - parts, abs=1e-12)
