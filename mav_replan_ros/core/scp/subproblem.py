"""The convex subproblem of one SCP iteration (eq. 27, 29-31), solved with Clarabel.

    minimise   time_cost (t3f - t2f) + sum_i s_i + c^T D dLambda + roughness
               + 1/2 rho |Lambda - Lambda^k|^2 - eps_r sum_j uhat_j . u_j
    subject to the rows of :class:`.layout.Layout`

The sparsity pattern is fixed for a replan: :class:`Subproblem` builds A, b, q, P and the cones
once, and each iteration only rewrites their data (the dense w D block of A, the right-hand sides,
the proximal diagonal of P and q) and hands it to Clarabel's ``update``.

Replans without an ascent (from the coast or the stage-2 burn) refine each Clarabel solve
iteratively and push |u| onto the sphere harder (solver.yaml ``late_radial_reward``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from ..config.params import SolverParams
from .layout import Layout
from .slew import Slew
from .terminal import TerminalSpec

Status = clarabel.SolverStatus
OK_STATUSES = frozenset({Status.Solved, Status.AlmostSolved})
# Inexact answers whose x is still worth a look: the ratio test on the true (propagated) merit
# decides whether the step is taken, so a poor x can only cost an iteration.
INEXACT_STATUSES = frozenset({Status.InsufficientProgress, Status.MaxIterations})


@dataclass(frozen=True)
class ConicAnswer:
    """What one subproblem solve returned: Clarabel's status, x, its iteration count and time."""

    status: clarabel.SolverStatus
    x: np.ndarray
    iterations: int
    solve_s: float
    cone_multipliers: np.ndarray  # each node's |u_j| <= 1 multiplier (the cone's first dual entry)
    row_multipliers: (
        np.ndarray
    )  # each terminal row's multiplier: its linear cost, and w_i (z+ - z-) of its slack rows if penalised

    @property
    def name(self) -> str:
        """The status as a plain name ("Solved", "MaxIterations", ...) for reports."""
        return str(self.status).split(".")[-1]

    @property
    def usable(self) -> bool:
        """Solved or inexact, and a finite x in every case (the ratio test then judges the step)."""
        return self.status in OK_STATUSES | INEXACT_STATUSES and bool(np.all(np.isfinite(self.x)))


