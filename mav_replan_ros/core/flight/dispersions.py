"""The truth model's dispersions: one concrete draw per flight, from config/dispersions.yaml.

A :class:`Dispersion` holds the drawn values the simulator flies (SI; scales are factors on the
planner's values): the density rho_model(h) x ``density_scale`` x exp(p(h)) with p the altitude
perturbation of :class:`DensityPerturbation`; each stage's thrust and Isp; the lift-off mass and
both stages' propellant loads; the IMU's white noise and bias; and the 1-sigma navigation errors
of the state the replanner receives (:func:`nav_error`). ``Dispersion.none()`` is the planner's
own model: a flight with it is the undispersed flight, bit for bit.

:func:`draw_dispersion` draws from a seeded generator in a fixed order, so a seed is one flight's
dispersions whatever the caller does with them. Normal draws are clipped at ``truncate_sigma``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..config.params import Config, DispersionSettings, StageParams, load_dispersion_settings

# The IMU and state sample rate [Hz] the graph (GraphScenario.sample_rate_hz, the simulator node's
# imu_rate_hz), the Monte Carlo and the ROS-free closed loop fly unless told another. Measured
# against 50 Hz: the no-fault orbit moves by <= 1.5 m and detection comes 0.34 s later; a flight
# costs a fifth of the wall time. The IMU's white noise when the dispersions draw none is
# dispersions.yaml's ``imu.noise_m_s2``.
IMU_RATE_HZ = 10.0

# the order of the normal draws of one flight (the generator's first len(_NORMALS) + 3 numbers);
# _LAST_NORMALS come after the density's harmonics, so adding one leaves every earlier draw of a seed
_NORMALS = ("density_scale", "thrust1", "thrust2", "isp1", "isp2", "liftoff_mass", "prop1_load", "nav_mass")
_LAST_NORMALS = ("prop2_load",)


@dataclass(frozen=True)
class DensityPerturbation:
    """p(h), the altitude-dependent part of ln(rho / rho_model):

        p(h) = s(h) sum_k c_k sin(2 pi h / lambda_k + phi_k),  s(h) = s0 + (s1 - s0) min(h / h_top, 1)

    with c_k = z_k sqrt(2 / K), z_k a standard normal draw and phi_k uniform, so that p(h) has the
    1 sigma s(h) over flights at every altitude. No harmonics: p = 0.
    """

    wavelengths_m: tuple[float, ...] = ()
    coefficients: tuple[float, ...] = ()
    phases_rad: tuple[float, ...] = ()
    sigma_surface: float = 0.0  # s0
    sigma_top: float = 0.0  # s1
    top_m: float = 1.0  # h_top [m]: the envelope is s1 above it

    def __call__(self, h: float) -> float:
        """p(h) at altitude h [m]."""
        if not self.coefficients:
            return 0.0
        frac = min(max(h, 0.0) / self.top_m, 1.0)
        waves = sum(
            c * math.sin(2.0 * math.pi * h / lam + ph)
            for lam, c, ph in zip(self.wavelengths_m, self.coefficients, self.phases_rad)
        )
        return (self.sigma_surface + (self.sigma_top - self.sigma_surface) * frac) * waves


@dataclass(frozen=True)
class Dispersion:
    """One flight's draws. Factors are relative to the configured values (1.0: as configured)."""

    density_scale: float = 1.0  # on the whole density profile
    density: DensityPerturbation = field(default_factory=DensityPerturbation)
    thrust_scale: tuple[float, float] = (1.0, 1.0)  # stage 1, stage 2
    isp_scale: tuple[float, float] = (1.0, 1.0)
    liftoff_mass_delta_kg: float = 0.0  # stage 1 (structure, residuals): dropped at separation
    prop1_scale: float = 1.0  # stage-1 propellant load (the lift-off mass changes with it)
    prop2_scale: float = 1.0  # stage-2 propellant load (the upper stage's dry mass is vehicle.yaml's)
    imu_noise_mps2: float = 0.0  # white, 1 sigma per axis per sample
    imu_bias_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)  # MCI axes
    nav_position_m: float = 0.0  # 1 sigma per axis of the navigation state
    nav_velocity_mps: float = 0.0
    nav_mass_kg: float = 0.0  # the navigation mass estimate's bias, one draw per flight

    @classmethod
    def none(cls) -> Dispersion:
        """The planner's model, a perfect IMU and perfect navigation."""
        return cls()

    def density_factor(self, h: float) -> float:
        """rho_truth / rho_model at altitude h [m]: the drag's factor."""
        return self.density_scale * math.exp(self.density(h))

    def thrust(self, cfg: Config, stage: int) -> float:
        """Rated thrust [N] of stage 1 or 2 as flown."""
        return _stage(cfg, stage).thrust * self.thrust_scale[stage - 1]

    def isp(self, cfg: Config, stage: int) -> float:
        """Isp [s] of stage 1 or 2 as flown."""
        return _stage(cfg, stage).isp * self.isp_scale[stage - 1]

    def imu_measurement(self, f: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """An accelerometer sample of the specific force ``f`` [m/s^2]: f + white noise + bias."""
        return f + rng.normal(0.0, self.imu_noise_mps2, 3) + np.asarray(self.imu_bias_mps2)

    def as_dict(self) -> dict:
        """The draws for a record (plain floats and lists)."""
        d = asdict(self)
        d["density"] = {k: list(v) if isinstance(v, tuple) else v for k, v in d["density"].items()}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def told_config(cfg: Config, disp: Dispersion, density_factor: float | None = None) -> Config:
    """``cfg`` told the vehicle and atmosphere that ``disp`` flies: an omniscient planner's model.

    Each stage's thrust and Isp as flown; stage 1's dry mass carries the lift-off mass error and
    both propellant loads are scaled, as ``simulation.VehicleSim.at_launch`` flies them (stage 1's
    error leaves at separation); the density is scaled by ``density_factor``, by default the
    profile's scale ``disp.density_scale`` (the altitude perturbation has no place in the planner's
    exponential model: a caller may fold in its drag-weighted mean). Navigation and IMU errors
    are not the vehicle's: they are left out.
    """
    v, mars = cfg.vehicle, cfg.mars
    s1 = replace(
        v.stage1,
        thrust=disp.thrust(cfg, 1),
        isp=disp.isp(cfg, 1),
        dry_mass=v.stage1.dry_mass + disp.liftoff_mass_delta_kg,
        propellant=v.stage1.propellant * disp.prop1_scale,
    )
    s2 = replace(
        v.stage2, thrust=disp.thrust(cfg, 2), isp=disp.isp(cfg, 2), propellant=v.stage2.propellant * disp.prop2_scale
    )
    scale = disp.density_scale if density_factor is None else density_factor
    return replace(cfg, vehicle=replace(v, stage1=s1, stage2=s2), mars=replace(mars, rho0=mars.rho0 * scale))


def dispersion_from_dict(d: dict[str, Any]) -> Dispersion:
    """The :class:`Dispersion` of a record (:meth:`Dispersion.as_dict`); a key it does not have,
    or lacks, is a TypeError."""

    def tuples(m: dict[str, Any]) -> dict[str, Any]:
        return {k: tuple(v) if isinstance(v, list) else v for k, v in m.items()}

    return Dispersion(
        **tuples({k: v for k, v in d.items() if k != "density"})
        | {"density": DensityPerturbation(**tuples(d["density"]))}
    )


def _stage(cfg: Config, stage: int) -> StageParams:
    return cfg.vehicle.stage1 if stage == 1 else cfg.vehicle.stage2


def dispersion_at(cfg: Config, z: Mapping[str, float], settings: DispersionSettings | None = None) -> Dispersion:
    """The dispersion with each normal draw of ``z`` (names of ``_NORMALS`` and ``_LAST_NORMALS``, in sigmas of
    ``settings``, default ``cfg.dispersions``) and every other one at its mean: no density
    perturbation, a perfect IMU and navigation. Unknown names are refused."""
    s = settings if settings is not None else cfg.dispersions
    names = _NORMALS + _LAST_NORMALS
    unknown = set(z) - set(names)
    if unknown:
        raise ValueError(f"unknown draws {sorted(unknown)}: names are {', '.join(names)}")
    g = dict.fromkeys(names, 0.0) | dict(z)
    return Dispersion(
        density_scale=math.exp(s.density_scale_sigma * g["density_scale"]),
        thrust_scale=(1.0 + s.stage1.thrust_sigma * g["thrust1"], 1.0 + s.stage2.thrust_sigma * g["thrust2"]),
        isp_scale=(1.0 + s.stage1.isp_sigma * g["isp1"], 1.0 + s.stage2.isp_sigma * g["isp2"]),
        liftoff_mass_delta_kg=s.liftoff_mass_sigma * g["liftoff_mass"],
        prop1_scale=1.0 + s.prop1_load_sigma * g["prop1_load"],
        prop2_scale=1.0 + s.prop2_load_sigma * g["prop2_load"],
        nav_mass_kg=s.nav_mass_sigma * g["nav_mass"],
    )


def draw_dispersion(cfg: Config, rng: np.random.Generator, settings: DispersionSettings | None = None) -> Dispersion:
    """One flight's dispersions from ``settings`` (default: ``cfg.dispersions``), drawn from ``rng``
    in a fixed order: the normals of ``_NORMALS``, the IMU bias (3), the density harmonics'
    amplitudes (K), their phases (K, uniform), then the normals of ``_LAST_NORMALS``."""
    s = settings if settings is not None else cfg.dispersions
    n = len(s.density_wavelengths)

    def normals(count: int) -> np.ndarray:
        return np.clip(rng.standard_normal(count), -s.truncation, s.truncation)

    z = dict(zip(_NORMALS, normals(len(_NORMALS)).tolist()))
    bias = normals(3) * s.imu_bias_sigma
    coeff = normals(n) * math.sqrt(2.0 / n) if n else np.zeros(0)
    phases = rng.uniform(0.0, 2.0 * math.pi, n)
    z |= dict(zip(_LAST_NORMALS, normals(len(_LAST_NORMALS)).tolist()))
    density = DensityPerturbation(
        s.density_wavelengths,
        tuple(coeff.tolist()),
        tuple(phases.tolist()),
        s.density_sigma_surface,
        s.density_sigma_top,
        cfg.mars.atmosphere_top,
    )
    return replace(
        dispersion_at(cfg, z, s),
        density=density,
        imu_noise_mps2=s.imu_noise,
        imu_bias_mps2=(float(bias[0]), float(bias[1]), float(bias[2])),
        nav_position_m=s.nav_position_sigma,
        nav_velocity_mps=s.nav_velocity_sigma,
    )


def dispersion_settings(cfg: Config, choice: str) -> DispersionSettings | None:
    """What ``dispersions: default | none | FILE`` names: ``cfg.dispersions``, None (fly
    ``Dispersion.none()``), or the settings of a YAML file."""
    if choice == "default":
        return cfg.dispersions
    if choice == "none":
        return None
    return load_dispersion_settings(choice)


def nav_error(disp: Dispersion, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """One navigation error (dr [m] (3,), dv [m/s] (3,), dm [kg]) to add to a true state handed to
    the replanner: white in position and velocity (one draw per state), the flight's bias in mass
    (an integrated-flow estimate drifts, it does not jump); zeros for ``Dispersion.none()``."""
    dr = rng.normal(0.0, disp.nav_position_m, 3)
    dv = rng.normal(0.0, disp.nav_velocity_mps, 3)
    return dr, dv, disp.nav_mass_kg
