"""The replanning problem: fault state, phase structure and nondimensionalisation.

A replan starts from a vehicle state (t0, r0, v0, m0) in one of the three flight phases of
Section II-A, and flies the phases still ahead of it:

- in the stage-1 burn ("ascent", stage 1 at eta T1): ascent until stage-1 propellant is gone (its
  end t1f fixed by the mass flow), coast until t2f, stage-1 drop (m_3,0 = m_2,f - m_1,dry, eq. 6)
  and the stage-2 burn until t3f -- the paper's three phases;
- in the coast: the coast until t2f (free, from now on), the drop, then the stage-2 burn;
- in the stage-2 burn ("orbit"): the rest of that burn, from the current mass, until t3f (free).

Stage 2 burns at eta2 T2 (eta2 = 1 unless a stage-2 fault is in force), with T2 and its Isp as the
guidance knows them (:class:`StageKnowledge`). A thrust fraction below
``eta_floor`` (solver.yaml) on a stage still to burn is no thrust: there is nothing to plan with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..model.dynamics import Model, Scaling
from ..model.phases import FLIGHT_PHASES, remaining_from
from ..model.propulsion import mass_flow, stage1_burn_time_left

# The phases still to fly from a state in each flight phase, in flight order.
PHASE_STRUCTURES: dict[str, tuple[str, ...]] = {p: remaining_from(p) for p in FLIGHT_PHASES}


@dataclass(frozen=True)
class StageKnowledge:
    """What the guidance knows of stage 2 beyond vehicle.yaml (:mod:`..flight.vehicle_estimate`):
    its rated thrust and specific impulse as factors on the configured ones, and the propellant
    the plan leaves unburnt [kg] (it raises the final-mass floor of eq. 13). The default is
    vehicle.yaml's stage 2 with no reserve."""

    thrust_scale: float = 1.0
    isp_scale: float = 1.0
    reserve_kg: float = 0.0


@dataclass(frozen=True)
class FaultState:
    """Vehicle state at the start of a replan (SI, MCI) and the fault it suffers.

    t: time since launch [s]; r [m], v [m/s] (3,); m [kg]; eta: remaining stage-1 thrust
    fraction in force from t on; t_fail: when the fault happened (<= t); phase: the flight phase
    the state is in ("ascent": stage 1 burning, "coast", "orbit": stage 2 burning); eta2: the
    stage-2 thrust fraction in force; stage2: what is known of stage 2 (:class:`StageKnowledge`);
    direction: the thrust direction in force at t (3,), from which the replan's burn starts and
    turns at most vehicle.yaml's slew rate (:mod:`.slew`); None when nothing steers at t (the
    coast) or nothing is in force.
    """

    t: float
    r: np.ndarray = field(compare=False)
    v: np.ndarray = field(compare=False)
    m: float
    eta: float
    t_fail: float
    phase: str = "ascent"
    eta2: float = 1.0
    stage2: StageKnowledge = StageKnowledge()
    direction: np.ndarray | None = field(default=None, compare=False)

    def as_dict(self) -> dict:
        return {
            "t_s": self.t,
            "r_m": list(map(float, self.r)),
            "v_mps": list(map(float, self.v)),
            "m_kg": self.m,
            "phase": self.phase,
        }


def no_thrust_reason(cfg: Config, fs: FaultState) -> str:
    """Why ``fs`` leaves nothing to plan with (a stage still to burn below ``eta_floor``), or ''."""
    floor = cfg.solver.eta_floor
    if fs.phase == "ascent" and fs.eta < floor:
        return f"no thrust: stage-1 eta {fs.eta:g} is below the floor {floor:g}"
    if fs.eta2 < floor:
        return f"no thrust: stage-2 eta {fs.eta2:g} is below the floor {floor:g}"
    return ""


