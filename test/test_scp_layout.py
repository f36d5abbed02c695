"""The subproblem's layout: the structure and the per-iteration refresh agree on every row."""

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import case_fault

from mav_replan_ros.core.scp.guess import cold_guess
from mav_replan_ros.core.scp.layout import Layout
from mav_replan_ros.core.scp.problem import PhaseSetup
from mav_replan_ros.core.scp.subproblem import Subproblem
from mav_replan_ros.core.scp.trust_region import TrustRegion


def _span(block: slice) -> set[int]:
    return set(range(block.start, block.stop))


def test_row_blocks_are_disjoint_in_order_and_cover_the_rows():
    lay = Layout(n1=11, npen=5)
    rows: set[int] = set()
    end = 0
    for block in lay.row_blocks:
        assert block.start == end and block.stop > block.start
        assert not rows & _span(block)
        rows |= _span(block)
        end = block.stop
    assert rows == set(range(lay.m))
    assert lay.soc_rows.start == lay.n_nonneg and lay.soc_rows.stop == lay.m


def test_variable_slices_cover_x_and_pack_unpack_round_trip(rng):
    lay = Layout(n1=11, npen=3)
    assert (lay.u1.stop, lay.u3.start, lay.t2, lay.t3 + 1, lay.slacks.start, lay.slacks.stop) == (
        lay.nu,
        lay.nu,
        2 * lay.nu,
        lay.nc,
        lay.nc,
        lay.nx,
    )
    u1, u3 = rng.normal(size=(11, 3)), rng.normal(size=(11, 3))
    z = lay.pack(u1, u3, 1.5, 2.5)
    b1, b3, t2, t3 = lay.unpack(z)
    np.testing.assert_array_equal(b1, u1)
    np.testing.assert_array_equal(b3, u3)
    assert (t2, t3) == (1.5, 2.5)
    np.testing.assert_array_equal(lay.radii(0.1, 0.2)[lay.u], 0.1)
    np.testing.assert_array_equal(lay.radii(0.1, 0.2)[lay.times], 0.2)


@pytest.mark.parametrize(
    ("phases", "nb", "times"), [(("coast", "orbit"), 1, 2), (("orbit",), 1, 1), (("ascent", "coast", "orbit"), 2, 2)]
)
def test_the_layout_follows_the_phase_structure(rng, phases, nb, times):
    """u1 only with an ascent, t2 only with a coast; the cones and timing rows follow."""
    lay = Layout(n1=11, npen=5, phases=phases)
    assert (lay.nb, lay.nc, lay.nx) == (nb, nb * lay.nu + times, nb * lay.nu + times + 5)
    assert (lay.u1 is not None) == ("ascent" in phases) and (lay.t2 is not None) == ("coast" in phases)
    assert lay.u3 == slice((nb - 1) * lay.nu, nb * lay.nu) and lay.t3 == lay.nc - 1
    assert lay.soc_rows.stop - lay.soc_rows.start == 4 * nb * 11
    assert lay.timing_rows.stop - lay.timing_rows.start == len(lay.timing_b(0.5, 2.0)) == times + 1
    u1, u3 = rng.normal(size=(11, 3)), rng.normal(size=(11, 3))
    b1, b3, t2, t3 = lay.unpack(lay.pack(u1, u3, 1.5, 2.5))
    np.testing.assert_array_equal(b3, u3)
    assert t3 == 2.5 and t2 == (1.5 if lay.has_coast else 0.0)
    assert (b1 is None) == (lay.u1 is None)


@pytest.fixture(scope="module")
def linearised(cfg, solver):
    """A subproblem refreshed at the cold guess of case 2, with what it was refreshed from."""
    ps = PhaseSetup.build(cfg, case_fault(cfg, 2))
    g = cold_guess(ps, solver.ops)
    lay = solver.layout
    z = lay.pack(g.u1, g.u3, g.t2, g.t3)
    traj = solver.propagate(ps, g.u1, g.u3, g.t2, g.t3)
    D = solver.terminal_jacobian(ps, traj)
    sub = Subproblem(solver.structure_for(lay.phases))
    sub.b[: lay.n_nonneg] = np.nan  # the refresh must write every nonnegative row
    radii = TrustRegion(cfg.solver.trust, ps.scale.time, close=False).radii(lay)
    burn_cap = solver.spec.burn_cap(ps, cfg.solver.p4_burn_share)
    sub.refresh(D, traj.phi, z, radii, ps.t2_min, burn_cap, 1e-3, 0.0)
    return SimpleNamespace(sub=sub, lay=lay, ps=ps, z=z, traj=traj, D=D, radii=radii, burn_cap=burn_cap)


