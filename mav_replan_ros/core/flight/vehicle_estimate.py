"""Stage 2 as it flies: thrust, specific impulse and mass from the IMU, and the reserve they still need.

In the orbit burn the accelerometer measures the thrust acceleration a = T / m (drag is modelled
and removed, as the detector does). At constant mass flow m_dot = T / (Isp g0),

    y(t) = 1 / a(t) = m(t) / T = y0 - (t - t0) / (Isp g0),

a line in time whose slope gives the Isp whatever the thrust fraction, and whose value gives m / T.
:class:`VehicleEstimator` fits that line by weighted least squares (sample variance ~ y^4 sigma_f^2;
the scatter of the residuals gives the scale) and combines the slope with the engine's prior (the
stage-2 Isp sigma of dispersions.yaml).

The mass has two independent sources. The navigation mass carries a bias no fit of a = T / m can
see (``navigation.mass_sigma_kg``). The rocket equation carries the upper stage's mass at
ignition, vehicle.yaml's to ``mass.prop2_load_sigma`` of its propellant, through the burn:
dm / dt = -m a / (Isp g0), so

    m(t) = m_ign exp(-dv(t) / (Isp g0)),    dv(t) = integral of a since ignition,

whatever the thrust did (a fault included). Its sigma comes from the load, the Isp's posterior
(times dv / (Isp g0)) and the accelerometer bias (times the burn time). The estimate weighs both by
their variances (:class:`MassEstimate`); a chain that has not heard the IMU for ``chain_stale_s``,
or is more than ``chain_gate_sigma`` from the navigation mass, is not used. Each replan gets the mass to
plan from and a :class:`~..scp.problem.StageKnowledge`:

- ``isp_scale``: the posterior Isp over vehicle.yaml's;
- ``thrust_scale``: the thrust that, with the estimated mass, gives the measured acceleration now
  (T = m / y(t)): the plan flies the vehicle's own acceleration profile;
- ``reserve_kg``: ``reserve_sigma`` x the 1-sigma uncertainty of the propellant left at the
  burn's end: the mass error shows there as x m_floor / m, the Isp error as m_floor times the
  remaining burn's ln(m / m_floor) plus the chain's share of dv / (Isp g0). It shrinks as the fit
  learns the Isp and as the burn proceeds. A flight that keeps A carries the reserve its burn
  will end with instead, ``keep_a_reserve_sigma`` x that sigma
  (:meth:`VehicleEstimator.reserve_at_burn_end`; the cycle's rule).

A stage-2 fault declaration starts a new line (the thrust changed; the Isp fitted so far becomes the
prior); the chain runs on. Samples within ``settle_s`` of ignition or of a declaration are not
fitted. Before the fit spans ``min_span_s`` the engine is vehicle.yaml's with the prior's
uncertainty. In the stage-1 burn the mass sets stage 1's burn time (the upper stage ignites with
vehicle.yaml's load): the navigation mass, which carries its bias, stage 1's lift-off error and the
upper stage's load error, weighed with the same less its offset at the pad from vehicle.yaml's
lift-off mass, which carries stage 1's propellant load error alone (the flow integrated since
lift-off). In the coast it is weighed with the loaded upper stage and stage 1's dry mass. Stage 1's
engine is not estimated: it burns to depletion and the replans in the orbit burn absorb its errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..config.params import Config
from ..model.dynamics import Model, accel
from ..model.propulsion import stage1_mass_flow
from ..scp.problem import StageKnowledge

MIN_THRUST_ACCEL = 0.5  # m/s^2: below this the engine is off (cut off or run dry), nothing to fit
PAD_S = 1.0  # s: a first stage-1 sample this soon after lift-off gives the pad's navigation mass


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


class MassEstimate(NamedTuple):
    """The mass a replan plans from [kg] and its 1 sigma [kg]; of that sigma, the share that is not
    the Isp's [kg]; the navigation mass's weight; dv / (Isp g0) since ignition (0 with no chain)."""

    m: float
    sigma: float
    sigma_not_isp: float
    nav_weight: float
    burnt: float


@dataclass
class DeltaV:
    """The thrust acceleration integrated since ignition [m/s] (trapezoids between thrusting
    samples; before the first, from halfway back to the sample before it)."""

    dv: float = 0.0
    t_ignition: float | None = None
    t_last: float = -math.inf  # the last thrusting sample
    a_last: float = 0.0
    t_seen: float = -math.inf  # the last sample of any kind

    def add(self, t: float, a: float | None) -> None:
        if a is not None:
            if self.t_ignition is None:
                self.t_ignition = t if not math.isfinite(self.t_seen) else 0.5 * (self.t_seen + t)
                self.dv += a * (t - self.t_ignition)
            elif t > self.t_last:
                self.dv += 0.5 * (a + self.a_last) * (t - self.t_last)
            self.t_last, self.a_last = t, a
        self.t_seen = max(self.t_seen, t)

    def at(self, t: float, stale_s: float) -> float | None:
        """dv at t (the last acceleration held to t); None when the last sample is more than
        ``stale_s`` old."""
        if self.t_ignition is None or not -1e-9 <= t - self.t_last <= stale_s:
            return None
        return self.dv + self.a_last * max(t - self.t_last, 0.0)


class VehicleEstimator:
    """Feeds on IMU samples with the navigation state of the same time; :meth:`knowledge` is what
    a replan plans with (module docstring)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.model = Model.from_mars(cfg.mars)
        self.settings = cfg.guidance.estimate
        d, veh = cfg.dispersions, cfg.vehicle
        self.prior = (1.0, d.stage2.isp_sigma)  # (Isp scale, its sigma)
        self.prior0 = max(d.stage2.isp_sigma, 1e-12)  # the engine's, before any declaration
        self.mass_sigma = d.nav_mass_sigma  # kg: the navigation mass's bias
        self.ignition_mass = (veh.upper_mass, d.prop2_load_sigma * veh.stage2.propellant)  # kg: (mean, sigma)
        self.bias_sigma = d.imu_bias_sigma  # m/s^2: an accelerometer bias tilts the line and the chain
        self.fit: LineFit | None = None
        self.fit_from = math.inf  # samples before this time are not fitted
        self.ignition: float | None = None
        self.chain = DeltaV()
        self.pad_offset: float | None = None  # kg: the navigation mass at lift-off less vehicle.yaml's
        self._ascent_seen = False

    def on_declaration(self, t: float) -> None:
        """A stage-2 fault declaration at t: the line fitted so far ends (its Isp becomes the prior)."""
        self.prior = self.isp()
        self.fit = None
        self.fit_from = t + self.settings.settle_s

    def update(self, t: float, f_meas, r, v, m: float, phase: str) -> None:
        """One IMU sample (specific force f_meas [m/s^2], MCI) with the navigation state at t."""
        if phase == "ascent" and not self._ascent_seen:
            self._ascent_seen = True
            if t <= PAD_S:  # the burn since lift-off at vehicle.yaml's flow
                self.pad_offset = m + stage1_mass_flow(self.cfg, 1.0) * t - self.cfg.vehicle.liftoff_mass
        if phase == "coast":
            self.chain.add(t, None)  # the chain's ignition lies between the coast's last sample and the burn's first
        if phase != "orbit":
            return
        a = thrust_acceleration(self.model, np.asarray(f_meas, float), np.asarray(r, float), np.asarray(v, float), m)
        thrusting = math.isfinite(a) and a > MIN_THRUST_ACCEL
        self.chain.add(t, a if thrusting else None)
        if self.ignition is None:
            self.ignition = t
            self.fit_from = t + self.settings.settle_s
        if t < self.fit_from or not thrusting:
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

    def mass(self, t: float, m_nav: float, phase: str) -> MassEstimate:
        """The mass at t from the navigation mass ``m_nav``: in the stage-1 burn weighed with the flow
        since the pad (:meth:`_ascent_mass`), in the coast with the loaded upper stage
        (:meth:`_coast_mass`), in the orbit burn with the rocket-equation chain; alone where there is
        no pad sample or no chain to use."""
        if phase == "coast":
            return self._coast_mass(m_nav)
        if phase == "ascent" and self.pad_offset is not None:
            return self._ascent_mass(m_nav)
        nav_only = MassEstimate(m_nav, self.mass_sigma, self.mass_sigma, 1.0, 0.0)
        dv = self.chain.at(t, self.settings.chain_stale_s) if phase == "orbit" else None
        if dv is None:
            return nav_only
        isp_scale, isp_sd = self.isp()
        ve = self.cfg.mars.g0 * self.cfg.vehicle.stage2.isp * isp_scale
        x = dv / ve
        m_ign, sd_ign = self.ignition_mass
        m_chain = m_ign * math.exp(-x)
        burn = max(t - self.chain.t_ignition, 0.0)  # type: ignore[operator]
        rel_not_isp = math.hypot(sd_ign / m_ign, self.bias_sigma * burn / ve)
        sd_chain = m_chain * math.hypot(rel_not_isp, x * isp_sd / isp_scale)
        if abs(m_chain - m_nav) > self.settings.chain_gate_sigma * math.hypot(sd_chain, self.mass_sigma):
            return nav_only
        w = sd_chain**2 / (sd_chain**2 + self.mass_sigma**2)
        not_isp = math.hypot(w * self.mass_sigma, (1.0 - w) * m_chain * rel_not_isp)
        return MassEstimate(w * m_nav + (1.0 - w) * m_chain, math.sqrt(w) * self.mass_sigma, not_isp, w, x)

    def _ascent_mass(self, m_nav: float) -> MassEstimate:
        """The stage-1 burn's mass, which sets the propellant stage 1 still holds (its burn time):
        the navigation mass (its bias, stage 1's lift-off error and the upper stage's load all on
        it) weighed with the same less its offset from vehicle.yaml's lift-off mass at the pad (the
        flow integrated since lift-off, off by stage 1's load alone)."""
        d, veh = self.cfg.dispersions, self.cfg.vehicle
        sd_nav = math.hypot(self.mass_sigma, d.liftoff_mass_sigma, self.ignition_mass[1])
        sd_flow = d.prop1_load_sigma * veh.stage1.propellant
        w = sd_flow**2 / (sd_flow**2 + sd_nav**2)
        m = m_nav - (1.0 - w) * self.pad_offset  # type: ignore[operator]
        sd = math.sqrt(w) * sd_nav
        return MassEstimate(m, sd, sd, w, 0.0)

    def _coast_mass(self, m_nav: float) -> MassEstimate:
        """The coast's mass: the navigation mass (its bias and stage 1's lift-off error, both still
        on) weighed with the upper stage's load plus stage 1's dry mass: the stage-2 mass a coast
        replan ignites with is the load's to its sigma, not the navigation mass's."""
        m_ign, sd_ign = self.ignition_mass
        sd_nav = math.hypot(self.mass_sigma, self.cfg.dispersions.liftoff_mass_sigma)
        w = sd_ign**2 / (sd_ign**2 + sd_nav**2)
        m = w * m_nav + (1.0 - w) * (m_ign + self.cfg.vehicle.stage1.dry_mass)
        return MassEstimate(m, math.sqrt(w) * sd_nav, math.sqrt(w) * sd_nav, w, 0.0)

    def knowledge(
        self, t: float, m_nav: float, phase: str, eta2: float, keeps_a: bool = False
    ) -> tuple[float, StageKnowledge]:
        """(the mass [kg], what stage 2 is known as) for a replan from the navigation state
        (t, m_nav) in ``phase``: with the reserve of what is known now (:meth:`reserve`), or for a
        flight that ``keeps_a``, the one the burn's end will need where smaller
        (:meth:`reserve_at_burn_end`)."""
        est = self.mass(t, m_nav, phase)
        isp_scale, isp_sd = self.isp()
        thrust_scale = 1.0
        line = self._line()
        if phase == "orbit" and line is not None and eta2 > 0.0:
            y = line[0] + line[1] * (t - self.fit.t_ref)  # type: ignore[union-attr]
            ts = est.m / y / (eta2 * self.cfg.vehicle.stage2.thrust) if y > 0.0 else math.nan
            thrust_scale = ts if 0.8 <= ts <= 1.2 else 1.0  # outside: not the engine's dispersion, not trusted
        reserve = self.reserve(est, phase, isp_sd)
        if keeps_a:
            reserve = min(reserve, self.reserve_at_burn_end(est, phase, isp_sd, eta2))
        known = StageKnowledge(thrust_scale, min(max(isp_scale, 0.9), 1.1), reserve)
        return est.m, known

    def _isp_share(self, est: MassEstimate, phase: str) -> tuple[float, float]:
        """(the stage-2 mass the burn goes on from [kg], the share of ln(m_ign / m_floor) an Isp
        error acts on: the remaining burn's and, where the chain carries the mass, its burnt part)."""
        veh = self.cfg.vehicle
        m2 = est.m if phase == "orbit" else veh.upper_mass
        return m2, math.log(m2 / veh.final_mass_floor) + (1.0 - est.nav_weight) * est.burnt

    def reserve(self, est: MassEstimate, phase: str, isp_sd: float) -> float:
        """``reserve_sigma`` x sigma of the propellant left at the stage-2 burn's end [kg], as known
        now. A mass error shows there as x m_floor / m (before ignition the load's: the replans
        ignite with the upper stage's mass); an Isp error as m_floor times :meth:`_isp_share`."""
        floor = self.cfg.vehicle.final_mass_floor
        m2, share = self._isp_share(est, phase)
        if not m2 > floor:
            return 0.0
        sd_mass = est.sigma_not_isp if phase == "orbit" else self.ignition_mass[1]
        sd = math.hypot(floor / m2 * sd_mass, floor * share * isp_sd)
        return self.settings.reserve_sigma * sd

    def reserve_at_burn_end(self, est: MassEstimate, phase: str, isp_sd: float, eta2: float) -> float:
        """``keep_a_reserve_sigma`` x sigma of the propellant left at the burn's end as the burn's last
        replans will know it: the Isp to the floor that the accelerometer bias leaves the fit
        (2 y sigma_bias on its slope, y = m_ign / T at ignition) combined with the prior, and the
        mass from the chain (the load, the bias over the whole burn) weighed with the navigation mass.
        What a flight that keeps A carries: should the burn find the vehicle weaker, A gives way to
        B by the plane steering not yet flown (:meth:`.cycle.GuidanceCycle.request`)."""
        veh, floor = self.cfg.vehicle, self.cfg.vehicle.final_mass_floor
        m2, share = self._isp_share(est, phase)
        if not m2 > floor:
            return 0.0
        m_ign, sd_ign = self.ignition_mass
        s2, g0 = veh.stage2, self.cfg.mars.g0
        thrust = max(eta2, 0.05) * s2.thrust
        rel_bias = 2.0 * m_ign / thrust * self.bias_sigma
        isp_end = min(isp_sd, (self.prior0**-2 + max(rel_bias, 1e-12) ** -2) ** -0.5)
        burn = (m_ign - floor) * s2.isp * g0 / thrust  # s: the whole burn at the thrust known now
        sd_chain = floor * math.hypot(sd_ign / m_ign, self.bias_sigma * burn / (s2.isp * g0))
        sd_mass = (sd_chain**-2 + self.mass_sigma**-2) ** -0.5
        return self.settings.keep_a_reserve_sigma * math.hypot(sd_mass, floor * share * isp_end)
