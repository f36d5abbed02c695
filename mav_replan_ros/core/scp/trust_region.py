"""Step-size control of the SCP: the trust region (eq. 31) and the proximal weight.

The trust region is a box of half-width du on every thrust-direction component and dt on every
free phase end time (nondimensional). It shrinks on a rejected or unusable step, grows after a very
good step that reached its boundary, and the SCP gives up when both radii fall below their minima.
Its time radius also shrinks on an accepted step that reaches it turning back on the last one
(``shrink_on_turn``): on the P2 rescues the coast's end had zig-zagged by the full radius, 464 s
-> 471 s -> 464 s, for 30 iterations while the ratio stayed near 0.6.

The proximal term 1/2 rho |Lambda - Lambda^k|^2 picks the least-change step on the large
degenerate face the linearised terminal rows leave the controls once they are met. Its weight on
u is kappa * merit (the merit spans 0.2 to 1e6 between orbit types) and kappa adapts like a
Levenberg-Marquardt parameter: up on a rejected step, down on an accepted one.
"""

from __future__ import annotations

import numpy as np

from ..config.params import SolverParams
from ..config.params import TrustRegion as TrustParams
from .layout import Layout


class TrustRegion:
    """Radii du, dt (nd) of the trust box, adapted by the ratio test."""

    def __init__(self, params: TrustParams, time_scale: float, close: bool):
        """Start from the configured radii, the small ``initial_warm`` ones for a close guess."""
        self.p, self.time_scale, self.close = params, time_scale, close
        u0, t0 = (params.u0_warm, params.t0_warm) if close else (params.u0, params.t0)
        self.du, self.dt = u0, t0 / time_scale
        self._last_times: np.ndarray | None = None  # the time part of the last accepted step

    @property
    def dt_s(self) -> float:
        """The time radius in seconds (for reports)."""
        return self.dt * self.time_scale

    def radii(self, layout: Layout) -> np.ndarray:
        return layout.radii(self.du, self.dt)

    def at_edge(self, step: np.ndarray, layout: Layout) -> tuple[bool, bool]:
        """Whether the step's u part and its time part reached the boundary of the region (went
        beyond the ``edge`` fraction of its radius)."""
        edge = self.p.edge
        return bool(np.max(np.abs(step[layout.u])) > edge * self.du), bool(
            np.max(np.abs(step[layout.times])) > edge * self.dt
        )

    def shrink(self) -> None:
        self.du, self.dt = self.du * self.p.shrink, self.dt * self.p.shrink

    @property
    def collapsed(self) -> bool:
        """Both radii below their minima: no step left to try."""
        return self.du < self.p.u_min and self.dt < self.p.t_min / self.time_scale

    def accepted(self, step: np.ndarray, layout: Layout, very_good: bool) -> None:
        """Adapt to an accepted step. A step whose time part reached the boundary pointing back
        against the last accepted step's shrinks the time radius (``shrink_on_turn``): the times
        zig-zag across their optimum at the radius, which the model, first order in them, cannot
        see, while the ratio stays good. A very good step grows each radius it reached
        (:meth:`grow`), the time radius only when its step did not turn."""
        times = step[layout.times]
        u_edge, t_edge = self.at_edge(step, layout)
        turned = self.p.shrink_on_turn and self._last_times is not None and float(times @ self._last_times) < 0.0
        self._last_times = times.copy()
        if t_edge and turned:
            self.dt *= self.p.shrink
        if very_good:
            self.grow(u_edge, t_edge and not turned)

    def grow(self, u: bool, t: bool) -> None:
        """Enlarge the u radius (``u``) and the time radius (``t``), each up to its maximum."""
        if u:
            self.du = min(self.du * self.p.grow, self.p.u_max)
        if t:
            self.dt = min(self.dt * self.p.grow, self.p.t_max / self.time_scale)


class ProximalWeight:
    """kappa of the proximal weight kappa * max(merit, 1) on u (the times' weight is fixed)."""

    def __init__(self, sol: SolverParams):
        self.sol = sol
        self.kappa = sol.prox_u

    def weights(self, merit: float) -> tuple[float, float]:
        """The proximal weights (on u, on the times) at an iterate of this merit."""
        scale = max(merit, 1.0)
        return self.kappa * scale, self.sol.prox_t * scale

    def rejected(self) -> None:
        self.kappa *= self.sol.prox_grow

    def accepted(self, very_good: bool) -> None:
        """Relax on every accepted step (fully on a very good one), so that a run of rejections
        cannot leave the weight high and mimic stationarity."""
        sol = self.sol
        self.kappa = max(self.kappa / (sol.prox_grow if very_good else np.sqrt(sol.prox_grow)), sol.prox_min)
