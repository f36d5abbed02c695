"""The SCP's failure statuses: an unusable conic answer and an always-rejected step each end the
solve once the trust region has collapsed, with the status saying which."""

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.mcpi.picard import PicardDivergence
from mav_replan_ros.core.scp.guess import cold_guess
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.core.scp.solver import SJTRSolver
from mav_replan_ros.core.scp.subproblem import ConicAnswer, Status, Subproblem
from mav_replan_ros.core.scp.trajectory import TrajectoryModel


def _shrinks_to_collapse(trust) -> int:
    """Rejections until both radii are below their minima (SI units, from the configuration)."""
    k, du, dt = 0, trust.u0, trust.t0
    while not (du < trust.u_min and dt < trust.t_min):
        k, du, dt = k + 1, du * trust.shrink, dt * trust.shrink
    return k


def _assert_collapsed_from_the_guess(cfg, res, fault):
    trust = cfg.solver.trust
    n = _shrinks_to_collapse(trust)
    assert not res.converged
    assert res.iterations == len(res.history) == n
    assert not any(h.accepted for h in res.history)
    np.testing.assert_allclose([h.radius_u for h in res.history], trust.u0 * trust.shrink ** np.arange(n), rtol=1e-12)
    np.testing.assert_allclose([h.radius_t_s for h in res.history], trust.t0 * trust.shrink ** np.arange(n), rtol=1e-12)
    g = cold_guess(PhaseSetup.build(cfg, fault), SJTRSolver(cfg).ops)
    np.testing.assert_array_equal(res.u1, g.u1)  # no step was taken
    assert res.trajectory is not None and np.all(np.isfinite(res.slacks))


@pytest.mark.parametrize(
    ("status", "x", "usable"),
    [
        (Status.Solved, np.zeros(3), True),
        (Status.AlmostSolved, np.zeros(3), True),
        (Status.AlmostSolved, np.full(3, np.nan), False),  # no status makes a NaN answer usable
        (Status.Solved, np.full(3, np.nan), False),
        (Status.InsufficientProgress, np.zeros(3), True),
        (Status.MaxIterations, np.array([0.0, np.inf, 0.0]), False),
        (Status.NumericalError, np.zeros(3), False),
        (Status.PrimalInfeasible, np.zeros(3), False),
    ],
)
def test_conic_answer_triage(status, x, usable):
    ans = ConicAnswer(status, x, 7, 0.0, np.zeros(1), np.zeros(5))
    assert ans.usable is usable
    assert ans.name == str(status).split(".")[-1]


def test_unusable_conic_answers_end_with_subproblem_failed(cfg, monkeypatch):
    def numerical_error(self, time_left):
        return ConicAnswer(
            Status.NumericalError,
            np.full(self.layout.nx, np.nan),
            3,
            0.0,
            np.full(len(self.uhat), np.nan),
            np.full(5, np.nan),
        )

    monkeypatch.setattr(Subproblem, "solve", numerical_error)
    fault = case_fault(cfg, 2)
    res = SJTRSolver(cfg).solve(fault)
    assert res.status == "subproblem_failed"
    assert res.message == "conic subproblem ended with NumericalError"
    assert all(h.status == "NumericalError" and h.conic_iterations == 3 and np.isnan(h.predicted) for h in res.history)
    _assert_collapsed_from_the_guess(cfg, res, fault)


def test_steps_that_are_always_rejected_end_with_stalled(cfg, monkeypatch):
    """Every candidate step diverges when propagated (the guess itself propagates): the ratio test
    rejects each one, and no stationarity can be claimed at the guess without a propagated candidate."""
    propagate = TrajectoryModel.propagate

    def candidates_diverge(self, ps, u1, u3, t2, t3, guesses=None):
        if guesses is not None:  # candidates are propagated from the current iterate's phases
            raise PicardDivergence("candidate step diverges (test)")
        return propagate(self, ps, u1, u3, t2, t3, guesses)

    monkeypatch.setattr(TrajectoryModel, "propagate", candidates_diverge)
    fault = case_fault(cfg, 2)
    res = SJTRSolver(cfg).solve(fault)
    assert res.status == "stalled"
    assert res.message == "trust region collapsed without an acceptable step"
    assert all(h.status in ("Solved", "AlmostSolved") and np.isfinite(h.predicted) for h in res.history)
    _assert_collapsed_from_the_guess(cfg, res, fault)


@pytest.mark.parametrize("k", [1, 2])
def test_a_solve_that_has_moved_stops_on_the_model_without_propagating(cfg, monkeypatch, k):
    """Paper cases 1 and 2, cold: the solve ends on a stationary or negligible model step (the
    last record has no ratio) after accepted steps, and that last iteration propagates nothing
    (iteration.Search._judge, ``moved``); every earlier iteration propagated its candidate."""
    calls = []
    propagate = TrajectoryModel.propagate

    def counting(self, *args, **kwargs):
        calls.append(1)
        return propagate(self, *args, **kwargs)

    monkeypatch.setattr(TrajectoryModel, "propagate", counting)
    solver = SJTRSolver(cfg)
    after = []  # propagations so far, after each iteration
    solver.on_iteration = lambda record, n: after.append(len(calls))
    res = solver.solve(case_fault(cfg, k))
    assert res.converged and res.iterations >= 3 and any(h.accepted for h in res.history)
    assert np.isnan(res.history[-1].ratio)  # stopped on the model, before a ratio test
    per_iteration = np.diff([1] + after)  # the guess's own propagation comes first
    assert per_iteration[-1] == 0 and np.all(per_iteration[:-1] >= 1)
