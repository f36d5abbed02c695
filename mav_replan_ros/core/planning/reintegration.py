"""Flying a plan (its phases: :mod:`.burn_phase`): high-accuracy re-integration.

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
from typing import TypedDict

import numpy as np
from scipy.integrate import DOP853

from ..config.params import Config
from ..model.dynamics import Model, state_derivative, state_derivative_floats
from .burn_phase import BurnPhase
from .dormand_prince import DormandPrince45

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