def _validate_numbers(cfg: Config, fs: FaultState) -> None:
    """Thrust fractions, vectors and times: finite and in range."""
    if fs.phase not in PHASE_STRUCTURES:
        raise InputError(f"phase must be one of {', '.join(PHASE_STRUCTURES)}, got {fs.phase!r}")
    for name, eta in (("eta", fs.eta), ("eta2", fs.eta2)):
        if not (isinstance(eta, (int, float)) and math.isfinite(eta)):
            raise InputError(f"{name} must be a finite number in [0, 1], got {eta!r}")
        if not 0.0 <= eta <= 1.0:
            raise InputError(f"{name} must be in [0, 1], got {eta:g}")
    for name, vec in (("position", fs.r), ("velocity", fs.v)):
        arr = np.asarray(vec, dtype=float)
        if arr.shape != (3,):
            raise InputError(f"{name} must have 3 components, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} has non-finite components: {arr.tolist()}")
    k = fs.stage2
    if fs.direction is not None:
        d = np.asarray(fs.direction, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or abs(float(np.linalg.norm(d)) - 1.0) > 1e-6:
            raise InputError(f"the thrust direction in force must be a finite unit 3-vector, got {d.tolist()}")
    for name, val, lo, hi in (
        ("stage-2 thrust scale", k.thrust_scale, 0.5, 1.5),
        ("stage-2 Isp scale", k.isp_scale, 0.8, 1.2),
        ("propellant reserve", k.reserve_kg, 0.0, 10.0),
    ):
        if not (math.isfinite(val) and lo <= val <= hi):
            raise InputError(f"{name} must be in [{lo:g}, {hi:g}], got {val!r}")
    for name, val in (("time", fs.t), ("fault time", fs.t_fail), ("mass", fs.m)):
        if not math.isfinite(val):
            raise InputError(f"{name} must be finite, got {val!r}")
    if fs.t < 0.0 or fs.t_fail < 0.0:
        raise InputError("times must be at or after launch (t >= 0)")
    if fs.t_fail > fs.t + 1e-9:
        raise InputError(f"fault time {fs.t_fail:g} s is after the state time {fs.t:g} s")
    alt = float(np.linalg.norm(fs.r)) - cfg.mars.radius
    if alt < -1.0:
        raise InputError(f"state is below the surface of Mars (altitude {alt / 1e3:.3f} km)")


def _validate_mass(cfg: Config, fs: FaultState) -> None:
    """The mass fits the flight phase: propellant left in the stage that burns next."""
    veh = cfg.vehicle
    if fs.m <= 0.0:
        raise InputError(f"mass must be positive, got {fs.m:g} kg")
    if fs.m > veh.liftoff_mass + 1e-6:
        raise InputError(f"mass {fs.m:g} kg exceeds the lift-off mass {veh.liftoff_mass:g} kg")
    if fs.phase == "ascent":
        burnout = veh.stage1_burnout_mass
        if fs.m < burnout - 1e-6:
            raise InputError(f"mass {fs.m:g} kg is below the stage-1 burn-out mass {burnout:g} kg")
        if fs.m <= burnout + 1e-3:
            raise InputError("no fault: stage 1 already burnt out (a state after burn-out is in the coast phase)")
    elif stage2_ignition_mass(cfg, fs) <= veh.final_mass_floor + 1e-3:
        raise InputError(
            f"no stage-2 propellant left at mass {fs.m:g} kg (floor {veh.final_mass_floor:g} kg after the drop)"
        )


def validate_fault(cfg: Config, fs: FaultState) -> None:
    """Raise :class:`InputError` with a one-line reason when the fault state is not usable input
    (a state with no thrust left is usable: see :func:`no_thrust_reason`)."""
    _validate_numbers(cfg, fs)
    _validate_mass(cfg, fs)


def stage2_ignition_mass(cfg: Config, fs: FaultState) -> float:
    """m_3,0 [kg]: stage 2 full after the drop (eq. 6) from the ascent, the state's mass less the
    stage-1 dry mass from the coast, the state's mass itself in the stage-2 burn."""
    veh = cfg.vehicle
    if fs.phase == "ascent":
        return veh.upper_mass
    return fs.m - veh.stage1.dry_mass if fs.phase == "coast" else fs.m


@dataclass(frozen=True)
class PhaseSetup:
    """Everything fixed about one replan, in solver (nondimensional) units where noted.

    Times are measured from the replan start: the ascent (when flown) ends at t1, the coast (when
    flown) at the free t2, the stage-2 burn at the free t3; without a coast the burn runs from 0.
    """

    cfg: Config
    scale: Scaling
    model: Model  # nondimensional, continuous density cut-off
    fault: FaultState
    phases: tuple[str, ...]  # the phases still to fly, in flight order (PHASE_STRUCTURES)
    r0: np.ndarray  # nd
    v0: np.ndarray  # nd
    m0: float  # nd
    t1: float  # nd duration of the ascent (fixed: propellant-limited); 0 without one
    thrust1: float  # nd force eta T1 (0 without an ascent)
    mdot1: float  # nd
    thrust3: float  # nd force eta2 T2
    mdot3: float  # nd
    thrust3_n: float  # eta2 T2 [N]
    mdot3_kg_s: float  # its mass flow [kg/s]
    m30: float  # nd mass at stage-2 ignition (the current mass when already burning)
    burn_max: float  # nd: t3f - t2f at which m_3,f hits the floor (eq. 13)
    a_star: float  # nd (1)
    v_star: float  # nd (1)
    normal: np.ndarray

    @classmethod
    def build(cls, cfg: Config, fault: FaultState) -> PhaseSetup:
        """The setup of a replan from ``fault``; InputError for unusable input or no thrust."""
        validate_fault(cfg, fault)
        why = no_thrust_reason(cfg, fault)
        if why:
            raise InputError(why + " (replan returns a type-D plan for it)")
        sc = Scaling.from_config(cfg)
        model = Model.from_mars(cfg.mars, continuous_cutoff=True, taper=cfg.solver.density_taper).scaled(sc)
        veh, g0 = cfg.vehicle, cfg.mars.g0
        s1, s2 = veh.stage1, veh.stage2
        phases = PHASE_STRUCTURES[fault.phase]
        thrust1_si = fault.eta * s1.thrust if "ascent" in phases else 0.0
        mdot1_si = mass_flow(thrust1_si, s1.isp, g0)
        known = fault.stage2
        thrust3_si = fault.eta2 * s2.thrust * known.thrust_scale
        mdot3_si = mass_flow(thrust3_si, s2.isp * known.isp_scale, g0)
        t1_si = stage1_burn_time_left(cfg, fault.m, fault.eta) if mdot1_si > 0.0 else 0.0
        m30 = stage2_ignition_mass(cfg, fault)
        return cls(
            cfg=cfg,
            scale=sc,
            model=model,
            fault=fault,
            phases=phases,
            r0=np.asarray(fault.r, float) / sc.length,
            v0=np.asarray(fault.v, float) / sc.speed,
            m0=fault.m / sc.mass,
            t1=t1_si / sc.time,
            thrust1=thrust1_si / sc.force,
            mdot1=mdot1_si / sc.mass_flow,
            thrust3=thrust3_si / sc.force,
            mdot3=mdot3_si / sc.mass_flow,
            thrust3_n=thrust3_si,
            mdot3_kg_s=mdot3_si,
            m30=m30 / sc.mass,
            burn_max=(
                max(m30 - veh.final_mass_floor - cfg.solver.propellant_reserve - known.reserve_kg, 0.0) / mdot3_si
            )
            / sc.time,
            a_star=cfg.mission.target.radius / sc.length,
            v_star=math.sqrt(cfg.mars.mu / cfg.mission.target.radius) / sc.speed,
            normal=cfg.mission.target.normal,
        )

    @property
    def t2_min(self) -> float:
        """Earliest end of the coast (nd, from the replan start): t1f + min_coast after an ascent
        (a choice here, solver.yaml ``min_coast_s``; the paper has no coast bound), now from a
        coast state, and the burn's start (0) without a coast."""
        if "ascent" not in self.phases:
            return 0.0
        return self.t1 + self.cfg.solver.min_coast / self.scale.time

    def burn(self, name: str) -> tuple[float, float]:
        """(thrust, mass flow) (nd) of phase ``name``: eta T1 in the ascent, eta2 T2 in the orbit burn."""
        return {"ascent": (self.thrust1, self.mdot1), "coast": (0.0, 0.0), "orbit": (self.thrust3, self.mdot3)}[name]
