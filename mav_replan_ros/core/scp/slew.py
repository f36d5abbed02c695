"""The slew limit: a replan's burn starts from the thrust direction in force and turns away from
it no faster than the vehicle can (vehicle.yaml ``slew_rate_deg_s``).

A plan switch is then no attitude step. The limit is a box on the first burn's node directions,
centred on the direction in force d:

    |u_j,c - d_c| <= h_j = min(omega dt_j, 2) / sqrt(3)     for each component c,

with dt_j the node's time from the replan's start and omega the slew rate. The box lies inside
the ball |u_j - d| <= omega dt_j, so the chord between the direction in force and node j's (the
angle, for unit directions) grows at most at omega. Its intersection with the trust box (eq. 31)
is what the subproblem's trust rows hold; the iterates stay inside it (:meth:`Slew.clamp`), so
the intersection is never empty. Node 0 gets ``H_MIN``, not 0: two opposed rows with no room
between them give the interior-point solver no interior.

The burn's node times follow its length in the guess (the orbit burn's end is a variable; it
moves by seconds in a replan while the box matters only for the first few nodes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mcpi.chebyshev import ChebOps
from .layout import Layout
from .problem import PhaseSetup

H_MIN = 1e-4  # the box's half-width at the start node (nd direction, about 0.006 deg)
SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Slew:
    """The slew box of one replan: ``cols`` the Lambda entries it bounds (the first burn's node
    directions, node-major), ``centre`` and ``half`` the box there; no columns without a
    direction in force or when the replan starts in the coast."""

    cols: np.ndarray  # int, entries of Lambda
    centre: np.ndarray  # d_c per entry
    half: np.ndarray  # h_j per entry (nd direction)
    nodes: int  # the number of bounded nodes (a box of width 2 or more bounds nothing)

    @classmethod
    def none(cls) -> Slew:
        return cls(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), 0)

    @classmethod
    def build(cls, lay: Layout, ps: PhaseSetup, ops: ChebOps, z: np.ndarray) -> Slew:
        """The box for the replan from ``ps`` whose guess is ``z`` (Lambda, nd)."""
        d = ps.fault.direction
        first = ps.phases[0]
        if d is None or first == "coast":
            return cls.none()
        span = ps.t1 if first == "ascent" else float(z[lay.t3])  # nd length of the burn in force
        dt = 0.5 * (ops.tau + 1.0) * span * ps.scale.time  # [s] each node's time from the start
        h = np.maximum(np.minimum(ps.cfg.vehicle.slew_rate * dt, 2.0) / SQRT3, H_MIN)
        n = int(np.count_nonzero(h < 2.0 / SQRT3))  # the nodes the box bounds
        block = lay.u1 if first == "ascent" else lay.u3
        assert block is not None  # a layout from an ascent state steers the ascent
        cols = block.start + np.arange(3 * n)
        return cls(cols, np.tile(np.asarray(d, float), n), np.repeat(h[:n], 3), n)

    def bounds(self, z: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) on Lambda: the trust box z -+ radii, cut to the slew box where it bounds."""
        lo, hi = z - radii, z + radii
        c = self.cols
        lo[c] = np.maximum(lo[c], self.centre - self.half)
        hi[c] = np.minimum(hi[c], self.centre + self.half)
        return lo, hi

    def clamp(self, z: np.ndarray) -> np.ndarray:
        """``z`` with each bounded node direction outside the box moved along the segment to d
        until it is inside (a convex combination of u_j and d: it stays in the unit ball)."""
        if self.nodes == 0:
            return z
        out = z.copy()
        gap = out[self.cols] - self.centre
        over = np.abs(gap) / self.half  # > 1 where a component is outside
        keep = 1.0 / np.maximum(over.reshape(self.nodes, 3).max(axis=1), 1.0)
        out[self.cols] = self.centre + gap * np.repeat(keep, 3)
        return out
