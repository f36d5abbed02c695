"""The thrust-sphere curvature correction of the SCP's model (a step-size control, like the trust
region of :mod:`.trust_region`).

The subproblem relaxes |u_j| = 1 to the cone |u_j| <= 1 (eq. 14). Where the merit's gradient at
node j has a radial part of size lambda_j (more thrust helps; lambda_j is the cone's multiplier)
and a tangential part g_j, the linear model's best point on the ball turns u_j by tan(theta) =
|g_j| / lambda_j: the ball lends the model a curvature lambda_j along the sphere. Where the true
merit is flatter along the sphere than that, the step falls short and the ratio of actual to
predicted reduction exceeds 1. On the P2 rescues of the C faults (highest circular orbit, a
linear objective) it stayed at 1.4-1.9 for tens of iterations while each step's gain shrank by a
factor 0.86: a crawl of ~0.3 km of altitude per iteration.

The correction adds c_j (uhat_j . u_j - 1), c_j = alpha lambda_j, to the subproblem's objective
and to the model's merit. On the sphere it is -c_j (1 - cos theta): the model's curvature along
the sphere becomes (1 - alpha) lambda_j; inside the ball it still prices lost thrust at
(1 - alpha) lambda_j per unit, so the plan stays at full thrust. alpha follows the ratio of the
steps that stayed inside the u trust radius: for a quadratic model whose step is its own
minimiser, the ratio is 2 - c_true / c_model, so 1 - alpha_new = (1 - alpha)(2 - ratio); a
rejected step halves alpha. lambda_j is the previous subproblem's multiplier, with that
subproblem's own correction added back.

alpha is capped at ``solver.yaml curvature_correction``: the multipliers lag by one iteration, and
where the gradient falls between iterations a large alpha turns the model's curvature negative
(the step runs to the trust radius on no gain). On 20 C faults, a cap of 0.5 ended rescues up to
0.8 km below their orbit; 0.3 kept every one within 0.03 km, with 18 % fewer iterations.
"""

from __future__ import annotations

import numpy as np


class CurvatureCorrection:
    """alpha and the per-node radial multipliers lambda_j of one replan's iterations."""

    def __init__(self, alpha_max: float):
        self.alpha_max = alpha_max
        self.alpha = 0.0
        self._lam: np.ndarray | None = None  # lambda_j of the last usable subproblem
        self._used: np.ndarray | None = None  # the weights c_j the last subproblem was given

    @property
    def multipliers(self) -> np.ndarray | None:
        """lambda_j of the last usable subproblem, its own correction added back (None before the first)."""
        return self._lam

    def weights(self) -> np.ndarray | None:
        """c_j for the next subproblem, or None (no correction: off, no multipliers yet, alpha 0)."""
        self._used = self.alpha * self._lam if (self.alpha > 0.0 and self._lam is not None) else None
        return self._used

    def observe(self, cone_multipliers: np.ndarray) -> None:
        """The answered subproblem's cone multipliers: lambda_j, its own correction added back."""
        lam = np.maximum(cone_multipliers, 0.0)
        self._lam = lam + self._used if self._used is not None else lam

    def adapt(self, ratio: float, accepted: bool, u_inside: bool) -> None:
        """After the ratio test: halve alpha on a rejected step; follow the ratio of an accepted
        step that stayed inside the u radius (one cut by the radius says nothing of curvature)."""
        if not accepted:
            self.alpha *= 0.5
        elif u_inside:
            self.alpha = float(np.clip(1.0 - (1.0 - self.alpha) * (2.0 - ratio), 0.0, self.alpha_max))
