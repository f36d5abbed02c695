"""The solver ends with a clear status instead of hanging or pretending."""
from conftest import case_fault

from mav_replan_ros.core.plan import replan
from mav_replan_ros.core.sjtr import SJTRSolver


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


def test_frozen_linearisation_is_selectable_and_still_classifies(cfg):
    c1 = cfg.with_solver(linearisation="frozen")
    plan = replan(c1, case_fault(c1, 2), solver=SJTRSolver(c1))
    assert plan.orbit_type in ("A", "B", "C", "D")
    assert plan.iterations >= 1


def test_history_records_each_subproblem(cfg, solver):
    res = solver.solve(case_fault(cfg, 4))
    assert len(res.history) == res.iterations
    assert all(h.status in ("Solved", "AlmostSolved", "InsufficientProgress", "MaxIterations") for h in res.history)
    assert res.history[-1].merit <= res.history[0].merit
