"""The schema of every file of ``config/``: frozen dataclasses whose fields carry their YAML key,
the file's unit and the bounds (see :mod:`.schema`); SI units inside.

The YAML files name their units in their keys (``radius_km``); the validator converts once, so
every field below is SI (m, m/s, kg, s, rad) unless its name says otherwise. A key no field
declares is an error, and so is a missing one: every value is written once, in its file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from .schema import entry_key, key, schema, section, yaml_file


@schema
class MarsParams:
    """Mars gravity, rotation and exponential atmosphere (paper eq. 2 and 4;
    docs/problem.md, 'Mars and environment')."""

    mu: float = key("mu_km3_s2", "km^3/s^2", gt=0)  # m^3/s^2
    radius: float = key("radius_km", "km", gt=0)  # m
    omega: float = key("omega_rad_s", "rad/s")  # rad/s about MCI +z
    g0: float = key("g0_m_s2", "m/s^2", gt=0)  # m/s^2
    rho0: float = key("rho0_kg_m3", "kg/m^3", ge=0)  # kg/m^3
    scale_height: float = key("scale_height_km", "km", gt=0)  # m
    atmosphere_top: float = key("atmosphere_top_km", "km", gt=0)  # m
    cd: float = key("drag_coefficient", ge=0)
    area: float = key("reference_area_m2", "m^2", ge=0)  # m^2

    @property
    def omega_vec(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.omega])


@schema
class StageParams:
    dry_mass: float = key("dry_mass_kg", "kg", gt=0)  # kg
    propellant: float = key("propellant_kg", "kg", gt=0)  # kg
    isp: float = key("isp_s", "s", gt=0)  # s
    thrust: float = key("thrust_N", "N", gt=0)  # N


@schema
class VehicleParams:
    payload: float = key("payload_kg", "kg", ge=0)  # kg
    stage1: StageParams = section("stage1")
    stage2: StageParams = section("stage2")
    slew_rate: float = key("slew_rate_deg_s", "deg/s", gt=0, le=180)  # rad/s: how fast the thrust direction may turn

    @property
    def liftoff_mass(self) -> float:
        s1, s2 = self.stage1, self.stage2
        return s1.dry_mass + s1.propellant + s2.dry_mass + s2.propellant + self.payload

    @property
    def upper_mass(self) -> float:
        """Mass after stage-1 separation, stage 2 full: m_3,0 (eq. 6)."""
        return self.stage2.dry_mass + self.stage2.propellant + self.payload

    @property
    def stage1_burnout_mass(self) -> float:
        """Vehicle mass when stage-1 propellant is gone (stage 1 still attached)."""
        return self.upper_mass + self.stage1.dry_mass

    @property
    def final_mass_floor(self) -> float:
        """m_2,dry + m_payload: the lower bound on the final mass (eq. 13)."""
        return self.stage2.dry_mass + self.payload


@schema
class TargetOrbit:
    radius: float = key("altitude_km", "km", gt=0, plus="mars.radius")  # a* = R_M + h*, m
    inclination: float = key("inclination_deg", "deg", gt=0, le=180)  # rad
    raan: float = key("raan_deg", "deg")  # rad

    @property
    def normal(self) -> np.ndarray:
        """1_h: unit orbit normal in MCI, [sin W sin i, -cos W sin i, cos i] (after eq. 12)."""
        i, w = self.inclination, self.raan
        return np.array([math.sin(w) * math.sin(i), -math.cos(w) * math.sin(i), math.cos(i)])


@schema
class Classification:
    altitude_tol: float = key("altitude_tol_km", "km", gt=0)  # m
    eccentricity_tol: float = key("eccentricity_tol", gt=0, lt=1)
    plane_tol: float = key("plane_tol_deg", "deg", gt=0)  # rad


@schema
class ReachedTolerances:
    """When a flown orbit is the decided one (mission.yaml ``reached``): A within altitude, eccentricity
    and plane; B the same without the plane; C eccentricity and a perigee floor; D never."""

    altitude_tol: float = key("altitude_tol_km", "km", gt=0)  # m, |h - h*| (A, B)
    eccentricity_tol: float = key("eccentricity_tol", gt=0, lt=1)  # (A, B, C)
    plane_tol: float = key("plane_tol_deg", "deg", gt=0)  # rad, |i - i*| and |RAAN - RAAN*| (A)
    perigee_min: float = key("perigee_min_km", "km", gt=0)  # m, perigee altitude (C)


@schema
class MissionParams:
    launch_r: np.ndarray = key("launch.r_km", "km", length=3, compare=False)  # m, MCI
    target: TargetOrbit = section("target")
    safe_altitude: float = key("safe_altitude_km", "km", gt=0)  # m
    classification: Classification = section("classification")
    reached: ReachedTolerances = section("reached")


@schema
class TrustRegion:
    u0: float = key("initial.u", gt=0)
    t0: float = key("initial.t_s", "s", gt=0)  # s
    u_min: float = key("min.u", gt=0)
    t_min: float = key("min.t_s", "s", gt=0)  # s
    u_max: float = key("max.u", gt=0)
    t_max: float = key("max.t_s", "s", gt=0)  # s
    shrink: float = key("shrink", gt=0, lt=1)
    grow: float = key("grow", gt=1)
    accept_ratio: float = key("accept_ratio", ge=0, lt=1)
    grow_ratio: float = key("grow_ratio", gt=0, le=1)
    u0_warm: float = key("initial_warm.u", gt=0)  # initial radii for a close guess (Guess.close)
    t0_warm: float = key("initial_warm.t_s", "s", gt=0)  # s
    shrink_on_turn: bool = key(
        "shrink_on_turn"
    )  # a time step at the radius that turns back on the last one shrinks the time radius
    edge: float = key("edge", gt=0, le=1)  # a step beyond this fraction of a radius reached the region's boundary


@schema
class Tolerances:
    position: float = key("position_m", "m", gt=0)  # m
    velocity: float = key("velocity_m_s", "m/s", gt=0)  # m/s
    mass: float = key("mass_kg", "kg", gt=0)  # kg
    control: float = key("control", gt=0)
    time: float = key("time_s", "s", gt=0)  # s


@schema
class VerificationParams:
    method: str = key(
        "method", choices=("DOP853", "RK45")
    )  # the re-integration's integrator (reintegration.INTEGRATORS)
    rtol: float = key("rtol", gt=0, lt=1)  # its relative tolerance; atol = rtol x (1e7 m, 1e4 m/s, 100 kg)
    position_tol: float = key("position_tol_m", "m", gt=0)  # m
    velocity_tol: float = key("velocity_tol_m_s", "m/s", gt=0)  # m/s
    angle_tol: float = key("angle_tol_deg", "deg", gt=0)  # rad
    max_steps: int = key(
        "max_steps", ge=1, le=10_000_000
    )  # integrator steps of one re-integrated flight (reintegration.fly)
    wall_budget_s: float = key("wall_budget_s", "s", gt=0)  # s of wall time of one re-integrated flight


@schema
class SolverParams:
    nodes: int = key("nodes", ge=4, le=400)  # CGL nodes per phase, N
    trust: TrustRegion = section("trust_region")
    tol: Tolerances = section("tolerances")
    weights: tuple[float, ...] = key("penalty_weights", length=5, gt=0)
    max_iterations: int = key("max_iterations", ge=1, le=10_000)
    time_budget: float = key("time_budget_s", "s", gt=0)  # s
    linearisation: str = key("linearisation", choices=("exact", "frozen"))
    picard_tol: float = key("picard.tol", gt=0, lt=1)
    picard_max_iter: int = key("picard.max_iter", ge=1, le=10_000)
    min_coast: float = key("min_coast_s", "s", ge=0)  # s
    density_taper: float = key("density_taper_km", "km", gt=0)  # m
    prox_u: float = key("proximal.u", ge=0)
    smoothing: float = key("smoothing", ge=0)
    iterative_refinement: bool = key("clarabel.iterative_refinement")
    prox_min: float = key("proximal.min", ge=0)
    prox_grow: float = key("proximal.grow", ge=1)
    stationary_abs: float = key("stationary.abs", gt=0)
    stationary_rel: float = key("stationary.rel", gt=0)
    prox_t: float = key("proximal.t", ge=0)
    pitch: float = key("initial_guess.pitch_deg", "deg", ge=-90, le=90)  # rad
    verification: VerificationParams = section("verification")
    conic_tol: float = key("clarabel.tol", gt=0, lt=1)  # Clarabel's gap and feasibility tolerances
    radial_reward: float = key("radial_reward", ge=0)  # merit units per node, see the subproblem
    late_radial_reward: float = key("late_radial_reward", ge=0)  # the same for replans without an ascent
    restart_iterations: int = key("restart_iterations", ge=1, le=10_000)  # iterations of the restart at full thrust
    tie_break: float = key("terminal.tie_break", gt=0)  # P2's and P3's weight on (t3f - t2f)
    p4_burn_share: float = key(
        "terminal.p4_burn_share", gt=0, lt=1
    )  # P4's burn cap: this share of the stage-2 ignition mass
    time_curvature_shift: float = key(
        "time_curvature_shift", gt=0, le=1
    )  # a secant pair counts when |v . s| >= this x |s|
    curvature_max: float = key(
        "curvature_correction", ge=0, lt=1
    )  # the cap on alpha of scp/curvature.py (0: no correction)
    time_curvature: bool = key(
        "time_curvature"
    )  # the secant model of the merit's curvature in the phase times (scp/time_curvature.py)
    early_exit: bool = key(
        "stationary.early_exit"
    )  # converged on an interior, well-predicted step whose gain was stationary-small
    # converged on a step that moves the burn < tol.time and every terminal row < this fraction of its verification
    # tolerance, at full thrust (Search.negligible; 0: off, and no restart at full thrust either)
    physical_stationary: float = key("stationary.physical", ge=0, lt=1)
    # physical's fraction for an objective row (P2's radius) at least decision_margin from where the orbit type changes
    # (0: such a row never counts as negligible there)
    objective_stationary: float = key("stationary.objective", ge=0, lt=1)
    decision_margin: float = key("stationary.decision_margin_km", "km", ge=0)  # m
    eta_floor: float = key("eta_floor", ge=0, lt=1)  # a stage-1 eta below this is "no thrust": type D, no solve
    propellant_reserve: float = key(
        "propellant_reserve_kg", "kg", ge=0, le=10
    )  # raises the final-mass floor (eq. 13) of the plans


@schema
class BaselineParams:
    """The downgrade scheme's step costs (nondimensional merit units)."""

    hard_p4: float = key("p4.hard_weight", gt=0)
    hard_p3: float = key("p3.hard_weight", gt=0)
    hard_p2: float = key("p2.hard_weight", gt=0)
    lambda_i: float = key("p3.lambda_i_per_rad", "1/rad", gt=0)  # per rad
    lambda_raan: float = key("p3.lambda_raan_per_rad", "1/rad", gt=0)  # per rad
    altitude_gain: float = key("p2.altitude_gain", gt=0)
    max_iterations: int = key("max_iterations", ge=1, le=10_000)


