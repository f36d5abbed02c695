"""Flying a plan: thrust-direction profiles between nodes and high-accuracy re-integration.

This is the independent check of a plan (re-integrate its controls from its initial state with an
explicit Runge-Kutta pair, solver.yaml ``verification.method``, RK45 at rtol 1e-9 as chosen by
``benchmarks/verification_tolerance.py``, and the physical density model, thrust direction
normalised as the engine flies it), and the reference integrator (DOP853 by default) for a
nominal-ascent state at a given time. RK45 is :mod:`.dormand_prince`'s, scipy's method and step
control on plain numbers; DOP853 is scipy's.

Every flight is bounded, like every wait in the package: a cap on the integrator's steps, a
wall-time budget, and a stop when the state goes below the surface (a point mass integrated
through the planet is meaningless and its steps shrink without end). Each ends the flight with
a :class:`FlightStopped` that says which limit and when.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property
from typing import TypedDict

import numpy as np
from scipy.integrate import DOP853

from ..config.params import Config
from ..mcpi.chebyshev import barycentric, cgl_nodes, cheb_ops
from ..model.dynamics import Model, state_derivative, state_derivative_floats
from ..model.propulsion import mass_flow, stage1_mass_flow, stage2_mass_flow
from .dormand_prince import DormandPrince45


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


# The integrators a flight may use (explicit Runge-Kutta pairs, both independent of the MCPI), by
# the name solver.yaml ``verification.method`` gives: scipy's DOP853, and the Dormand-Prince 5(4)
# pair of scipy's RK45 on plain numbers (the verification's: about 1.6x faster, the same steps).
INTEGRATORS = {"DOP853": DOP853, "RK45": DormandPrince45}

# The absolute tolerance of a flight that gives none: [m] x3, [m/s] x3, [kg]. Below rtol |y| for
# any rtol >= 1e-11, so the relative test governs.
ATOL = np.array([1e-4] * 3 + [1e-7] * 3 + [1e-9])
# Per unit rtol: ``scaled_atol(1e-11)`` is ATOL. Lengths scale by 1e7 m, speeds by 1e4 m/s and the
# mass by 100 kg, about 3x, 3x and 0.3x of the state's own size (a* = 3.7e6 m, v* = 3.4 km/s).
ATOL_SCALE = np.array([1e7] * 3 + [1e4] * 3 + [1e2])


def scaled_atol(rtol: float) -> np.ndarray:
    """The absolute tolerance that goes with ``rtol``: rtol x (1e7 m, 1e4 m/s, 100 kg)."""
    return rtol * ATOL_SCALE


class FlightBounds(TypedDict):
    """:func:`fly`'s bound keywords."""

    max_steps: int
    wall_budget_s: float


def flight_bounds(cfg: Config) -> FlightBounds:
    """The bounds of every flight :func:`fly` integrates, as its keywords: solver.yaml's
    ``verification.max_steps`` and ``verification.wall_budget_s``."""
    ver = cfg.solver.verification
    return {"max_steps": ver.max_steps, "wall_budget_s": ver.wall_budget_s}


class FlightStopped(RuntimeError):
    """A flight ended before its last phase: ``status`` says why, ``t`` [s] and ``x`` [7] where.

    status: "step_limit", "time_budget", "impact" (below the surface) or "failed" (DOP853's own
    failure, e.g. a step size underflow); the message is one line for a verification's reason.
    """

    def __init__(self, status: str, message: str, t: float, x: np.ndarray):
        super().__init__(message)
        self.status = status
        self.t = t
        self.x = x


