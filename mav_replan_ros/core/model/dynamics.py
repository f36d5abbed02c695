"""3-DOF point-mass dynamics in the MCI frame (paper eq. 2-5), vectorised over nodes.

All functions take a :class:`Model` whose constants share one unit system: SI for the simulator
and the verification, nondimensional (see :class:`Scaling`) inside the solver. Arrays: r, v, u are
[M, 3]; m is [M]; thrust is a scalar (eta T0 in the ascent, 0 in the coast, T2 in the orbit burn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..config.params import Config, MarsParams


@dataclass(frozen=True)
class Scaling:
    """Reference units: length a*, speed sqrt(mu/a*), time their ratio, mass the lift-off mass."""

    length: float
    speed: float
    time: float
    mass: float

    @classmethod
    def from_config(cls, cfg: Config) -> Scaling:
        a = cfg.mission.target.radius
        v = math.sqrt(cfg.mars.mu / a)
        return cls(length=a, speed=v, time=a / v, mass=cfg.vehicle.liftoff_mass)

    @property
    def accel(self) -> float:
        return self.length / self.time**2

    @property
    def force(self) -> float:
        return self.mass * self.accel

    @property
    def mass_flow(self) -> float:
        return self.mass / self.time


@dataclass(frozen=True)
class Model:
    """Constants of the force model in one consistent unit system.

    rho0 is the surface density, cda = Cd S. The physical model is rho0 exp(-h/h0) below h_top
    and 0 above (docs/problem.md, 'Mars and environment'). Its jump at h_top stalls the trust
    region, so the solver uses ``continuous_cutoff``: the density times
    (1 - exp((h - h_top)/taper)), which reaches 0 continuously at h_top and differs from the
    physical one only within a few tapers below it.
    (Subtracting rho(h_top) everywhere, the other continuous choice, was measured to move the
    verified terminal state by 15-20 m and up to 0.2 m/s.)
    """

    mu: float
    radius: float
    omega: float
    rho0: float
    h0: float
    h_top: float
    cda: float
    continuous_cutoff: bool = False
    taper: float = 2000.0  # m (scaled with lengths)

    @classmethod
    def from_mars(cls, mars: MarsParams, continuous_cutoff: bool = False, taper: float = 2000.0) -> Model:
        return cls(
            mu=mars.mu,
            radius=mars.radius,
            omega=mars.omega,
            rho0=mars.rho0,
            h0=mars.scale_height,
            h_top=mars.atmosphere_top,
            cda=mars.cd * mars.area,
            continuous_cutoff=continuous_cutoff,
            taper=taper,
        )

    def scaled(self, s: Scaling) -> Model:
        """The same model in the nondimensional units of ``s``."""
        return replace(
            self,
            mu=self.mu * s.time**2 / s.length**3,
            radius=self.radius / s.length,
            omega=self.omega * s.time,
            rho0=self.rho0 * s.length**3 / s.mass,
            h0=self.h0 / s.length,
            h_top=self.h_top / s.length,
            taper=self.taper / s.length,
            cda=self.cda / s.length**2,
        )


def density(model: Model, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Density rho(h) and d rho / d h, [M] each."""
    hc = np.minimum(h, model.h_top)
    e = np.exp(-hc / model.h0)
    below = h < model.h_top
    if model.continuous_cutoff:
        g = np.exp((hc - model.h_top) / model.taper)
        f = 1.0 - g
        rho = np.where(below, model.rho0 * e * f, 0.0)
        drho = np.where(below, model.rho0 * e * (-f / model.h0 - g / model.taper), 0.0)
    else:
        rho = np.where(below, model.rho0 * e, 0.0)
        drho = np.where(below, -model.rho0 * e / model.h0, 0.0)
    return rho, drho


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def relative_velocity(model: Model, r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v_rel = v - omega x r, omega = [0, 0, omega] (after eq. 2)."""
    w = v.copy()
    w[:, 0] += model.omega * r[:, 1]
    w[:, 1] -= model.omega * r[:, 0]
    return w


def accel(model: Model, r, v, u, m, thrust, density_scale: float = 1.0) -> np.ndarray:
    """dv/dt of eq. 4: gravity + thrust (eta T0 / m) u - drag. Returns [M, 3].

    ``density_scale`` multiplies the density (the truth model's dispersed atmosphere, see
    :class:`~mav_replan_ros.core.flight.dispersions.Dispersion`; drag is linear in it).

    Written for few nodes as much as many: the simulator and the verification call it for one
    state at a time, so it spends as few numpy calls as the equation allows (no density
    derivative, the drag only where some node is inside the atmosphere).
    """
    rn = np.sqrt(np.einsum("ij,ij->i", r, r))
    a = r * (-model.mu / (rn * rn * rn))[:, None]
    if thrust:
        a += (thrust / m)[:, None] * u
    if model.rho0 > 0.0:
        h = rn - model.radius
        if h.min() < model.h_top:
            rho = _density_only(model, h)
            w = relative_velocity(model, r, v)
            wn = np.sqrt(np.einsum("ij,ij->i", w, w))
            a -= (0.5 * model.cda * density_scale * rho * wn / m)[:, None] * w
    return a


def accel_one(model: Model, r, v, u, m: float, thrust: float, density_scale: float = 1.0) -> np.ndarray:
    """:func:`accel` for one state (r, v, u [3]; m, thrust scalars) -> [3], in Python floats.

    The same equation term for term (``test_dynamics.py`` checks the two agree to rounding):
    the simulator and the verification integrate one state at a time, where numpy's per-call
    overhead is most of :func:`accel`'s cost (measured here: about 5x slower for one state).
    """
    return np.array(
        _accel_floats(
            model,
            float(r[0]),
            float(r[1]),
            float(r[2]),
            float(v[0]),
            float(v[1]),
            float(v[2]),
            float(u[0]),
            float(u[1]),
            float(u[2]),
            m,
            thrust,
            density_scale,
        )
    )


def _accel_floats(
    model: Model, x, y, z, vx, vy, vz, ux, uy, uz, m: float, thrust: float, density_scale: float
) -> tuple[float, float, float]:
    """:func:`accel_one` on plain numbers: (ax, ay, az)."""
    rn = math.sqrt(x * x + y * y + z * z)
    g = -model.mu / (rn * rn * rn)
    ax, ay, az = g * x, g * y, g * z
    if thrust:
        k = thrust / m
        ax, ay, az = ax + k * ux, ay + k * uy, az + k * uz
    h = rn - model.radius
    if model.rho0 > 0.0 and h < model.h_top:
        rho = model.rho0 * math.exp(-h / model.h0)
        if model.continuous_cutoff:
            rho *= 1.0 - math.exp((h - model.h_top) / model.taper)
        wx, wy, wz = vx + model.omega * y, vy - model.omega * x, vz  # relative_velocity
        d = 0.5 * model.cda * density_scale * rho * math.sqrt(wx * wx + wy * wy + wz * wz) / m
        ax, ay, az = ax - d * wx, ay - d * wy, az - d * wz
    return ax, ay, az


def _density_only(model: Model, h: np.ndarray) -> np.ndarray:
    """rho(h) of :func:`density` without its derivative (the same expressions)."""
    hc = np.minimum(h, model.h_top)
    rho = model.rho0 * np.exp(-hc / model.h0)
    if model.continuous_cutoff:
        rho = rho * (1.0 - np.exp((hc - model.h_top) / model.taper))
    return np.where(h < model.h_top, rho, 0.0)


def accel_jacobians(model: Model, r, v, u, m, thrust):
    """Partials of :func:`accel` at each node.

    Returns (Gr [M,3,3], Gv [M,3,3], Gm [M,3], Gu [M]) with Gu the scalar thrust/m (dA/du = Gu I).
    """
    n = len(r)
    rn = np.linalg.norm(r, axis=1)
    rhat = r / rn[:, None]
    eye = np.eye(3)
    Gr = -model.mu / rn[:, None, None] ** 3 * (eye[None] - 3.0 * rhat[:, :, None] * rhat[:, None, :])
    Gv = np.zeros((n, 3, 3))
    Gu = thrust / m if thrust else np.zeros(n)
    Gm = -(Gu / m)[:, None] * u if thrust else np.zeros((n, 3))
    if model.rho0 > 0.0:
        rho, drho = density(model, rn - model.radius)
        if np.any(rho > 0.0):
            w = relative_velocity(model, r, v)
            wn = np.linalg.norm(w, axis=1)
            k = 0.5 * model.cda / m
            safe = np.where(wn > 0.0, wn, 1.0)
            what = w / safe[:, None]
            # a_d = -k rho |w| w  ->  d a_d / d w = -k rho (|w| I + w w^T / |w|)
            Dw = -(k * rho)[:, None, None] * (
                wn[:, None, None] * eye[None] + wn[:, None, None] * what[:, :, None] * what[:, None, :]
            )
            Gv = Dw
            # d w / d r = -[omega x]; d rho / d r = drho rhat^T
            Gr = Gr - Dw @ _skew(np.array([0.0, 0.0, model.omega]))
            Gr = Gr - (k * drho * wn)[:, None, None] * w[:, :, None] * rhat[:, None, :]
            Gm = Gm + ((k * rho * wn) / m)[:, None] * w
    return Gr, Gv, Gm, Gu


def state_derivative(model: Model, t: float, x: np.ndarray, u: np.ndarray, thrust: float, mdot: float) -> np.ndarray:
    """Full 7-state derivative [r', v', m'] for one state (eq. 3-5), used by the integrators."""
    return np.array(state_derivative_floats(model, x.tolist(), u, thrust, mdot))


def state_derivative_floats(model: Model, x, u, thrust: float, mdot: float) -> tuple[float, ...]:
    """:func:`state_derivative` on plain numbers: x a sequence of 7, u of 3; returns a tuple of 7."""
    r0, r1, r2, v0, v1, v2, m = x
    ux, uy, uz = u
    return (v0, v1, v2, *_accel_floats(model, r0, r1, r2, v0, v1, v2, ux, uy, uz, m, thrust, 1.0), -mdot)