@schema
class FaultCase:
    number: int = entry_key()
    r: np.ndarray = key("r_km", "km", length=3, compare=False)  # m
    v: np.ndarray = key("v_m_s", "m/s", length=3, compare=False)  # m/s
    m: float = key("m_kg", "kg", gt=0)  # kg
    t_fail: float = key("t_fail_s", "s", ge=0)  # s
    eta: float = key("eta", gt=0, le=1)
    expected_orbit_type: str = key("expected_orbit_type", choices=("A", "B", "C", "D"))


@schema
class DetectorSettings:
    """The thrust-drop detector (core.flight.detection), the same in the ROS graph and the closed loop."""

    threshold: float = key("threshold", gt=0, le=1)  # eta_hat below this is anomalous
    persistence: int = key("persistence", ge=1, le=1000)  # consecutive anomalous samples to declare
    min_time_s: float = key("min_time_s", "s", ge=0)  # ignore the first instants after lift-off
    redeclare_delta: float = key("redeclare_delta", gt=0, le=1)  # a move of the eta estimate that declares again
    settle_s: float = key("settle_s", "s", ge=0, le=60)  # s a re-declaration's estimate stays moved and settled
    burnout_margin_kg: float = key(
        "burnout_margin_kg", "kg", ge=0, le=10
    )  # kg: a stage this close to its burn-out mass is not watched


