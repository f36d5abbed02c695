"""Engine rules, written once: mass flow, specific impulse and burn time (paper eq. 5).

A stage of thrust T [N] and specific impulse Isp [s] burns m_dot = T / (Isp g0) [kg/s], with g0
the standard gravity of ``mars.yaml`` (``Config.mars.g0``). At eta T the flow scales with eta.
"""

from __future__ import annotations

import math

from ..config.params import Config


def mass_flow(thrust_n: float, isp_s: float, g0: float) -> float:
    """m_dot = T / (Isp g0) [kg/s]; 0 for an engine that is off (T = 0, or Isp not > 0)."""
    if thrust_n == 0.0 or not isp_s > 0.0:
        return 0.0
    return thrust_n / (isp_s * g0)


def specific_impulse(thrust_n: float, mdot_kg_s: float, g0: float) -> float:
    """Isp = T / m_dot / g0 [s], the inverse of :func:`mass_flow`; 0 for a coast (m_dot = 0).

    Divided in this order, the Isp of a stage's own mass flow is its configured Isp more often
    than T / (m_dot g0) is, so a plan's phases read back (JSON, message) burn the same flow.
    """
    return thrust_n / mdot_kg_s / g0 if mdot_kg_s > 0.0 else 0.0


def stage1_mass_flow(cfg: Config, eta: float) -> float:
    """Stage 1 at eta T1 [kg/s]."""
    s1 = cfg.vehicle.stage1
    return mass_flow(eta * s1.thrust, s1.isp, cfg.mars.g0)


def stage2_mass_flow(cfg: Config) -> float:
    """Stage 2 at T2 [kg/s]."""
    s2 = cfg.vehicle.stage2
    return mass_flow(s2.thrust, s2.isp, cfg.mars.g0)


def stage1_burn_time(cfg: Config, propellant_kg: float, eta: float) -> float:
    """Seconds stage 1 takes to burn ``propellant_kg`` at eta T1; infinite with no thrust (eta = 0:
    the stage never burns out, and nothing divides by its zero flow)."""
    mdot = stage1_mass_flow(cfg, eta)
    return propellant_kg / mdot if mdot > 0.0 else math.inf


def stage1_burn_time_left(cfg: Config, m: float, eta: float, margin_kg: float = 0.0) -> float:
    """Seconds stage 1 burns at eta T1 from vehicle mass ``m`` [kg] until ``margin_kg`` before its
    burn-out (the propellant left: m less the stage-1 burn-out mass; none below it)."""
    return stage1_burn_time(cfg, max(m - cfg.vehicle.stage1_burnout_mass - margin_kg, 0.0), eta)
