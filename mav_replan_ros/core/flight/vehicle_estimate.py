"""Stage 2 as it flies: thrust and specific impulse from the IMU, and the reserve they still need.

In the orbit burn the accelerometer measures the thrust acceleration a = T / m (drag is modelled
and removed, as the detector does). At constant mass flow m_dot = T / (Isp g0),

    y(t) = 1 / a(t) = m(t) / T = y0 - (t - t0) / (Isp g0),

a line in time whose slope gives the Isp whatever the thrust fraction, and whose value gives m / T.
:class:`VehicleEstimator` fits that line by weighted least squares (sample variance ~ y^4 sigma_f^2;
the scatter of the residuals gives the scale), combines the slope with the engine's prior (the
stage-2 Isp sigma of dispersions.yaml), and hands each replan a
:class:`~..scp.problem.StageKnowledge`:

- ``isp_scale``: the posterior Isp over vehicle.yaml's;
- ``thrust_scale``: the thrust that, with the navigation mass m_nav, gives the measured
  acceleration now (T = m_nav / y(t)): the plan then flies the vehicle's own acceleration profile
  even when the navigation mass is off;
- ``reserve_kg``: ``reserve_sigma`` x the 1-sigma uncertainty of the propellant the rest of the
  burn needs, from the navigation mass's (which no IMU fit removes: it scales by m_floor / m) and
  the Isp's (it scales by m_floor ln(m / m_floor), the propellant the remaining burn's delta-v takes).
  It shrinks as the fit learns the Isp and as the burn proceeds.

A stage-2 fault declaration starts a new line (the thrust changed; the Isp fitted so far becomes the
prior). Samples within ``settle_s`` of ignition or of a declaration are not fitted. Before the fit
spans ``min_span_s`` the engine is vehicle.yaml's with the prior's uncertainty. Stage 1 and the coast
are not estimated: stage 1 burns to depletion and the replans in the orbit burn absorb its errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.params import Config
from ..model.dynamics import Model, accel
from ..scp.problem import StageKnowledge

MIN_THRUST_ACCEL = 0.5  # m/s^2: below this the engine is off (cut off or run dry), nothing to fit


def thrust_acceleration(model: Model, f_meas: np.ndarray, r: np.ndarray, v: np.ndarray, m: float) -> float:
    """|f - a_drag| [m/s^2]: the measured specific force less the modelled drag (accel with no
    thrust, less gravity)."""
    drag = (
        accel(model, r[None], v[None], np.zeros((1, 3)), np.array([m]), 0.0)[0] + model.mu * r / np.linalg.norm(r) ** 3
    )
    return float(np.linalg.norm(np.asarray(f_meas, float) - drag))


@dataclass
class LineFit:
    """Weighted least squares of y = c0 + c1 (t - t_ref), kept as running sums (O(1) a sample)."""

    t_ref: float
    n: int = 0
    s: float = 0.0
    sx: float = 0.0
    sxx: float = 0.0
    sy: float = 0.0
    sxy: float = 0.0
    syy: float = 0.0
    t_last: float = 0.0

    def add(self, t: float, y: float, w: float) -> None:
        x = t - self.t_ref
        self.n += 1
        self.s += w
        self.sx += w * x
        self.sxx += w * x * x
        self.sy += w * y
        self.sxy += w * x * y
        self.syy += w * y * y
        self.t_last = t

    @property
    def span(self) -> float:
        return self.t_last - self.t_ref if self.n else 0.0

    def solve(self) -> tuple[float, float, float, float] | None:
        """(c0, c1, var c0, var c1), the variances scaled by the residuals' scatter; None with
        fewer than 3 samples or a degenerate spread."""
        d = self.s * self.sxx - self.sx**2
        if self.n < 3 or not d > 0.0:
            return None
        c1 = (self.s * self.sxy - self.sx * self.sy) / d
        c0 = (self.sy - c1 * self.sx) / self.s
        chi2 = (
            self.syy
            - 2 * c0 * self.sy
            - 2 * c1 * self.sxy
            + c0 * c0 * self.s
            + 2 * c0 * c1 * self.sx
            + c1 * c1 * self.sxx
        )
        scale = max(chi2, 0.0) / (self.n - 2)
        return c0, c1, scale * self.sxx / d, scale * self.s / d


class VehicleEstimator:
    """Feeds on IMU samples with the navigation state of the same time; :meth:`knowledge` is what
    a replan plans with (module docstring)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.model = Model.from_mars(cfg.mars)
        self.settings = cfg.guidance.estimate
        d = cfg.dispersions
        self.prior = (1.0, d.stage2.isp_sigma)  # (Isp scale, its sigma)
        self.mass_sigma = d.nav_mass_sigma  # kg: the navigation mass's, which no fit removes
        self.bias_sigma = d.imu_bias_sigma  # m/s^2: an accelerometer bias tilts the line
        self.fit: LineFit | None = None
        self.fit_from = math.inf  # samples before this time are not fitted
        self.ignition: float | None = None

    def on_declaration(self, t: float) -> None:
        """A stage-2 fault declaration at t: the line fitted so far ends (its Isp becomes the prior)."""
        self.prior = self.isp()
        self.fit = None
        self.fit_from = t + self.settings.settle_s

    def update(self, t: float, f_meas, r, v, m: float, phase: str) -> None:
        """One IMU sample (specific force f_meas [m/s^2], MCI) with the navigation state at t."""
        if phase != "orbit":
            return
        if self.ignition is None:
            self.ignition = t
            self.fit_from = t + self.settings.settle_s
        if t < self.fit_from:
            return
        a = thrust_acceleration(self.model, np.asarray(f_meas, float), np.asarray(r, float), np.asarray(v, float), m)
        if not (math.isfinite(a) and a > MIN_THRUST_ACCEL):
            return
        if self.fit is None:
            self.fit = LineFit(t)
        y = 1.0 / a
        self.fit.add(t, y, 1.0 / y**4)

    def _line(self) -> tuple[float, float, float, float] | None:
        if self.fit is None or self.fit.span < self.settings.min_span_s:
            return None
        return self.fit.solve()

    def isp(self) -> tuple[float, float]:
        """(Isp scale, its 1 sigma): the fit's slope combined with the prior."""
        mean0, sd0 = self.prior
        line = self._line()
        if line is None or not line[1] < 0.0:
            return mean0, sd0
        c0, c1, _, var1 = line
        s2 = self.cfg.vehicle.stage2
        scale = -1.0 / (c1 * self.cfg.mars.g0 * s2.isp)
        rel = math.sqrt(var1) / abs(c1)
        rel = math.hypot(rel, 2.0 * c0 * self.bias_sigma)  # the bias tilt: d(slope)/slope ~ 2 y sigma_bias
        sd = max(rel * scale, 1e-9)
        w0, w1 = sd0**-2, sd**-2
        return (w0 * mean0 + w1 * scale) / (w0 + w1), (w0 + w1) ** -0.5

    def knowledge(self, t: float, m: float, phase: str, eta2: float) -> StageKnowledge:
        """What a replan from the navigation state (t, m) in ``phase`` plans stage 2 with."""
        isp_scale, isp_sd = self.isp()
        thrust_scale = 1.0
        line = self._line()
        if phase == "orbit" and line is not None and eta2 > 0.0:
            y = line[0] + line[1] * (t - self.fit.t_ref)  # type: ignore[union-attr]
            ts = m / y / (eta2 * self.cfg.vehicle.stage2.thrust) if y > 0.0 else math.nan
            thrust_scale = ts if 0.8 <= ts <= 1.2 else 1.0  # outside: not the engine's dispersion, not trusted
        return StageKnowledge(thrust_scale, min(max(isp_scale, 0.9), 1.1), self.reserve(m, phase, isp_sd))

    def reserve(self, m: float, phase: str, isp_sd: float) -> float:
        """``reserve_sigma`` x sigma of the propellant the rest of the stage-2 burn needs [kg]."""
        veh = self.cfg.vehicle
        floor = veh.final_mass_floor
        m2 = m if phase == "orbit" else veh.upper_mass
        if not m2 > floor:
            return 0.0
        sd = math.hypot(floor / m2 * self.mass_sigma, floor * math.log(m2 / floor) * isp_sd)
        return self.settings.reserve_sigma * sd