@schema
class StageDispersion:
    """1-sigma relative dispersions of one stage's engine."""

    thrust_sigma: float = key("thrust_sigma", ge=0, lt=0.5)  # of T
    isp_sigma: float = key("isp_sigma", ge=0, lt=0.5)  # of Isp


@schema
class FaultMix:
    """The Monte Carlo's fault draws (core.flight.faults.random_fault): the stage, the kind and
    their ranges; each range is [low, high] of a uniform draw."""

    stage2_share: float = key("stage2_share", ge=0, le=1)  # the share of stage-2 faults
    step_share: float = key("kind_shares.step", ge=0, le=1)  # the kinds' shares, in the order of faults.KINDS
    progressive_share: float = key("kind_shares.progressive", ge=0, le=1)
    double_share: float = key("kind_shares.double", ge=0, le=1)
    eta_range: tuple[float, ...] = key("eta_range", length=2, gt=0, le=1)  # eta of the (first) drop, both stages
    decay_range: tuple[float, ...] = key("decay_range_s", "s", length=2, gt=0)  # s, a progressive decay's duration
    second_delay_range: tuple[float, ...] = key(
        "second_delay_range_s", "s", length=2, gt=0
    )  # s, a double drop's second after the first
    second_ratio_range: tuple[float, ...] = key(
        "second_ratio_range", length=2, ge=0, le=1
    )  # a double drop's eta_second / eta

    @property
    def kind_shares(self) -> tuple[float, float, float]:
        """The shares of the kinds step, progressive and double."""
        return (self.step_share, self.progressive_share, self.double_share)