def test_each_block_of_a_touches_only_its_variables(linearised):
    lay = linearised.lay
    A = linearised.sub.A.tocsr()

    def columns(block):
        return set(A[block].indices.tolist())

    assert columns(lay.slack_rows) == set(range(lay.nx))
    assert columns(lay.trust_rows) == set(range(lay.nc))
    assert columns(lay.timing_rows) == {lay.t2, lay.t3}
    assert columns(lay.soc_rows) == set(range(2 * lay.nu))
    trust = A[lay.trust_rows][:, lay.controls].toarray()
    np.testing.assert_array_equal(trust, np.vstack([np.eye(lay.nc), -np.eye(lay.nc)]))


def test_refresh_writes_exactly_the_declared_rows(linearised):
    s, lay = linearised, linearised.lay
    b = s.sub.b
    assert np.all(np.isfinite(b))
    soc_b = np.zeros(lay.soc_rows.stop - lay.soc_rows.start)
    soc_b[::4] = 1.0
    np.testing.assert_array_equal(b[lay.soc_rows], soc_b)  # the cones' b is constant
    np.testing.assert_array_equal(b[lay.timing_rows], [-s.ps.t2_min, 0.0, s.burn_cap])
    np.testing.assert_array_equal(b[lay.trust_rows], np.concatenate([s.z + s.radii, -(s.z - s.radii)]))
    wD = s.sub.w[:, None] * s.D[s.sub.pen]
    A = s.sub.A.tocsr()
    np.testing.assert_array_equal(A[lay.slack_rows][:, lay.controls].toarray(), np.vstack([wD, -wD]))
    np.testing.assert_array_equal(A[lay.slack_rows][:, lay.slacks].toarray(), -np.vstack([np.eye(lay.npen)] * 2))


def test_the_answer_meets_the_rows_as_the_layout_names_them(linearised):
    """A row written into the wrong block would show here as a violated constraint."""
    s, lay = linearised, linearised.lay
    ans = s.sub.solve(5.0)
    assert ans.usable, ans.name
    x, tol = ans.x, 1e-6
    step = x[lay.controls] - s.z
    assert np.all(np.abs(step) <= s.radii + tol)
    assert np.all(np.linalg.norm(x[lay.u].reshape(-1, 3), axis=1) <= 1.0 + tol)
    assert x[lay.t2] >= s.ps.t2_min - tol and x[lay.t2] - tol <= x[lay.t3] <= x[lay.t2] + s.burn_cap + tol
    resid = np.abs(s.sub.w * (s.traj.phi[s.sub.pen] + s.D[s.sub.pen] @ step))
    assert np.all(x[lay.slacks] >= resid - 1e-5 * np.maximum(resid, 1.0))


def test_replans_share_the_structure_without_changing_it(cfg):
    """The subproblem structure is built once per phase structure and shared by every replan of
    a solver: a solve leaves it as it found it, and a solve after another gives what a fresh
    solver gives."""
    from mav_replan_ros.core.scp.solver import SJTRSolver

    shared, fresh = SJTRSolver(cfg), SJTRSolver(cfg)
    st = shared.structure_for(shared.layout.phases)
    before = (st.A.data.copy(), st.b.copy(), st.P.data.copy(), st.q.copy())
    shared.solve(case_fault(cfg, 2))
    a = shared.solve(case_fault(cfg, 1))
    assert shared.structure_for(shared.layout.phases) is st
    for x, y in zip(before, (st.A.data, st.b, st.P.data, st.q)):
        np.testing.assert_array_equal(x, y)
    b = fresh.solve(case_fault(cfg, 1))
    assert a.iterations == b.iterations
    np.testing.assert_array_equal(a.u1, b.u1)
    np.testing.assert_array_equal(a.u3, b.u3)
