"""The candidate step of one SCP iteration: kept feasible, corrected, tested for convergence."""

from __future__ import annotations

import numpy as np

from ..config.params import Tolerances
from ..model.dynamics import Scaling
from .layout import Layout
from .slew import Slew
from .trajectory import Trajectory


def project(
    lay: Layout,
    zc: np.ndarray,
    z: np.ndarray,
    radii: np.ndarray,
    t2_min: float,
    burn_cap: float,
    slew: Slew | None = None,
) -> np.ndarray:
    """Clip a (possibly inexact) subproblem answer into the trust box, the unit balls, the slew
    box (:mod:`.slew`) and the phase-time constraints, so every iterate is feasible for the next
    subproblem."""
    slew = slew or Slew.none()
    out = np.clip(zc, *slew.bounds(z, radii))
    u = out[lay.u].reshape(-1, 3)
    n = np.linalg.norm(u, axis=1, keepdims=True)
    out[lay.u] = (u / np.maximum(n, 1.0)).ravel()
    out = slew.clamp(out)
    t2 = 0.0  # the burn's start without a coast
    if lay.t2 is not None:
        t2 = max(out[lay.t2], t2_min)
        out[lay.t2] = t2
    out[lay.t3] = min(max(out[lay.t3], t2), t2 + burn_cap)
    return out


def second_order_correction(
    lay: Layout, D: np.ndarray, z: np.ndarray, phi: np.ndarray, t2_min: float
) -> np.ndarray | None:
    """One Gauss-Newton step on the active terminal rows (D, phi: theirs only), tangent to
    |u_j| = 1, then |u_j| := 1 (the Maratos-effect correction).

    D is the previous iterate's Jacobian, as in a classical second-order correction. Times move
    only together (t2 and t3 by the same amount), so the burn length, often at its propellant
    bound, is kept; without a coast that leaves them fixed. Returns the corrected Lambda, or None
    where the step is undefined.
    """
    nbn = lay.nb * lay.n1
    u = z[lay.u].reshape(nbn, 3)
    un = np.linalg.norm(u, axis=1, keepdims=True)
    uhat = u / un
    Du = D[:, lay.u].reshape(-1, nbn, 3)
    Du = Du - np.einsum("rjk,jk->rj", Du, uhat)[:, :, None] * uhat[None]  # tangent projection
    cols = [Du.reshape(len(D), -1)]
    if lay.t2 is not None:
        cols.append((D[:, lay.t2] + D[:, lay.t3])[:, None])
    Dc = np.concatenate(cols, axis=1)
    try:
        step = -Dc.T @ np.linalg.solve(Dc @ Dc.T, phi)
    except np.linalg.LinAlgError:
        return None
    zc = z.copy()
    uc = u + step[: 3 * nbn].reshape(nbn, 3)
    zc[lay.u] = (uc / np.linalg.norm(uc, axis=1, keepdims=True) * np.minimum(un, 1.0)).ravel()
    if lay.t2 is not None:
        zc[lay.times] += max(step[-1], t2_min - zc[lay.t2])  # keep the coast non-negative
    return zc


def small_step(lay: Layout, tol: Tolerances, sc: Scaling, a: Trajectory, b: Trajectory, step: np.ndarray) -> bool:
    """Paper's convergence test: node states, controls and times all moved less than tolerance."""
    if np.max(np.abs(step[lay.u])) > tol.control:
        return False
    if np.max(np.abs(step[lay.times])) * sc.time > tol.time:
        return False
    for pa, pb in zip(a.phases, b.phases):
        if np.max(np.abs(pa.r - pb.r)) * sc.length > tol.position:
            return False
        if np.max(np.abs(pa.v - pb.v)) * sc.speed > tol.velocity:
            return False
        if np.max(np.abs(pa.m - pb.m)) * sc.mass > tol.mass:
            return False
    return True