@schema
class DispersionSettings:
    """The truth model's dispersions (core.flight.dispersions): 1-sigma values of the draws, each
    normal draw truncated at ``truncation`` sigma; the sources are in config/dispersions.yaml."""

    truncation: float = key("truncate_sigma", gt=0, le=10)
    density_scale_sigma: float = key(
        "atmosphere.density_scale_sigma", ge=0, lt=1
    )  # of ln(rho / rho_model), whole profile
    density_sigma_surface: float = key("atmosphere.perturbation.sigma_surface", ge=0, lt=1)  # of ln rho at h = 0
    density_sigma_top: float = key("atmosphere.perturbation.sigma_top", ge=0, lt=1)  # of ln rho at the atmosphere's top
    density_wavelengths: tuple[float, ...] = key("atmosphere.perturbation.wavelengths_km", "km", gt=0)  # m, vertical
    stage1: StageDispersion = section("engines.stage1")
    stage2: StageDispersion = section("engines.stage2")
    liftoff_mass_sigma: float = key("mass.liftoff_sigma_kg", "kg", ge=0)  # kg, stage 1's: it leaves at separation
    prop1_load_sigma: float = key("mass.prop1_load_sigma", ge=0, lt=0.5)  # of the stage-1 propellant load
    prop2_load_sigma: float = key("mass.prop2_load_sigma", ge=0, lt=0.5)  # of the stage-2 propellant load
    imu_noise: float = key("imu.noise_m_s2", "m/s^2", ge=0)  # m/s^2 per axis per sample (white)
    imu_bias_sigma: float = key("imu.bias_sigma_m_s2", "m/s^2", ge=0)  # m/s^2 per axis, one draw per flight
    nav_position_sigma: float = key("navigation.position_sigma_m", "m", ge=0)  # m per axis
    nav_velocity_sigma: float = key("navigation.velocity_sigma_m_s", "m/s", ge=0)  # m/s per axis
    nav_mass_sigma: float = key("navigation.mass_sigma_kg", "kg", ge=0)  # kg
    faults: FaultMix = section("faults")  # the Monte Carlo's fault draws


@schema
class CadenceParams:
    burn_s: float = key("burn_s", "s", gt=0)  # periodic replans in the burns
    coast_s: float = key("coast_s", "s", gt=0)  # periodic replans in the coast
    final_hold_s: float = key("final_hold_s", "s", ge=0)  # no replan this close to the planned burn end
    ascent_margin_kg: float = key("ascent_margin_kg", "kg", ge=0)  # no replan in the last of stage-1 propellant


