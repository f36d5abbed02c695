"""Chebyshev-Gauss-Lobatto nodes and the MCPI integration operators (paper eq. 20-25).

The force function is represented by the degree-N Chebyshev interpolant through its values at
the N + 1 CGL nodes tau_j = -cos(j pi / N) (eq. 20-21). Integrating that series from -1 gives the
operator Q with  int_{-1}^{tau_n} g(s) ds = (Q @ G)[n]  for the node values G; Q is the paper's
R[n+1, .] . Y product (eq. 24), built here as eval(T_k(tau_n)) . chebint . values-to-coefficients.
Q is exact whenever g is a polynomial of degree <= N; Q2 = Q @ Q is the double integral of eq. 25.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial import chebyshev as C


def cgl_nodes(n: int) -> np.ndarray:
    """tau_j = -cos(j pi / N), j = 0..N, increasing from -1 to 1 (eq. 20). Shape [N+1]."""
    return -np.cos(np.pi * np.arange(n + 1) / n)


def values_to_coefficients(n: int) -> np.ndarray:
    """Y-like matrix: Chebyshev coefficients a_k (k = 0..N) of the interpolant through CGL values.

    a_k = (1 / c_k) sum_j z_j f_j T_k(tau_j), c_0 = c_N = N, c_k = N/2 otherwise, z_0 = z_N = 1/2
    (the discrete orthogonality used below eq. 21). Shape [N+1, N+1].
    """
    tau = cgl_nodes(n)
    k = np.arange(n + 1)
    t = np.cos(np.outer(k, np.arccos(np.clip(tau, -1.0, 1.0))))  # T_k(tau_j), [k, j]
    z = np.ones(n + 1)
    z[0] = z[-1] = 0.5
    c = np.full(n + 1, n / 2.0)
    c[0] = c[-1] = n
    return (t * z[None, :]) / c[:, None]


@dataclass(frozen=True)
class ChebOps:
    """Operators for one phase discretised with N + 1 CGL nodes.

    tau: [N+1] nodes.  Q: [N+1, N+1] single integral from -1.  Q2: [N+1, N+1] double integral.
    bary_w: [N+1] barycentric weights for interpolation between nodes.
    """

    n: int
    tau: np.ndarray
    Q: np.ndarray
    Q2: np.ndarray
    bary_w: np.ndarray


@lru_cache(maxsize=8)
def cheb_ops(n: int) -> ChebOps:
    """Build (and cache) the operators for N; cheap, and immutable once built."""
    tau = cgl_nodes(n)
    coeffs = values_to_coefficients(n)  # [N+1 coeff, N+1 values]
    integ = C.chebint(coeffs, lbnd=-1.0, axis=0)  # [N+2 coeff, N+1 values]
    Q = C.chebval(tau, integ).T  # chebval gives [values, nodes] -> [nodes, values]
    Q.setflags(write=False)
    Q2 = Q @ Q
    Q2.setflags(write=False)
    w = (-1.0) ** np.arange(n + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    tau.setflags(write=False)
    w.setflags(write=False)
    return ChebOps(n=n, tau=tau, Q=Q, Q2=Q2, bary_w=w)


def barycentric(nodes: np.ndarray, w: np.ndarray, values: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Second-form barycentric interpolation (exact at the nodes). values [N+1, ...] -> [M, ...]."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    diff = x[:, None] - nodes[None, :]
    exact = diff == 0.0
    on_node = exact.any()
    if on_node:
        diff[exact] = 1.0
    k = w[None, :] / diff
    flat = values.reshape(values.shape[0], -1)
    out = (k @ flat) / k.sum(axis=1, keepdims=True)
    if on_node:
        rows, cols = np.nonzero(exact)
        out[rows] = flat[cols]
    return out.reshape((x.size,) + values.shape[1:])