@dataclass
class _Bounds:
    """The step cap and the wall-time deadline of one flight, spent across its phases."""

    max_steps: int
    wall_budget_s: float
    deadline: float
    steps: int = 0
    evaluations: int = 0  # right-hand sides evaluated, over the phases flown

    def check(self, name: str, t: float, y: np.ndarray) -> None:
        """Raise :class:`FlightStopped` when the next step would pass a bound."""
        if self.steps >= self.max_steps:
            raise FlightStopped(
                "step_limit",
                f"the {name} phase stopped at the step limit of {self.max_steps} steps at t = {t:.1f} s",
                t,
                y.copy(),
            )
        if time.perf_counter() > self.deadline:
            raise FlightStopped(
                "time_budget",
                f"the {name} phase stopped at the time budget of {self.wall_budget_s:g} s at t = {t:.1f} s",
                t,
                y.copy(),
            )


def _fly_phase(
    model: Model, ph: BurnPhase, x: np.ndarray, tf: float, rtol: float, atol: np.ndarray, bounds: _Bounds, method: str
) -> np.ndarray:
    """``method`` on [ph.t0, tf] from x, step by step (the steps solve_ivp takes) within ``bounds``."""

    def rhs(t, y):
        return state_derivative(model, t, y, ph.direction_at(t), ph.thrust, ph.mdot)

    def rhs_floats(t, y):
        return state_derivative_floats(model, y, ph.direction_at(t), ph.thrust, ph.mdot)

    integrator = INTEGRATORS[method]
    ode = integrator(rhs_floats if getattr(integrator, "floats", False) else rhs, ph.t0, x, tf, rtol=rtol, atol=atol)
    while ode.status == "running":
        bounds.check(ph.name, ode.t, ode.y)
        nfev = ode.nfev
        message = ode.step()
        bounds.steps += 1
        bounds.evaluations += ode.nfev - nfev
        if ode.status == "failed":
            raise FlightStopped("failed", f"integration of the {ph.name} phase failed: {message}", ode.t, ode.y.copy())
        y = ode.y
        alt = math.hypot(y[0], y[1], y[2]) - model.radius
        if alt < 0.0:
            raise FlightStopped(
                "impact",
                f"the {ph.name} phase goes below the surface at t = {ode.t:.1f} s (altitude {alt / 1e3:.3f} km)",
                ode.t,
                y.copy(),
            )
    return ode.y.copy()


def fly(
    model: Model,
    x0: np.ndarray,
    phases: list[BurnPhase],
    *,
    max_steps: int,
    wall_budget_s: float,
    rtol: float = 1e-11,
    t_end: float | None = None,
    method: str = "DOP853",
    atol: np.ndarray | None = None,
    stats: dict | None = None,
):
    """Integrate the 7-state [r, v, m] (SI) through ``phases`` (stopping at t_end if given).

    ``method``: a key of :data:`INTEGRATORS`; ``atol``: [7], :data:`ATOL` if not given. Returns the
    list of terminal states per phase flown (the last one at t_end if it cut short). At most
    ``max_steps`` steps and ``wall_budget_s`` seconds in all (solver.yaml's
    ``verification.max_steps`` and ``verification.wall_budget_s``: :func:`flight_bounds`), and
    never below the surface: past either bound, or on the integrator's failure, raises
    :class:`FlightStopped`. ``stats``, if given, receives the number of steps taken (``steps``)
    and of right-hand sides evaluated (``evaluations``).
    """
    if method not in INTEGRATORS:
        raise ValueError(f"unknown integrator {method!r}: one of {', '.join(INTEGRATORS)}")
    bounds = _Bounds(max_steps, wall_budget_s, time.perf_counter() + wall_budget_s)
    x = np.asarray(x0, float).copy()
    out = []
    atol = ATOL if atol is None else np.asarray(atol, float)
    try:
        for ph in phases:
            tf = ph.tf if t_end is None else min(ph.tf, t_end)
            x[6] -= ph.drop_mass
            if tf > ph.t0:
                x = _fly_phase(model, ph, x, tf, rtol, atol, bounds, method)
            out.append(x.copy())
            if t_end is not None and t_end <= ph.tf:
                break
    finally:
        if stats is not None:
            stats["steps"] = bounds.steps
            stats["evaluations"] = bounds.evaluations
    return out
