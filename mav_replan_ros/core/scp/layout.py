"""Where each variable and each constraint row of the SCP subproblem lives (eq. 27, 29-31).

The subproblem's variables are x = (Lambda, s) with Lambda the controls of the phases still to
fly and one slack s_i per penalised terminal function. From the stage-1 burn Lambda = (u1, u3,
t2f, t3f) as in the paper; from the coast (u3, t2f, t3f); from the stage-2 burn (u3, t3f). Its
constraints are A x + k = b with k in a product cone: nonnegative rows for the slacks (eq. 27,
29), the trust box (eq. 31) and the phase times (eq. 13), then one second-order cone per burn node
for ||u_j|| <= 1 (eq. 14). :class:`Layout` is the one place that says which entries are which:
the constant structure and the per-iteration data refresh both read their slices from it, so
moving a row block is one edit here.
"""

from __future__ import annotations

import numpy as np

from ..model.phases import FLIGHT_PHASES

FULL = FLIGHT_PHASES


class _Rows:
    """Consecutive row blocks, handed out in the order they are asked for."""

    def __init__(self) -> None:
        self.end = 0

    def take(self, n: int) -> slice:
        block = slice(self.end, self.end + n)
        self.end += n
        return block


class Layout:
    """Variable slices and row blocks of the subproblem for ``n1`` nodes per burn, ``npen``
    penalised terminal functions and the phases still to fly (``phases``, in flight order).

    u is stored node-major, burn after burn: u1[j, c] is entry 3 j + c. ``u1`` is None without
    an ascent and ``t2`` None without a coast (the stage-2 burn then starts at t = 0).
    """

    def __init__(self, n1: int, npen: int, phases: tuple[str, ...] = FULL):
        nu = 3 * n1
        self.phases = tuple(phases)
        self.burns = tuple(p for p in self.phases if p != "coast")  # each steered by n1 directions
        self.has_coast = "coast" in self.phases
        nb, nt = len(self.burns), 2 if self.has_coast else 1
        self.n1, self.npen, self.nu, self.nb, self.nt = n1, npen, nu, nb, nt
        self.nc = nb * nu + nt  # controls Lambda
        self.nx = self.nc + npen
        self.u1 = slice(0, nu) if "ascent" in self.burns else None
        self.u3 = slice((nb - 1) * nu, nb * nu)
        self.u = slice(0, nb * nu)  # every burn's unit-ball constrained directions
        self.t2 = nb * nu if self.has_coast else None
        self.t3 = self.nc - 1
        self.times = slice(nb * nu, self.nc)
        self.controls = slice(0, self.nc)
        self.slacks = slice(self.nc, self.nx)
        rows = _Rows()
        self.slack_rows = rows.take(2 * npen)  # +-w (phi + D dLambda) - s <= 0 (eq. 27, 29)
        self.trust_rows = rows.take(2 * self.nc)  # +-(Lambda - Lambda^k) <= delta (eq. 31)
        # t2 >= t2_min (coast only), t3 >= t2, t3 - t2 <= burn cap (eq. 13; t2_min is a choice here)
        self.timing_rows = rows.take(nt + 1)
        self.n_nonneg = rows.end
        self.soc_rows = rows.take(4 * nb * n1)  # (1, u_j) in the 4-d second-order cone (eq. 14)
        self.m = rows.end

    @property
    def row_blocks(self) -> tuple[slice, ...]:
        """All row blocks, in row order."""
        return tuple(sorted((self.slack_rows, self.trust_rows, self.timing_rows, self.soc_rows), key=lambda b: b.start))

    def timing_b(self, t2_min: float, burn_cap: float) -> list[float]:
        """Right-hand sides of the timing rows."""
        return [-t2_min, 0.0, burn_cap] if self.has_coast else [0.0, burn_cap]

    def pack(self, u1: np.ndarray | None, u3: np.ndarray, t2: float, t3: float) -> np.ndarray:
        """Lambda as one vector (nondimensional); u1 and t2 are ignored where they are no variables."""
        parts = [] if self.u1 is None else [np.asarray(u1, float).ravel()]
        parts.append(u3.ravel())
        return np.concatenate(parts + [[t2, t3] if self.has_coast else [t3]])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray | None, np.ndarray, float, float]:
        """(u1 [n1, 3] or None, u3 [n1, 3], t2, t3) from Lambda (views into ``z``); t2 = 0
        (the burn's start) without a coast."""
        u1 = z[self.u1].reshape(self.n1, 3) if self.u1 is not None else None
        t2 = float(z[self.t2]) if self.t2 is not None else 0.0
        return u1, z[self.u3].reshape(self.n1, 3), t2, float(z[self.t3])

    def radii(self, du: float, dt: float) -> np.ndarray:
        """The trust box half-widths on Lambda: du on every u component, dt on every time."""
        return np.concatenate([np.full(self.nb * self.nu, du), np.full(self.nc - self.nb * self.nu, dt)])
