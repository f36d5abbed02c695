"""The phases still to fly for one Lambda, their merit and its linearisation.

Propagation is MCPI per phase (eq. 24-26), chained ascent -> coast -> orbit burn from the replan
state (the phases already flown absent, see :mod:`.problem`); the terminal functions psi come from
the problem's :class:`TerminalSpec`; the merit is what the SCP minimises and its sensitivities
d psi / d Lambda are the exact chain rule through the phases (eq. 27-28).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..config.params import SolverParams
from ..mcpi.chebyshev import ChebOps
from ..mcpi.picard import PhaseSolution, phase_sensitivity, propagate_phase
from .layout import Layout
from .problem import PhaseSetup
from .terminal import TerminalSpec


@dataclass
class Trajectory:
    """The phases for one Lambda (nondimensional), the terminal functions psi and the merit."""

    phases: list[PhaseSolution]  # one per phase still to fly, in flight order
    phi: np.ndarray  # psi of the problem's TerminalSpec (for P5: phi of eq. 8-12)
    dphi_dx: np.ndarray
    merit: float


def throttle_loss(ops: ChebOps, traj: Trajectory) -> float:
    """The speed (nd) a trajectory loses to |u| < 1 against full thrust: the sum over its burns
    of h int (T/m)(1 - |u|) dtau by the CGL quadrature (eq. 24's last row of Q)."""
    loss = 0.0
    for p in traj.phases:
        if p.thrust:
            loss += p.h * float(ops.Q[-1] @ (p.thrust / p.m * (1.0 - np.linalg.norm(p.u, axis=1))))
    return loss


class TrajectoryModel:
    """Propagation, merit and terminal sensitivities for one discretisation and one problem."""

    def __init__(self, ops: ChebOps, spec: TerminalSpec, sol: SolverParams):
        self.ops, self.spec, self.sol = ops, spec, sol

    def propagate(self, ps: PhaseSetup, u1, u3, t2, t3, guesses=None) -> Trajectory:
        """The phases of ``ps.phases`` from the replan state: ascent on u1 until t1f, coast until
        t2f, orbit burn on u3 (from the stage-2 ignition mass) until t3f (guesses: the previous
        phases' (r, v) node states, to start each Picard iteration from)."""
        ops, mod, sol = self.ops, ps.model, self.sol
        spans = {"ascent": (0.0, ps.t1, u1), "coast": (ps.t1, t2, np.zeros_like(u3)), "orbit": (t2, t3, u3)}
        r, v, m = ps.r0, ps.v0, ps.m0
        out: list[PhaseSolution] = []
        for name, g in zip(ps.phases, guesses or [None] * len(ps.phases)):
            start, end, u = spans[name]
            thrust, mdot = ps.burn(name)
            if name == "orbit":
                m = ps.m30
            p = propagate_phase(
                ops, mod, r, v, m, u, (end - start) / 2, thrust, mdot, g, sol.picard_tol, sol.picard_max_iter
            )
            out.append(p)
            r, v, m = p.r[-1], p.v[-1], p.m[-1]
        psi, J = self.spec.functions(r, v, ps)
        return Trajectory(out, psi, J, self.merit(psi, t2, t3, u1, u3))

    def merit(self, psi: np.ndarray, t2: float, t3: float, u1: np.ndarray | None, u3: np.ndarray) -> float:
        """time_cost (t3f - t2f) + sum w |psi| + sum c psi + roughness: what the SCP minimises."""
        sp_ = self.spec
        return float(sp_.time_cost * (t3 - t2) + sp_.weights @ np.abs(psi) + sp_.linear @ psi + self.roughness(u1, u3))

    def roughness(self, u1: np.ndarray | None, u3: np.ndarray) -> float:
        """eps * sum_j |u_{j+1} - u_j|^2 / dtau_j over the burns (~ eps * int |du/dtau|^2).

        Where the terminal rows leave the directions free (a type-A plan meets every row with
        propellant to spare), this picks the smoothest of the equally good plans, so the
        re-integrated flight (which interpolates between nodes) matches the prediction.
        """
        eps = self.sol.smoothing
        if eps == 0.0:
            return 0.0
        inv = 1.0 / np.diff(self.ops.tau)
        return eps * float(inv @ sum(np.sum(np.diff(u, axis=0) ** 2, axis=1) for u in (u1, u3) if u is not None))

    def smoothing_matrix(self, lay: Layout) -> sp.csc_matrix:
        """2 eps L^T L for :meth:`roughness` (so that 1/2 x^T P x = roughness) on the u entries."""
        n1 = len(self.ops.tau)
        inv = 1.0 / np.diff(self.ops.tau)
        d = sp.diags([-np.ones(n1 - 1), np.ones(n1 - 1)], [0, 1], shape=(n1 - 1, n1))
        block = (d.T @ sp.diags(inv) @ d) * (2.0 * self.sol.smoothing)
        one = sp.kron(block, sp.eye(3))  # u stored node-major: index 3 j + c
        rest = lay.nx - 3 * n1 * lay.nb
        full = sp.block_diag([one] * lay.nb + [sp.csc_matrix((rest, rest))])
        return sp.csc_matrix(full)

    def terminal_jacobian(self, ps: PhaseSetup, tr: Trajectory) -> np.ndarray:
        """d psi / d Lambda, columns in :class:`.layout.Layout` order (u1 [N+1,3], u3 [N+1,3], t2,
        t3; u1 and t2 where they are variables): the linearisation of eq. 27 (exact chain rule)."""
        frozen = self.sol.linearisation == "frozen"
        sens = {name: phase_sensitivity(self.ops, ps.model, p, frozen=frozen) for name, p in zip(ps.phases, tr.phases)}
        s3, J = sens["orbit"], tr.dphi_dx
        cols = []
        if "ascent" in sens:  # an ascent is always followed by the coast
            A32 = s3.dx0 @ sens["coast"].dx0  # d x3f / d x1f
            cols.append(J @ np.einsum("ij,jnk->ink", A32, sens["ascent"].du).reshape(6, -1))
        cols.append(J @ s3.du.reshape(6, -1))
        if "coast" in sens:
            cols.append((J @ (0.5 * (s3.dx0 @ sens["coast"].dh) - 0.5 * s3.dh))[:, None])
        cols.append((J @ (0.5 * s3.dh))[:, None])
        return np.concatenate(cols, axis=1)