def _slack_entries(lay: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """+w D x - s <= ..., -w D x - s <= ... (one pair per penalised function): the dense w D
    part's (rows, cols), whose values each iteration refreshes, and the slack column's triplet."""
    r0, npen, nc = lay.slack_rows.start, lay.npen, lay.nc
    dense_r = r0 + np.repeat(np.arange(2 * npen), nc)
    dense_c = np.tile(np.arange(nc), 2 * npen)
    sr = np.arange(2 * npen)
    return dense_r, dense_c, r0 + sr, lay.slacks.start + (sr % npen), -np.ones(2 * npen)


def _trust_entries(lay: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x <= xk + d ; -x <= -(xk - d) on the controls."""
    r0, idx = lay.trust_rows.start, np.arange(lay.nc)
    return (
        np.concatenate([r0 + idx, r0 + lay.nc + idx]),
        np.concatenate([idx, idx]),
        np.concatenate([np.ones(lay.nc), -np.ones(lay.nc)]),
    )


def _timing_entries(lay: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """-t2 <= -t2_min; t2 - t3 <= 0; t3 - t2 <= burn cap (without a coast t2 = 0: -t3 <= 0; t3 <= burn cap)."""
    r, i2, i3 = lay.timing_rows.start, lay.t2, lay.t3
    if i2 is None:
        return np.array([r, r + 1]), np.array([i3, i3]), np.array([-1.0, 1.0])
    return (
        np.array([r, r + 1, r + 1, r + 2, r + 2]),
        np.array([i2, i2, i3, i2, i3]),
        np.array([-1.0, 1.0, -1.0, -1.0, 1.0]),
    )


def _soc_entries(lay: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cone j holds (1, u_j): rows (0, -I) on u_j, with b = (1, 0, 0, 0) (see :func:`_constant_b`)."""
    j = np.arange(lay.nb * lay.n1)
    rows = (lay.soc_rows.start + 4 * j[:, None] + 1 + np.arange(3)[None, :]).ravel()
    cols = (3 * j[:, None] + np.arange(3)[None, :]).ravel()
    return rows, cols, -np.ones(rows.size)


def constraint_matrix(lay: Layout) -> tuple[sp.csc_matrix, np.ndarray]:
    """A with the constant entries in place (ones where w D goes) and the CSC slots of the w D
    block, in row-major order of that block."""
    dense_r, dense_c, *slack = _slack_entries(lay)
    blocks = [
        (dense_r, dense_c, np.ones(dense_r.size)),
        tuple(slack),
        _trust_entries(lay),
        _timing_entries(lay),
        _soc_entries(lay),
    ]
    rows, cols, vals = (np.concatenate(x) for x in zip(*blocks))
    order = np.arange(rows.size, dtype=float)
    perm = sp.csc_matrix((order, (rows, cols)), shape=(lay.m, lay.nx))
    perm.sort_indices()
    pos = perm.data.astype(np.int64)  # CSC slot k holds COO entry pos[k]
    A = sp.csc_matrix((vals[pos], perm.indices.copy(), perm.indptr.copy()), shape=(lay.m, lay.nx))
    slot = np.empty_like(pos)
    slot[pos] = np.arange(pos.size)
    return A, slot[: dense_r.size]


def _slot(M: sp.csc_matrix, i: int, j: int) -> int:
    """The index in ``M.data`` of entry (i, j), structurally present (sorted indices)."""
    lo, hi = M.indptr[j], M.indptr[j + 1]
    k = lo + int(np.searchsorted(M.indices[lo:hi], i))
    assert k < hi and M.indices[k] == i, f"P has no entry ({i}, {j})"
    return k


def _constant_b(lay: Layout) -> np.ndarray:
    b = np.zeros(lay.m)
    b[lay.soc_rows.start + 4 * np.arange(lay.nb * lay.n1)] = 1.0
    return b


def _settings(sol: SolverParams, time_limit: float, refinement: bool) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.presolve_enable = False
    st.input_sparse_dropzeros = False
    st.max_iter = 100
    # Measured on the subproblems of the four cases: refinement doubles the time of each
    # solve (12 ms -> 5 ms without) and moves the objective by ~1e-8 relative.
    st.iterative_refinement_enable = refinement
    st.time_limit = max(time_limit, 1e-3)
    tol = sol.conic_tol  # solver.yaml clarabel.tol: why 1e-5
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = tol
    st.tol_ktratio = max(st.tol_ktratio, tol * 100)
    return st


class SubproblemStructure:
    """What every subproblem of one layout and problem shares: the sparsity pattern of A and P
    with their constant entries, the constant parts of b and q, the cones and the settings. Built
    once per solver and phase structure (:meth:`.solver.SJTRSolver.structure_for`); each replan's
    :class:`Subproblem` copies the arrays it rewrites.

    From the stage-1 burn with solver.yaml's refinement and radial reward, without an ascent
    refined, with ``late_radial_reward`` (the measurements are in solver.yaml)."""

    def __init__(self, layout: Layout, spec: TerminalSpec, sol: SolverParams, smoothing: sp.csc_matrix):
        lay = self.layout = layout
        late = layout.u1 is None  # no ascent: the late settings
        self.spec = spec
        self.refinement = late or sol.iterative_refinement
        self.radial_reward = sol.late_radial_reward if late else sol.radial_reward
        self.sol, self.smoothing = sol, smoothing
        self.pen = spec.penalised
        self.w = spec.weights[self.pen]
        self.lin = np.where(self.pen, 0.0, spec.linear)
        self.A, self.dense_slots = constraint_matrix(lay)
        self.b = _constant_b(lay)
        self.q = np.zeros(lay.nx)  # time cost and slacks; the rest is per iteration
        if lay.t2 is not None:
            self.q[lay.t2] = -spec.time_cost
        self.q[lay.t3] = spec.time_cost
        self.q[lay.slacks] = 1.0
        self.cones = [clarabel.NonnegativeConeT(lay.n_nonneg)] + [clarabel.SecondOrderConeT(4)] * (lay.nb * lay.n1)
        # the diagonal and the times' block (the time curvature's) are structurally present
        times = np.arange(lay.nx)[lay.times]
        placeholder = sp.eye(lay.nx) + sp.csc_matrix(
            (np.ones(times.size**2), (np.repeat(times, times.size), np.tile(times, times.size))), shape=(lay.nx, lay.nx)
        )
        self.P = sp.triu(smoothing + placeholder, format="csc")
        self.P.sort_indices()
        P = self.P
        self.diag_slots = np.array([_slot(P, j, j) for j in range(lay.nx)])
        # the upper triangle of the times' block, row-major: (t2, t2), (t2, t3), (t3, t3) with a
        # coast; its P slots and the entries of the times' own (nt x nt) block they take
        pairs = [(a, b) for a in range(times.size) for b in range(a, times.size)]
        self.time_slots = np.array([_slot(P, times[a], times[b]) for a, b in pairs])
        self.time_entries = tuple(np.array(ix) for ix in zip(*pairs))
        self.P_base = P.data.copy()
        self.P_base[self.diag_slots] -= 1.0
        self.P_base[self.time_slots] -= 1.0  # the smoothing's own entries remain (it has none on the times)


class Subproblem:
    """The subproblem of one replan: refreshed and solved per iteration, on a shared
    :class:`SubproblemStructure`. Clarabel is set up on the first solve and updated in place.
    ``slew``: the replan's slew box (:mod:`.slew`), which cuts the trust rows."""

    def __init__(self, structure: SubproblemStructure, slew: Slew | None = None):
        st = self.structure = structure
        self.slew = slew or Slew.none()
        self.layout, self.sol, self.smoothing = st.layout, st.sol, st.smoothing
        self.refinement, self.radial_reward = st.refinement, st.radial_reward
        self.pen, self.w, self.lin, self.q = st.pen, st.w, st.lin, st.q
        self.dense_slots, self.diag_slots, self.P_base, self.cones = st.dense_slots, st.diag_slots, st.P_base, st.cones
        self.time_slots, self.time_entries = st.time_slots, st.time_entries
        self.A, self.b, self.P = st.A.copy(), st.b.copy(), st.P.copy()  # the arrays each iteration rewrites
        self.q_it = self.q.copy()
        self.curvature: np.ndarray | None = None  # c_j of this iteration's curvature correction (merit units)
        self.time_hessian: np.ndarray | None = None  # B of this iteration's time curvature (merit units per nd time^2)
        self.time_centre = np.zeros(structure.layout.nt)  # the iterate's times
        self.uhat = np.zeros((structure.layout.nb * structure.layout.n1, 3))  # the iterate's directions
        self._solver: clarabel.DefaultSolver | None = None

    def refresh(
        self,
        D: np.ndarray,
        phi: np.ndarray,
        z: np.ndarray,
        radii: np.ndarray,
        t2_min: float,
        burn_cap: float,
        prox_u: float,
        prox_t: float,
        curvature: np.ndarray | None = None,
        time_hessian: np.ndarray | None = None,
    ) -> None:
        """The data at iterate z = Lambda^k: psi^k = phi, d psi / d Lambda = D, trust box radii,
        phase-time bounds, the proximal weights on u and on the times (the trust rows hold the
        trust box cut to the slew box), the curvature
        correction's c_j (:mod:`.curvature`; None: none) and the time curvature B
        (:mod:`.time_curvature`: 1/2 dt^T B dt; None: none)."""
        lay, pen, w = self.layout, self.pen, self.w
        wD = w[:, None] * D[pen]
        self.A.data[self.dense_slots] = np.concatenate([wD, -wD]).ravel()
        c0 = w * (D[pen] @ z - phi[pen])
        self.b[lay.slack_rows] = np.concatenate([c0, -c0])
        lo, hi = self.slew.bounds(z, radii)
        self.b[lay.trust_rows] = np.concatenate([hi, -lo])
        self.b[lay.timing_rows] = lay.timing_b(t2_min, burn_cap)
        prox = np.zeros(lay.nx)
        prox[lay.u] = prox_u
        prox[lay.times] = prox_t
        self.P.data[:] = self.P_base
        self.P.data[self.diag_slots] += prox
        self.time_hessian, self.time_centre = time_hessian, z[lay.times].copy()
        if time_hessian is not None:
            self.P.data[self.time_slots] += time_hessian[self.time_entries]
        q_lin = np.zeros(lay.nx)
        q_lin[lay.controls] = self.lin @ D  # linear terminal costs (P2's -a_f)
        # linear term: the proximal part is centred on the iterate, the smoothing part is not
        self.q_it = self.q + q_lin - prox * np.concatenate([z, np.zeros(lay.npen)])
        if time_hessian is not None:  # 1/2 (t - t^k)^T B (t - t^k): centred on the iterate too
            self.q_it[lay.times] -= time_hessian @ self.time_centre
        uh = z[lay.u].reshape(-1, 3)
        self.uhat = uh / np.maximum(np.linalg.norm(uh, axis=1, keepdims=True), 1e-9)
        # -eps uhat_j . u_j: no pull along the sphere at u = uhat, only outward onto it
        self.q_it[lay.u] -= self.radial_reward * self.uhat.ravel()
        self.curvature = curvature
        if curvature is not None:  # + c_j uhat_j . u_j (its constant -c_j is in model_merit)
            self.q_it[lay.u] += (curvature[:, None] * self.uhat).ravel()

    def solve(self, time_left: float) -> ConicAnswer:
        """Solve with the refreshed data; the Clarabel solver is set up on the first call (its
        time limit is what is then left of the budget) and updated in place afterwards."""
        if self._solver is None:
            self._solver = clarabel.DefaultSolver(
                self.P, self.q_it, self.A, self.b, self.cones, _settings(self.sol, time_left, self.refinement)
            )
        else:
            self._solver.update(P=self.P.data, q=self.q_it, A=self.A.data, b=self.b)
        ts = time.perf_counter()
        res = self._solver.solve()
        lay = self.layout
        dual = np.asarray(res.z)
        cones = dual[lay.soc_rows.start + 4 * np.arange(lay.nb * lay.n1)]
        slack = dual[lay.slack_rows]
        rows = self.lin.copy()
        rows[self.pen] += self.w * (slack[: lay.npen] - slack[lay.npen :])
        return ConicAnswer(res.status, np.asarray(res.x), res.iterations, time.perf_counter() - ts, cones, rows)

    def correction_gain(self, x: np.ndarray) -> float:
        """What the curvature correction's term lowers the model's merit by at answer x
        (-sum_j c_j (uhat_j . u_j - 1) >= 0; 0 without a correction)."""
        if self.curvature is None:
            return 0.0
        u = x[self.layout.u].reshape(-1, 3)
        return -float(self.curvature @ (np.einsum("jk,jk->j", self.uhat, u) - 1.0))

    def model_merit(self, x: np.ndarray, phi_model: np.ndarray) -> float:
        """The model's merit at answer x, with phi_model = phi + D (z_new - z): the linear part
        plus the (exact, quadratic) smoothing, the curvature correction and the time curvature;
        the proximal and radial terms are no part of it."""
        m = float(self.q @ x + self.lin @ phi_model + 0.5 * x @ (self.smoothing @ x))
        if self.time_hessian is not None:
            dt = x[self.layout.times] - self.time_centre
            m += 0.5 * float(dt @ self.time_hessian @ dt)
        return m - self.correction_gain(x)
