"""Terminal constraints (paper eq. 8-12), orbit elements and the four orbit types (Section II-C).

phi is made dimensionless before the penalty weights apply: with a* the target radius and
v* = sqrt(mu/a*),
    phi_1 = |r|/a* - 1,  phi_2 = |v|/v* - 1,  phi_3 = r.v/(a* v*),  phi_4 = r.1_h/a*,  phi_5 = v.1_h/v*.
Then each phi_i is a relative error or the sine of an angle (flight-path angle, out-of-plane
angles), the weights 1e7/1e7/1e7/6e5/6e5 compare like with like, and the ratio ~17 between shape
and plane rows encodes the redecision principle (altitude before plane). In the solver's units
(a* = 1, v* = 1) these are exactly |r| - 1, |v| - 1, r.v, r.1h, v.1h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.params import Config

ORBIT_TYPES = ("A", "B", "C", "D")
ORBIT_TYPE_NAMES = {
    "A": "original target orbit",
    "B": "rescue orbit I (target altitude, plane deviates)",
    "C": "rescue orbit II (below target altitude, at or above the safe altitude)",
    "D": "mission failure",
}
# each orbit type's colour (RGBA, 0-1), one palette for the 3D scene and the study figures: A green,
# B yellow, C orange, D red (best to worst)
ORBIT_TYPE_COLOURS = dict(
    zip(ORBIT_TYPES, ((0.2, 0.8, 0.2, 1.0), (0.95, 0.85, 0.1, 1.0), (1.0, 0.5, 0.0, 1.0), (0.9, 0.1, 0.1, 1.0)))
)


def terminal_constraints(r: np.ndarray, v: np.ndarray, a_star: float, v_star: float, normal: np.ndarray):
    """phi [5] (dimensionless, see module docstring) and its Jacobian d phi / d(r, v) [5, 6]."""
    rn = float(np.linalg.norm(r))
    vn = float(np.linalg.norm(v))
    phi = np.array(
        [
            rn / a_star - 1.0,
            vn / v_star - 1.0,
            float(r @ v) / (a_star * v_star),
            float(r @ normal) / a_star,
            float(v @ normal) / v_star,
        ]
    )
    J = np.zeros((5, 6))
    J[0, 0:3] = r / (rn * a_star)
    J[1, 3:6] = v / (vn * v_star)
    J[2, 0:3] = v / (a_star * v_star)
    J[2, 3:6] = r / (a_star * v_star)
    J[3, 0:3] = normal / a_star
    J[4, 3:6] = normal / v_star
    return phi, J


@dataclass(frozen=True)
class OrbitState:
    """Orbit of a terminal state (SI). Angles in rad; delta_* are against the target orbit."""

    altitude: float
    eccentricity: float
    inclination: float
    raan: float
    semi_major_axis: float
    perigee_altitude: float
    delta_h: float
    delta_i: float
    delta_raan: float

    def as_dict(self) -> dict:
        return {
            "altitude_km": self.altitude / 1e3,
            "eccentricity": self.eccentricity,
            "inclination_deg": math.degrees(self.inclination),
            "raan_deg": math.degrees(self.raan),
            "perigee_altitude_km": self.perigee_altitude / 1e3,
            "delta_h_km": self.delta_h / 1e3,
            "delta_i_deg": math.degrees(self.delta_i),
            "delta_raan_deg": math.degrees(self.delta_raan),
        }


def specific_energy(mu: float, r: np.ndarray, v: np.ndarray) -> float:
    """Specific orbital energy v^2/2 - mu/|r| [J/kg] (negative on a closed orbit: -mu/(2a))."""
    return 0.5 * float(np.dot(v, v)) - mu / float(np.linalg.norm(r))


def eccentricity_vector(mu: float, r: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The eccentricity vector ((v^2 - mu/|r|) r - (r.v) v) / mu of (r, v) [m, m/s], pointing to periapsis."""
    rn = float(np.linalg.norm(r))
    return ((float(v @ v) - mu / rn) * r - float(r @ v) * v) / mu


def semi_major_axis(mu: float, r: np.ndarray, v: np.ndarray) -> float:
    """-mu / (2 energy) [m] of (r, v) on a closed orbit; inf when unbound (energy >= 0)."""
    energy = specific_energy(mu, r, v)
    return -mu / (2.0 * energy) if energy < 0 else math.inf


def wrap_angle(x: float) -> float:
    """Wrap to [-pi, pi)."""
    return (x + math.pi) % (2.0 * math.pi) - math.pi


def orbit_state(cfg: Config, r: np.ndarray, v: np.ndarray) -> OrbitState:
    """Classical elements of (r, v) [m, m/s] and their deviations from the target orbit."""
    mu = cfg.mars.mu
    rn = float(np.linalg.norm(r))
    hvec = np.cross(r, v)
    hn = float(np.linalg.norm(hvec))
    e = float(np.linalg.norm(eccentricity_vector(mu, r, v)))
    a = semi_major_axis(mu, r, v)
    inc = math.acos(max(-1.0, min(1.0, hvec[2] / hn)))
    raan = math.atan2(hvec[0], -hvec[1]) % (2.0 * math.pi)
    rp = a * (1.0 - e) if math.isfinite(a) else hn**2 / (mu * (1.0 + e))
    tgt = cfg.mission.target
    alt = rn - cfg.mars.radius
    return OrbitState(
        altitude=alt,
        eccentricity=e,
        inclination=inc,
        raan=raan,
        semi_major_axis=a,
        perigee_altitude=rp - cfg.mars.radius,
        delta_h=rn - tgt.radius,
        delta_i=inc - tgt.inclination,
        delta_raan=wrap_angle(raan - tgt.raan),
    )