@schema
class FailureParams:
    retry_s: float = key("retry_s", "s", gt=0)  # a failed replan is retried this soon
    cold_after: int = key("cold_after", ge=1, le=100)  # failures in a row before the retries start cold
    d_after_s: float = key("d_after_s", "s", gt=0)  # no verified replan this long after a fault estimate: D


@schema
class LookAheadParams:
    margin_periodic: float = key("margin_periodic", gt=0)
    margin_fault: float = key("margin_fault", gt=0)
    prior_s: float = key("prior_s", "s", gt=0)  # compute seconds
    window: int = key("window", ge=1, le=100)
    fault_replan_iterations: int = key("fault_replan_iterations", ge=1, le=1000)
    min_s: float = key("min_s", "s", ge=0)  # sim seconds
    max_s: float = key("max_s", "s", gt=0)  # sim seconds


@schema
class EstimateParams:
    settle_s: float = key("settle_s", "s", ge=0)
    min_span_s: float = key("min_span_s", "s", gt=0)
    chain_stale_s: float = key("chain_stale_s", "s", gt=0)  # the mass chain's last IMU sample at most this old
    chain_gate_sigma: float = key("chain_gate_sigma", gt=0)  # the chain at most this far from the navigation mass
    reserve_sigma: float = key("reserve_sigma", ge=0, le=10)
    keep_a_reserve_sigma: float = key("keep_a_reserve_sigma", ge=0, le=10)  # the burn end's, while A is decided


@schema
class AcceptanceParams:
    """What the vehicle accepts as a plan (core.flight.plan_acceptance): the plan's own tolerances
    and how far its start may lie from the vehicle's state, growing with the time gap dt."""

    unit_tol: float = key("unit_tol", gt=0, lt=1)  # | |u| - 1 | at any node
    stage1_rel_tol: float = key("stage1_rel_tol", gt=0, lt=1)  # stage 1's thrust and Isp against vehicle.yaml's
    max_gap: float = key("max_gap_s", "s", gt=0)  # s: a plan starts at most this far from now
    position_tol: float = key("position_tol_m", "m", gt=0)  # m, + position_growth dt^2
    position_growth: float = key("position_growth_m_s2", "m/s^2", ge=0)  # m/s^2
    velocity_tol: float = key("velocity_tol_m_s", "m/s", gt=0)  # m/s, + velocity_growth |dt|
    velocity_growth: float = key("velocity_growth_m_s2", "m/s^2", ge=0)  # m/s^2
    mass_tol: float = key(
        "mass_tol_kg", "kg", gt=0
    )  # kg, + the largest mass flow x |dt|; also a burn's propellant allowance
    burn_margin: float = key("burn_margin_s", "s", ge=0)  # s a burn may last past its propellant


@schema
class GuidanceParams:
    """The guidance cycle (core.flight.cycle), the same in the ROS graph and the closed loop."""

    cadence: CadenceParams = section("cadence")
    failures: FailureParams = section("failures")
    look_ahead: LookAheadParams = section("look_ahead")
    upgrade_plane_share: float = key("decisions.upgrade_plane_share", gt=0, le=1)
    estimate: EstimateParams = section("vehicle_estimate")
    acceptance: AcceptanceParams = section("acceptance")


@schema
class Config:
    """Everything the core needs, one field per file of ``config/``; build with :func:`load_config`."""

    mars: MarsParams = yaml_file("mars.yaml")
    vehicle: VehicleParams = yaml_file("vehicle.yaml")
    mission: MissionParams = yaml_file("mission.yaml")
    solver: SolverParams = yaml_file("solver.yaml")
    baseline: BaselineParams = yaml_file("baseline.yaml")
    cases: Mapping[int, FaultCase] = yaml_file("cases.yaml", compare=False)
    detector: DetectorSettings = yaml_file("detector.yaml")
    dispersions: DispersionSettings = yaml_file("dispersions.yaml")
    guidance: GuidanceParams = yaml_file("guidance.yaml")

    def with_solver(self, **changes: Any) -> Config:
        """A copy with some solver fields replaced (e.g. ``max_iterations=1``)."""
        return replace(self, solver=replace(self.solver, **changes))
