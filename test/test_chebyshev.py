"""CGL nodes and the MCPI integration operators (eq. 20-25) are exact where they claim to be."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import chebyshev as C

from mav_replan_ros.core.mcpi.chebyshev import barycentric, cgl_nodes, cheb_ops, values_to_coefficients


def test_nodes_are_cgl():
    tau = cgl_nodes(8)
    assert tau[0] == -1.0 and tau[-1] == pytest.approx(1.0)
    assert np.all(np.diff(tau) > 0)
    np.testing.assert_allclose(tau, -np.cos(np.pi * np.arange(9) / 8))


def test_coefficients_reproduce_node_values():
    n = 12
    tau = cgl_nodes(n)
    f = np.exp(tau) * np.sin(3 * tau)
    a = values_to_coefficients(n) @ f
    np.testing.assert_allclose(C.chebval(tau, a), f, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from([4, 7, 16, 100]), seed=st.integers(0, 2**31 - 1), deg_gap=st.integers(0, 3))
def test_integration_exact_up_to_degree_n(n, seed, deg_gap):
    """Q integrates every polynomial of degree <= N exactly (from -1); Q2 = Q Q integrates twice
    exactly up to degree N - 1 (the first integral has degree N + 1)."""
    rng = np.random.default_rng(seed)
    deg = max(n - deg_gap, 0)
    c = rng.standard_normal(deg + 1)
    ops = cheb_ops(n)
    tau = ops.tau
    f = C.chebval(tau, c)
    F = C.chebint(c, lbnd=-1.0)
    F2 = C.chebint(c, m=2, lbnd=-1.0)
    np.testing.assert_allclose(ops.Q @ f, C.chebval(tau, F), atol=1e-11 * max(1, np.abs(c).sum()))
    if deg <= n - 1:
        np.testing.assert_allclose(ops.Q2 @ f, C.chebval(tau, F2), atol=1e-11 * max(1, np.abs(c).sum()))


def test_integration_not_exact_beyond_degree_n():
    """The claim is sharp: a degree N+2 integrand is no longer integrated exactly."""
    n = 6
    ops = cheb_ops(n)
    c = np.zeros(n + 3)
    c[-1] = 1.0  # T_{N+2}
    f = C.chebval(ops.tau, c)
    exact = C.chebval(ops.tau, C.chebint(c, lbnd=-1.0))
    assert np.max(np.abs(ops.Q @ f - exact)) > 1e-3


def test_spectral_accuracy_on_smooth_function():
    ops = cheb_ops(30)
    f = np.cos(2 * ops.tau)
    np.testing.assert_allclose(ops.Q @ f, (np.sin(2 * ops.tau) - np.sin(-2)) / 2, atol=1e-14)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_barycentric_interpolation_exact_on_polynomials(seed):
    rng = np.random.default_rng(seed)
    ops = cheb_ops(10)
    c = rng.standard_normal((11, 3))
    vals = np.stack([C.chebval(ops.tau, c[:, k]) for k in range(3)], axis=1)
    x = rng.uniform(-1, 1, 17)
    x[0] = ops.tau[3]  # a node exactly
    got = barycentric(ops.tau, ops.bary_w, vals, x)
    want = np.stack([C.chebval(x, c[:, k]) for k in range(3)], axis=1)
    np.testing.assert_allclose(got, want, atol=1e-10)