def _shape_ok(c, orbit: OrbitState) -> bool:
    """The shape rows met (eq. 8-10): target altitude and circular, within the tolerances ``c``."""
    return abs(orbit.delta_h) <= c.altitude_tol and orbit.eccentricity <= c.eccentricity_tol


def _plane_ok(c, orbit: OrbitState) -> bool:
    """The plane rows met (eq. 11-12): inclination and RAAN within ``c.plane_tol``."""
    return abs(orbit.delta_i) <= c.plane_tol and abs(orbit.delta_raan) <= c.plane_tol


def classify(cfg: Config, orbit: OrbitState | None, feasible: bool = True) -> str:
    """The orbit type of a terminal orbit by the redecision principle (Section II-C): the type of
    :func:`classify_with_reason`, which says why."""
    return classify_with_reason(cfg, orbit, feasible)[0]


def _not_an_orbit(orbit: OrbitState) -> str:
    """Why the terminal state is on no closed orbit above the surface, or "" when it is on one."""
    e, hp = orbit.eccentricity, orbit.perigee_altitude
    if not (math.isfinite(e) and math.isfinite(hp) and math.isfinite(orbit.altitude)):
        return "orbit elements are not finite"
    if e >= 1.0 or not math.isfinite(orbit.semi_major_axis):
        return f"escape trajectory: e = {e:.4g} >= 1, not a closed orbit"
    if hp < 0.0:
        return (
            f"suborbital: perigee {-hp / 1e3:.1f} km below the surface (altitude {orbit.altitude / 1e3:.1f} km, e = "
            f"{e:.4g})"
        )
    return ""


def classify_with_reason(cfg: Config, orbit: OrbitState | None, feasible: bool = True) -> tuple[str, str]:
    """The orbit type decided on an orbit (Section II-C) and why, from its elements.

    A: the terminal rows met (target altitude and circular, eq. 8-10) and the plane (eq. 11-12);
    B: the terminal rows met, plane off; C: a closed orbit, circular within the eccentricity
    tolerance, perigee at or above the safe altitude; D otherwise: no feasible plan, an escape
    (e >= 1) or suborbital (perigee below the surface) state, an orbit not circular, or a perigee
    below the safe altitude. Tolerances: mission.yaml ``classification``.
    """
    if not feasible or orbit is None:
        return "D", "no feasible plan"
    c = cfg.mission.classification
    why_not = _not_an_orbit(orbit)
    if why_not:
        return "D", why_not
    h_km, hp_km, e = orbit.altitude / 1e3, orbit.perigee_altitude / 1e3, orbit.eccentricity
    if _shape_ok(c, orbit) and _plane_ok(c, orbit):
        return "A", f"target orbit: {h_km:.2f} km, e = {e:.2g}, target plane"
    if _shape_ok(c, orbit):
        return (
            "B",
            (
                f"target altitude {h_km:.2f} km, e = {e:.2g}; plane off by {math.degrees(orbit.delta_i):.3f} deg in i, "
                f"{math.degrees(orbit.delta_raan):.3f} deg in RAAN"
            ),
        )
    if e > c.eccentricity_tol:
        return "D", f"not circular: e = {e:.4g} > {c.eccentricity_tol:g} ({h_km:.1f} km, perigee {hp_km:.1f} km)"
    safe_km = cfg.mission.safe_altitude / 1e3
    if orbit.perigee_altitude < cfg.mission.safe_altitude:
        return "D", f"perigee {hp_km:.1f} km below the safe altitude {safe_km:g} km"
    return (
        "C",
        (
            f"circular at {h_km:.1f} km ({orbit.delta_h / 1e3:+.1f} km from the target), e = {e:.2g}, perigee "
            f"{hp_km:.1f} km >= the safe altitude {safe_km:g} km"
        ),
    )


def decision_altitudes(cfg: Config) -> tuple[float, float, float]:
    """The altitudes [m] at which :func:`classify_with_reason` changes the type of a circular
    orbit: the safe altitude (C above, D below) and the edges of the target's altitude band
    (A or B inside, C outside)."""
    tol = cfg.mission.classification.altitude_tol
    h = cfg.mission.target.radius - cfg.mars.radius
    return cfg.mission.safe_altitude, h - tol, h + tol


def reached(cfg: Config, orbit_type: str, orbit: OrbitState | None) -> bool:
    """Whether a flown orbit reached the decided type, by mission.yaml ``reached``.

    A: |dh|, e and the plane within the tolerances; B: the same without the plane; C: e within the
    tolerance and perigee at or above ``perigee_min``; D: never.
    """
    if orbit is None or orbit_type not in ("A", "B", "C") or _not_an_orbit(orbit):
        return False
    r = cfg.mission.reached
    if orbit_type == "C":
        return orbit.eccentricity <= r.eccentricity_tol and orbit.perigee_altitude >= r.perigee_min
    return _shape_ok(r, orbit) and (orbit_type == "B" or _plane_ok(r, orbit))
