"""A phase of a plan as the engine flies it: its time span, thrust, mass flow and the thrust
direction between its nodes (the Chebyshev interpolant of the node controls, Section III-B).

What flies it is :mod:`.reintegration`; this module holds the phase alone, so that what only
reads or converts plans needs no integrator."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..config.params import Config
from ..mcpi.chebyshev import barycentric, cgl_nodes, cheb_ops
from ..model.propulsion import mass_flow, stage1_mass_flow, stage2_mass_flow


def node_times(t0: float, tf: float, tau: np.ndarray) -> np.ndarray:
    """Times [s] of the points tau in [-1, 1] on [t0, tf]: t = t0 + (tau + 1) (tf - t0) / 2.

    The paper's time transform t = (tf + t0) / 2 + (tf - t0) tau / 2 (Section III-B), written from t0.
    """
    return t0 + (tau + 1.0) * 0.5 * (tf - t0)


@dataclass(frozen=True)
class BurnPhase:
    """One phase to fly: [t0, tf] (s since launch), thrust [N], mass flow [kg/s], node controls.

    ``u`` is [N+1, 3] at the CGL nodes of [t0, tf] (None for a coast); between nodes the
    direction is the Chebyshev (barycentric) interpolant, normalised to unit length.
    ``drop_mass`` [kg] is subtracted at t0 (stage separation).
    """

    name: str
    t0: float
    tf: float
    thrust: float
    mdot: float
    u: np.ndarray | None = None
    drop_mass: float = 0.0

    @classmethod
    def ascent(cls, cfg: Config, t0: float, tf: float, eta: float, u: np.ndarray) -> BurnPhase:
        """Stage 1 at eta T1 along the node directions ``u`` on [t0, tf]."""
        return cls("ascent", t0, tf, eta * cfg.vehicle.stage1.thrust, stage1_mass_flow(cfg, eta), u)

    @classmethod
    def coast(cls, t0: float, tf: float) -> BurnPhase:
        return cls("coast", t0, tf, 0.0, 0.0, None)

    @classmethod
    def orbit(cls, cfg: Config, t0: float, tf: float, u: np.ndarray) -> BurnPhase:
        """Stage 2 at T2 on [t0, tf], stage 1's dry mass dropped at t0 (eq. 6)."""
        return cls(
            "orbit", t0, tf, cfg.vehicle.stage2.thrust, stage2_mass_flow(cfg), u, drop_mass=cfg.vehicle.stage1.dry_mass
        )

    @classmethod
    def from_record(
        cls, name: str, t_s, thrust_n: float, isp_s: float, u: np.ndarray | None, drop_mass_kg: float, g0: float
    ) -> BurnPhase:
        """A phase of the plan contract (node times, thrust, Isp) as flown: its mass flow from Isp."""
        return cls(
            name, float(t_s[0]), float(t_s[-1]), float(thrust_n), mass_flow(thrust_n, isp_s, g0), u, float(drop_mass_kg)
        )

    def node_times(self) -> np.ndarray:
        """Times [s] of the CGL nodes of ``u`` on [t0, tf]; [t0, tf] for a coast."""
        if self.u is None:
            return np.array([self.t0, self.tf], float)
        return node_times(self.t0, self.tf, cgl_nodes(len(self.u) - 1))

    def direction(self, t: float | np.ndarray) -> np.ndarray:
        """Unit thrust direction at time(s) t -> [M, 3]."""
        t = np.atleast_1d(np.asarray(t, float))
        if self.u is None:
            return np.zeros((t.size, 3))
        ops = cheb_ops(len(self.u) - 1)
        span = self.tf - self.t0
        tau = np.minimum(np.maximum(2.0 * (t - self.t0) / span - 1.0, -1.0), 1.0) if span > 0 else np.full(t.size, -1.0)
        d = barycentric(ops.tau, ops.bary_w, self.u, tau)
        n = np.linalg.norm(d, axis=1, keepdims=True)
        return d / np.where(n > 0, n, 1.0)

    def direction_at(self, t: float) -> tuple[float, float, float]:
        """:meth:`direction` at one time, as plain numbers: the same interpolant in a fifth of
        the time (the integrators' right-hand side calls it at every stage)."""
        if self.u is None:
            return 0.0, 0.0, 0.0
        tau = min(max(2.0 * (t - self.t0) / (self.tf - self.t0) - 1.0, -1.0), 1.0) if self.tf > self.t0 else -1.0
        nodes, weights, values = self._barycentric
        diff = tau - nodes
        if (
            tau == -1.0 or tau == 1.0 or np.count_nonzero(diff) < len(diff)
        ):  # on a node (the phase's ends, or by chance)
            dx, dy, dz = self.u[int(np.argmin(np.abs(diff)))].tolist()
        else:
            dx, dy, dz, total = np.dot(weights / diff, values).tolist()  # sum_j k_j u_j and sum_j k_j at once
            dx, dy, dz = dx / total, dy / total, dz / total
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        return (dx / n, dy / n, dz / n) if n > 0 else (dx, dy, dz)

    @cached_property
    def _barycentric(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(CGL nodes, barycentric weights, [u | 1]) of :meth:`direction_at`."""
        assert self.u is not None
        ops = cheb_ops(len(self.u) - 1)
        return ops.tau, ops.bary_w, np.column_stack([self.u, np.ones(len(self.u))])
