"""What the 3D view draws, as numbers (MCI, SI): a plan's trajectory sampled by flying it, orbit
rings, and the flown track decimated. No ROS here; ``ros/nodes/scene.py`` turns these into
``nav_msgs/Path`` and ``visualization_msgs/MarkerArray`` through ``ros/conversions.py``.

A plan carries controls and its end states only, so its trajectory is flown: each phase is
integrated once from the plan's initial state (RK45, the plan's own thrust-direction
interpolant, the physical density) and the samples are read from each step's dense output.
That is the verification's flight at a looser tolerance (a picture needs metres, not
millimetres), bounded by a step cap, and costs a few tens of steps per plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import RK45

from ..model.dynamics import Model, state_derivative
from ..model.orbit import eccentricity_vector
from .burn_phase import BurnPhase
from .reintegration import scaled_atol

SAMPLE_RTOL = 1e-7  # metres-level on a 1000 km trajectory; the view needs no more
SAMPLE_MAX_STEPS = 2000  # per plan; a plan's whole flight takes ~50 steps at 1e-9


@dataclass(frozen=True)
class SampledFlight:
    """``t`` [n] (s since launch) and ``x`` [n, 7] ([r, v, m], MCI, SI) along a plan; ``complete``
    is False when the flight stopped early (below the surface, the step cap), ``x`` then ending there."""

    t: np.ndarray
    x: np.ndarray
    complete: bool = True


def sample_times(phases: list[BurnPhase], n: int) -> list[np.ndarray]:
    """About ``n`` sample times spread over the phases in proportion to their durations, each
    phase's ends included (so a phase of zero length still gives its point)."""
    spans = np.array([max(ph.tf - ph.t0, 0.0) for ph in phases])
    total = float(spans.sum())
    out = []
    for ph, span in zip(phases, spans):
        k = max(2, round(n * span / total)) if total > 0 else 2
        out.append(np.linspace(ph.t0, ph.tf, k))
    return out


def sample_flight(
    model: Model,
    x0: np.ndarray,
    phases: list[BurnPhase],
    n: int = 200,
    rtol: float = SAMPLE_RTOL,
    max_steps: int = SAMPLE_MAX_STEPS,
) -> SampledFlight:
    """Fly ``phases`` from ``x0`` [7] and return the state at about ``n`` times (see :func:`sample_times`)."""
    x = np.asarray(x0, float).copy()
    ts, xs = [], []
    steps = 0
    atol = scaled_atol(rtol)
    for ph, times in zip(phases, sample_times(phases, n)):
        x[6] -= ph.drop_mass
        ts.append(ph.t0)
        xs.append(x.copy())
        if ph.tf <= ph.t0:
            continue

        def rhs(t, y, ph=ph):
            return state_derivative(model, t, y, ph.direction_at(t), ph.thrust, ph.mdot)

        ode = RK45(rhs, ph.t0, x, ph.tf, rtol=rtol, atol=atol)
        k = 1  # times[0] is the phase start, taken above
        while ode.status == "running":
            if steps >= max_steps:
                return SampledFlight(np.array(ts), np.array(xs), complete=False)
            ode.step()
            steps += 1
            if ode.status == "failed":
                return SampledFlight(np.array(ts), np.array(xs), complete=False)
            dense = ode.dense_output()
            while k < len(times) and times[k] <= ode.t:
                ts.append(float(times[k]))
                xs.append(np.asarray(dense(times[k]), float))
                k += 1
            if float(np.linalg.norm(ode.y[:3])) < model.radius:
                ts.append(ode.t)
                xs.append(ode.y.copy())
                return SampledFlight(np.array(ts), np.array(xs), complete=False)
        x = ode.y.copy()
        if ts[-1] < ph.tf:
            ts.append(ph.tf)
            xs.append(x.copy())
    return SampledFlight(np.array(ts), np.array(xs))


def orbit_normal(inclination: float, raan: float) -> np.ndarray:
    """Unit orbit normal [3] in MCI for inclination and RAAN [rad] (as ``TargetOrbit.normal``)."""
    return np.array(
        [math.sin(raan) * math.sin(inclination), -math.cos(raan) * math.sin(inclination), math.cos(inclination)]
    )


def circular_ring(radius: float, inclination: float, raan: float, n: int = 181) -> np.ndarray:
    """``n`` points [n, 3] of the circle of ``radius`` [m] about Mars in the plane (i, RAAN),
    closed (the last point is the first), starting at the ascending node."""
    node = np.array([math.cos(raan), math.sin(raan), 0.0])
    q = np.cross(orbit_normal(inclination, raan), node)
    th = np.linspace(0.0, 2.0 * math.pi, n)
    return radius * (np.cos(th)[:, None] * node + np.sin(th)[:, None] * q)


def conic_ring(mu: float, r: np.ndarray, v: np.ndarray, n: int = 181) -> np.ndarray | None:
    """The osculating orbit of (r, v) as ``n`` closed points [n, 3]; None when it is not closed
    (escape) or degenerate (radial). Near-circular orbits are drawn from r's direction."""
    r, v = np.asarray(r, float), np.asarray(v, float)
    h = np.cross(r, v)
    hn = float(np.linalg.norm(h))
    rn = float(np.linalg.norm(r))
    if hn <= 1e-9 * rn * float(np.linalg.norm(v)) or rn == 0.0:
        return None
    evec = eccentricity_vector(mu, r, v)
    e = float(np.linalg.norm(evec))
    if e >= 1.0:
        return None
    p_dir = evec / e if e > 1e-9 else r / rn
    q_dir = np.cross(h / hn, p_dir)
    semi_latus = hn * hn / mu
    nu = np.linspace(0.0, 2.0 * math.pi, n)
    rad = semi_latus / (1.0 + e * np.cos(nu))
    return rad[:, None] * (np.cos(nu)[:, None] * p_dir + np.sin(nu)[:, None] * q_dir)


def decimate(points: np.ndarray, n: int) -> np.ndarray:
    """At most ``n`` rows of ``points``, evenly spaced, the first and last kept."""
    points = np.asarray(points)
    if len(points) <= n:
        return points
    idx = np.unique(np.round(np.linspace(0, len(points) - 1, n)).astype(int))
    return points[idx]


@dataclass
class Track:
    """The flown track: a state is kept when ``period_s`` of sim time has passed since the last
    kept one (or the phase changed); at most ``max_points``, thinned to every other point when full."""

    period_s: float = 1.0
    max_points: int = 2000
    t: list[float] = field(default_factory=list)
    r: list[np.ndarray] = field(default_factory=list)
    _phase: str = ""

    def add(self, t: float, r: np.ndarray, phase: str = "") -> bool:
        """Offer a state; True if it was kept. States not after the last kept one are ignored."""
        if self.t and t <= self.t[-1]:
            return False
        if self.t and t - self.t[-1] < self.period_s and phase == self._phase:
            return False
        self.t.append(float(t))
        self.r.append(np.asarray(r, float).copy())
        self._phase = phase
        if len(self.t) > self.max_points:
            keep = list(range(0, len(self.t) - 1, 2)) + [len(self.t) - 1]
            self.t = [self.t[k] for k in keep]
            self.r = [self.r[k] for k in keep]
        return True

    def position_at(self, t: float) -> np.ndarray | None:
        """The track's position at ``t`` (linear between kept points, the ends held); None if empty."""
        if not self.t:
            return None
        ts = np.asarray(self.t)
        rs = np.asarray(self.r)
        return np.array([np.interp(t, ts, rs[:, k]) for k in range(3)])
