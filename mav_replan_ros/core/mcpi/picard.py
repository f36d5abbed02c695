"""One flight phase by modified Chebyshev-Picard iteration, and its exact sensitivities.

A phase starts at (r0, v0, m0), lasts 2h (h = (t_f - t_0)/2), burns with constant ``thrust`` and
mass flow ``mdot`` (so m(tau) = m0 - mdot h (tau + 1) is known in closed form) and is steered by
node controls U [N+1, 3]. The node states solve the discrete Picard fixed point (eq. 24-26):

    V = v0 + h Q G(X, U)
    R = r0 + h (tau + 1) v0 + h^2 Q2 G(X, U)

iterated from a guess until it stops changing (eq. 18-19). Sensitivities of the terminal (r, v) with
respect to r0, v0, m0, U and h come from the implicit-function theorem on that fixed point: with
S = dG the force perturbation, S = K^{-1} c where K = I - (Gr h^2 Q2 + Gv h Q) is [3(N+1)]^2 and c
collects the direct effects; one adjoint solve K^T L = W^T (six right-hand sides) gives all of them.
``frozen=True`` drops dG/dX (K = I), the linearisation the paper's MCPI form suggests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..model.dynamics import Model, accel, accel_jacobians
from .chebyshev import ChebOps


class PicardDivergence(RuntimeError):
    """The Picard iteration did not converge (phase too long or state unphysical)."""


@dataclass
class PhaseSolution:
    """Node states of one phase: r, v, u [N+1, 3]; m [N+1]; h half-duration; g the forces."""

    r: np.ndarray
    v: np.ndarray
    m: np.ndarray
    u: np.ndarray
    h: float
    g: np.ndarray
    thrust: float
    mdot: float
    picard_iterations: int

    @property
    def final(self) -> np.ndarray:
        return np.concatenate([self.r[-1], self.v[-1], [self.m[-1]]])


@dataclass
class PhaseSensitivity:
    """d(r_f, v_f) [6] with respect to: x0 = (r0, v0) [6, 6], m0 [6], U [6, N+1, 3], h [6]."""

    dx0: np.ndarray
    dm0: np.ndarray
    du: np.ndarray
    dh: np.ndarray


def propagate_phase(
    ops: ChebOps,
    model: Model,
    r0: np.ndarray,
    v0: np.ndarray,
    m0: float,
    u: np.ndarray,
    h: float,
    thrust: float,
    mdot: float,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
    tol: float = 1e-12,
    max_iter: int = 200,
) -> PhaseSolution:
    """Solve the discrete Picard fixed point of one phase (eq. 24-26).

    R and V are iterated as one stacked [2(N+1), 3] array X = B + [h^2 Q2; h Q] G(X): one
    product and one convergence test per sweep. The thrust term (eta T / m) u is the same in
    every sweep (m is known in closed form) and is computed once.
    """
    tau1 = ops.tau + 1.0
    n1 = len(tau1)
    m = m0 - mdot * h * tau1
    if np.any(m <= 0.0):
        raise PicardDivergence("mass becomes non-positive within the phase")
    base = np.concatenate([r0[None, :] + h * tau1[:, None] * v0[None, :], np.broadcast_to(v0, (n1, 3))])
    x = base.copy() if guess is None else np.concatenate(guess)
    QQ = np.concatenate([h * h * ops.Q2, h * ops.Q])
    a_thrust = (thrust / m)[:, None] * u if thrust else None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _picard(model, u, h, thrust, mdot, m, x, base, QQ, a_thrust, tol, max_iter)


def _forces(model: Model, x: np.ndarray, m: np.ndarray, a_thrust: np.ndarray | None) -> np.ndarray:
    """G at the stacked node states x = [R; V]: gravity and drag, plus the fixed thrust term."""
    n1 = len(m)
    g = accel(model, x[:n1], x[n1:], None, m, 0.0)
    return g if a_thrust is None else g + a_thrust


def _picard(model, u, h, thrust, mdot, m, x, base, QQ, a_thrust, tol, max_iter) -> PhaseSolution:
    n1 = len(m)
    err = np.inf
    for it in range(1, max_iter + 1):
        x_new = base + QQ @ _forces(model, x, m, a_thrust)
        err = float(np.max(np.abs(x_new - x)))
        x = x_new
        if not math.isfinite(err):
            break
        if err < tol:
            return PhaseSolution(x[:n1], x[n1:], m, u, h, _forces(model, x, m, a_thrust), thrust, mdot, it)
    raise PicardDivergence(f"Picard iteration did not converge in {max_iter} sweeps (last change {err:.3g})")


def phase_sensitivity(ops: ChebOps, model: Model, ph: PhaseSolution, frozen: bool = False) -> PhaseSensitivity:
    """Exact derivatives of the converged discrete terminal state (see module docstring)."""
    n1 = len(ops.tau)
    h = ph.h
    tau1 = ops.tau + 1.0
    Gr, Gv, Gm, Gu = accel_jacobians(model, ph.r, ph.v, ph.u, ph.m, ph.thrust)
    hQ = h * ops.Q
    h2Q2 = h * h * ops.Q2
    # Adjoint: L [N+1, 3, 6] with K^T L = W^T; W picks r_N = ... + h^2 Q2[N] S and v_N = ... + h Q[N] S.
    W = np.zeros((6, n1, 3))
    eye = np.eye(3)
    W[0:3] = h2Q2[-1][None, :, None] * eye[:, None, :]
    W[3:6] = hQ[-1][None, :, None] * eye[:, None, :]
    Wt = W.reshape(6, 3 * n1).T
    L = (Wt if frozen else _adjoint(Gr, Gv, h2Q2, hQ, W)).reshape(n1, 3, 6)  # [node j, component a, output o]

    # Direct parts, then L^T c for each source c_j (force perturbations at node j).
    dx0 = np.zeros((6, 6))
    dx0[0:3, 0:3] = eye
    dx0[0:3, 3:6] = 2.0 * h * eye
    dx0[3:6, 3:6] = eye
    dx0[:, 0:3] += np.einsum("jao,jab->ob", L, Gr)
    cv = Gr * (h * tau1)[:, None, None] + Gv
    dx0[:, 3:6] += np.einsum("jao,jab->ob", L, cv)

    dm0 = np.einsum("jao,ja->o", L, Gm)

    du = np.einsum("jbo,j->ojb", L, Gu) if ph.thrust else np.zeros((6, n1, 3))

    Qg = ops.Q @ ph.g
    Q2g = ops.Q2 @ ph.g
    v0 = ph.v[0]
    ch = (
        np.einsum("jab,jb->ja", Gr, tau1[:, None] * v0[None, :] + 2.0 * h * Q2g)
        + np.einsum("jab,jb->ja", Gv, Qg)
        - Gm * (ph.mdot * tau1)[:, None]
    )
    dh = np.einsum("jao,ja->o", L, ch)
    dh[0:3] += 2.0 * v0 + 2.0 * h * Q2g[-1]
    dh[3:6] += Qg[-1]
    return PhaseSensitivity(dx0=dx0, dm0=dm0, du=du, dh=dh)


def _adjoint(Gr, Gv, h2Q2, hQ, W, tol: float = 1e-13, max_iter: int = 60) -> np.ndarray:
    """Solve K^T L = W^T with K = I - M, M = Gr (h^2 Q2 x I) + Gv (h Q x I), [3(N+1), 6].

    M is the derivative of the Picard map, a contraction wherever the Picard iteration converges,
    so L = W^T + M^T L converges at the same rate; each sweep costs two [N+1]^2 x 18 products
    instead of a dense factorisation. Falls back to the dense solve if the sweep stalls.
    """
    n1 = Gr.shape[0]
    w = np.transpose(W, (1, 2, 0))  # [j, b, o]
    # (M^T L)[j, b, o] = sum_i (h2Q2[i, j] (Gr[i]^T L[i])[b, o] + hQ[i, j] (Gv[i]^T L[i])[b, o]):
    # both node products in one batched product, both sums in one [N+1, 2(N+1)] product
    GT = np.stack([Gr, Gv]).transpose(0, 1, 3, 2)  # [2, i, b, a]
    QT = np.concatenate([h2Q2.T, hQ.T], axis=1)
    L = w.copy()
    for _ in range(max_iter):
        L_new = w + (QT @ (GT @ L).reshape(2 * n1, 18)).reshape(n1, 3, 6)
        change = np.max(np.abs(L_new - L))
        L = L_new
        if change <= tol * max(1.0, np.max(np.abs(L))):
            return L.reshape(3 * n1, 6)
    M = np.einsum("iab,ij->iajb", Gr, h2Q2) + np.einsum("iab,ij->iajb", Gv, hQ)
    K = np.eye(3 * n1) - M.reshape(3 * n1, 3 * n1)
    return scipy.linalg.solve(K.T, W.reshape(6, 3 * n1).T, check_finite=False)
