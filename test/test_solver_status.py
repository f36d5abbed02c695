"""The solver ends with a clear status instead of hanging or pretending."""

from conftest import case_fault

from mav_replan_ros.core.planning.replan import replan
from mav_replan_ros.core.scp.solver import SJTRSolver


def test_iteration_cap_gives_unconverged_unverified_plan(cfg):
    c1 = cfg.with_solver(max_iterations=1)
    plan = replan(c1, case_fault(c1, 3), solver=SJTRSolver(c1))
    assert plan.status == "max_iterations"
    assert not plan.converged and not plan.verified
    assert plan.iterations == 1


def test_time_budget_ends_the_solve(cfg):
    c1 = cfg.with_solver(time_budget=1e-6)
    res = SJTRSolver(c1).solve(case_fault(c1, 2))
    assert res.status == "time_budget"
    assert not res.converged
    assert res.iterations == 0


def test_frozen_linearisation_is_selectable_and_still_classifies(cfg, case_plans):
    """Case 2 with dG/dX ignored in the sensitivities: more iterations than the exact
    linearisation's replan of the same case, the same verified type B."""
    c1 = cfg.with_solver(linearisation="frozen")
    plan = replan(c1, case_fault(c1, 2), solver=SJTRSolver(c1))
    assert plan.converged and plan.verified, plan.message
    assert plan.orbit_type == cfg.cases[2].expected_orbit_type
    exact = case_plans[2]
    assert exact.converged and plan.iterations > exact.iterations, (plan.iterations, exact.iterations)


def test_history_records_each_subproblem(cfg, solver):
    res = solver.solve(case_fault(cfg, 4))
    assert res.converged and len(res.history) == res.iterations
    # each record holds its subproblem's Clarabel status; case 4's are all solved to full accuracy,
    # none AlmostSolved and none of the inexact answers the ratio test would have to judge
    # (subproblem.INEXACT_STATUSES: InsufficientProgress, MaxIterations)
    assert [h.status for h in res.history] == ["Solved"] * res.iterations
    assert res.history[-1].merit <= res.history[0].merit


def test_cold_guess_that_cannot_be_propagated_ends_with_a_status(cfg, solver):
    """Found by a lead-time study: a severe early fault flown on 30 s at 15 % thrust, where the cold
    guess's own ascent propagation diverges. The solve reports it; nothing raises."""
    import json

    from mav_replan_ros.core.flight.prediction import predict_state
    from mav_replan_ros.core.planning.inputs import fault_from_nominal
    from mav_replan_ros.core.planning.nominal_file import load_nominal_phases
    from mav_replan_ros.core.planning.replan import replan

    f = fault_from_nominal(cfg, 5.89011334480921, 0.15052152922809264)
    fs = predict_state(cfg, f.t, f.r, f.v, f.m, f.eta, f.t_fail, load_nominal_phases(cfg.mars.g0)[0], 30.0)
    res = solver.solve(fs)
    assert res.status == "propagation_failed" and not res.converged and "cold guess" in res.message
    plan = replan(cfg, fs, solver=solver)
    assert plan.orbit_type == "D" and not plan.verified
    json.dumps(plan.to_dict())  # the contract still serialises (NaN orbit fields)
