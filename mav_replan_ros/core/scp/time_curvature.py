"""A secant model of the merit's curvature along the burn's shift in time (a step-size control, like the
trust region of :mod:`.trust_region` and the thrust-sphere correction of :mod:`.curvature`).

The subproblem is linear in the free phase end times (t2f, t3f): the terminal rows are linearised
in them (eq. 27) and nothing in the model bends. Where the merit's optimum in when the burn starts
is interior (a type-B plan's plane compromise, P2's highest circular orbit), every step runs to the
time radius and the burn's start zig-zags across the optimum while the radius halves; and a warm
start whose coast is 10-25 s off (the plans near the A/B boundary) waits for the radius to grow
from its small initial value.

This model adds 1/2 b (v . dt)^2 to the subproblem's objective and to the model's merit, v =
(1, 1) / sqrt(2) the shift of the whole burn (t2f and t3f together; the burn's length, which the
A plans' objective and the B-D plans' propellant bound set, keeps the linear model), with b the
secant curvature of the Lagrangian along v from the last accepted step: its shift v . s and the
change of the time gradient (lin + lambda)^T dpsi/dt along it, with the multipliers lambda of the
penalised rows of the subproblem that proposed the step (the usual SQP choice; Nocedal & Wright,
Numerical Optimization, 2nd ed., Sec. 18.3). A pair of negative curvature leaves the model linear
(b = 0). Replans without a coast have no shift to model.

The whole (t2f, t3f) block (a damped BFGS matrix) measured the same on the warm faults. The model
is used from close guesses only (:class:`.iteration.Search`): from a cold guess the linear model's
long time steps are what find the better coast, and with the curvature 18 of 151 cold A plans
ended 0.05-0.50 kg lighter (docs/method.md, "The trust region and the step").
"""

from __future__ import annotations

import numpy as np

SHIFT = np.array([1.0, 1.0]) / np.sqrt(2.0)  # the burn moved whole: t2f and t3f together


class TimeCurvature:
    """b (nondimensional merit per nondimensional time squared) of one replan's iterations."""

    def __init__(self, has_coast: bool, min_shift: float, mostly_shift: float, enabled: bool = True):
        """``min_shift``: the smallest move of the burn (nd, the mean of its start's and end's)
        whose pair counts. Along a step that barely moves the times the change of their gradient
        is the thrust directions' doing (plans decided D: curvatures of 1e16). ``mostly_shift``
        (solver.yaml ``time_curvature_shift``): a pair counts only when its time step is mostly a
        shift, |v . s| at least this fraction of |s| (the secant along v is otherwise the
        cross-curvature with the burn's length as much as along v)."""
        self.enabled = enabled and has_coast
        self.min_shift, self.mostly_shift = min_shift, mostly_shift
        self.b = 0.0
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def hessian(self) -> np.ndarray | None:
        """b v v^T for the next subproblem, or None (off, no coast, or no curvature seen)."""
        return self.b * np.outer(SHIFT, SHIFT) if self.enabled and self.b > 0.0 else None

    def step_accepted(self, times: np.ndarray, D_times: np.ndarray, multipliers: np.ndarray) -> None:
        """A step was accepted from an iterate with these times, where the terminal Jacobian's
        time columns were ``D_times`` [rows, times] and the subproblem's row multipliers (the
        linear costs included) ``multipliers`` [rows]: the secant pair is taken at the next iterate."""
        if self.enabled:
            self._pending = (times.copy(), D_times.copy(), multipliers.copy())

    def observe(self, times: np.ndarray, D_times: np.ndarray) -> None:
        """The new iterate's times and Jacobian time columns: b from the pair of the last accepted
        step (none after a rejection: the iterate did not move). A pair that says nothing of the
        curvature along v (a step too small, or not mostly a shift) keeps the b there is: setting
        it back to 0 there was measured too (2 650 instead of 2 628 iterations on `evaluate --seed
        2`'s 1 000 warm faults, fault 187's D plan 49 instead of 28), though a b too large is then
        corrected only by a later step long enough to count."""
        if self._pending is None:
            return
        t0, D0, lam = self._pending
        self._pending = None
        step = times - t0
        along = float(SHIFT @ step)
        if abs(along) / np.sqrt(2.0) < self.min_shift or abs(along) < self.mostly_shift * float(np.linalg.norm(step)):
            return
        self.b = max(float(SHIFT @ (lam @ (D_times - D0))) / along, 0.0)
