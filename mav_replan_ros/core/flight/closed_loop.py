"""A whole flight without ROS: truth simulator, detector and guidance in one loop (issue 11).

The same pieces the ROS nodes wrap, stepped synchronously. A replan takes effect after its
*measured* wall time, in sim seconds at real-time factor 1 (the plan is handed to the vehicle
that much sim time after its navigation state was taken), unless ``Scenario.lead_s`` fixes the
latency (deterministic runs). Guidance is either the cycle (``"closed"``,
:class:`~.guidance.GuidanceCycle`) or the product before issue 11 (``"open"``: one replan on the
first fault declaration, one refinement while stage 1 still burns, the stage-2 burn ended on the
plan's clock). Used by the tests, the cadence study and the Monte Carlo.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..model.orbit import OrbitState
from ..planning.nominal import load_nominal_phases
from ..planning.plan import Plan
from .detection import DetectorParams, FaultDetector, FaultEstimate
from .dispersions import Dispersion, nav_error
from .faults import FaultProfile
from .guidance import (
    CycleParams,
    GuidanceCycle,
    Replanner,
    Request,
    cutoff_energy,
    predict_state,
)
from .simulation import ActivePlan, VehicleSim

MAX_FLIGHT_S = 2000.0  # a flight that has not ended by then is stopped


@dataclass
class Scenario:
    """One flight. The fault is ``fault``, or a step to ``eta`` at ``t_fail`` (the fields before
    profiles); no fault when both are None."""

    t_fail: float | None = None
    eta: float = 1.0
    fault: FaultProfile | None = None
    dispersion: Dispersion = field(default_factory=Dispersion.none)
    guidance: str = "closed"  # closed: the guidance cycle | open: one replan and one refinement
    cadence_s: float | None = None  # the cycle's cadence in the burns (None: CycleParams' default)
    cycle: CycleParams = field(default_factory=CycleParams)
    dt: float = 0.1  # simulator step in the burns [s] (at most the IMU period)
    coast_dt: float = 1.0  # simulator step in the coast [s] (no thrust, nothing to detect)
    imu_rate_hz: float = 50.0
    imu_noise: float = 0.02  # m/s^2, 1 sigma per axis, when the dispersion draws none
    imu_bias: float = 0.0  # m/s^2 on each axis, added to the dispersion's bias
    drag_scale: float = 1.0
    seed: int = 0
    lead_s: float | None = None  # None: the measured latency; a number: this fixed latency [s]
    refine_after_s: float | None = 15.0  # open loop: the refinement this long after the first replan
    detector: DetectorParams = field(default_factory=DetectorParams)
    detection_only: bool = False  # no replanning; end at the detection or at stage-1 burn-out
    t_end_s: float = MAX_FLIGHT_S  # stop the flight here at the latest [s since launch]

    def fault_profile(self) -> FaultProfile | None:
        if self.fault is not None or self.t_fail is None:
            return self.fault
        return FaultProfile(kind="step", stage=1, t_fail_s=float(self.t_fail), eta=float(self.eta))

    def cycle_params(self) -> CycleParams:
        return self.cycle if self.cadence_s is None else replace(self.cycle, cadence_s=self.cadence_s)


@dataclass
class ScenarioResult:
    detection: FaultEstimate | None  # the first declaration
    plans: list[Plan]  # the plans flown, in order
    achieved: OrbitState
    final_phase: str
    final_mass: float
    history: dict
    decisions: list[dict]  # {t_s, orbit_type, reason}, every published decision in order
    replans: int  # verified replans
    failed_replans: int
    latencies_s: list[float]  # every replan's latency (measured wall time, or the fixed one)
    final_state: tuple[np.ndarray, np.ndarray, float]  # (r [m], v [m/s], m [kg]) after cut-off
    dispersion: Dispersion
    fault: FaultProfile | None
    estimates: list[FaultEstimate] = field(default_factory=list)  # every declaration
    counters: dict = field(default_factory=dict)  # held downgrades, cold starts, failures [(t, reason)]
    truth_at_detection: dict | None = None  # the true state at the first declaration: {t_s, r_m, v_mps, m_kg, phase}


class OpenLoop:
    """Guidance before issue 11: a replan on the first fault declaration from the state predicted
    ``lead`` ahead, one refinement ``refine_after_s`` later while stage 1 burns (warm-started from
    the first), no periodic replans, the stage-2 burn ended on the plan's clock."""

    def __init__(self, cfg: Config, phases, refine_after_s: float | None, fixed_latency_s: float | None):
        self.cfg, self.phases = cfg, phases
        self.refine_after_s, self.fixed = refine_after_s, fixed_latency_s
        self.est: FaultEstimate | None = None
        self.plan: Plan | None = None
        self.refine_at: float | None = None
        self.first = False
        self.decisions: list[dict] = []
        self.latencies_s: list[float] = []
        self.replans = self.failed_replans = self.held = self.cold_starts = 0
        self.failures: list[tuple[float, str]] = []

    def on_estimate(self, est: FaultEstimate) -> None:
        """Stage-1 declarations only (the open loop knows no stage-2 fault); the latest one counts."""
        if est.stage == 1:
            self.first, self.est = self.est is None, est

    def request(self, t: float, r, v, m: float, phase: str) -> Request | None:
        refine = self.refine_at is not None and t >= self.refine_at and phase == "ascent"
        if self.est is None or not (self.first or refine):
            return None
        self.first, self.refine_at = False, None
        lead = self.fixed if self.fixed is not None else (CycleParams.latency_margin * self.latencies_s[-1] if self.latencies_s else CycleParams.look_ahead_s)
        ascent = next(p for p in self.phases if p.name == "ascent")
        try:
            fs = predict_state(self.cfg, t, r, v, m, self.est.eta, self.est.fault_time, ascent, lead)
        except RuntimeError as exc:  # the predicted flight stopped (e.g. a state below the surface at lift-off)
            self.first = not refine  # the first replan is retried on the next state
            self.failed_replans += 1
            self.failures.append((t, f"cannot predict the state: {exc}"))
            return None
        return Request(t, fs, self.plan if refine else None, not refine, lead)

    def receive(self, req: Request, plan: Plan | None, latency_s: float, reason: str = "") -> bool:
        self.latencies_s.append(latency_s)
        if req.previous is None and self.refine_after_s:
            self.refine_at = req.t_s + self.refine_after_s
        if plan is None or not plan.verified:
            self.failed_replans += 1
            self.failures.append((req.t_s + latency_s, reason or "plan not verified"))
            return False
        self.replans += 1
        self.plan, self.phases = plan, list(plan.phases)
        self.decisions.append({"t_s": req.t_s + latency_s, "orbit_type": plan.orbit_type, "reason": "open-loop replan" if req.previous is None else "open-loop refinement"})
        return True

    def cutoff(self, plan: Plan | None) -> float | None:
        return None


class ClosedLoop(GuidanceCycle):
    """The guidance cycle with the energy cut-off on every plan it flies."""

    def cutoff(self, plan: Plan | None) -> float | None:
        return cutoff_energy(self.cfg, plan)


def run_scenario(cfg: Config, sc: Scenario, replanner: Replanner | None = None) -> ScenarioResult:
    """Fly ``sc`` from the pad to cut-off (or impact, or ``MAX_FLIGHT_S``)."""
    if sc.guidance not in ("closed", "open"):
        raise InputError(f"guidance is 'closed' or 'open', got {sc.guidance!r}")
    rng = np.random.default_rng(sc.seed)
    fault = sc.fault_profile()
    nominal = load_nominal_phases(cfg.mars.g0)
    guide: ClosedLoop | OpenLoop
    if sc.guidance == "closed":
        guide = ClosedLoop(cfg, list(nominal), sc.cycle_params(), sc.lead_s)
    else:
        guide = OpenLoop(cfg, list(nominal), sc.refine_after_s, sc.lead_s)
    sim = VehicleSim.at_launch(cfg, ActivePlan(0, nominal, cutoff_energy=guide.cutoff(None)), dispersion=sc.dispersion, fault=fault,
                               drag_scale=sc.drag_scale)
    det = FaultDetector(cfg, sc.detector)
    rp = replanner or Replanner(cfg)
    flight = _Flight(cfg, sc, sim, det, guide, rp, rng)
    flight.fly()
    return flight.result(fault)


class _Flight:
    """The loop of one flight: step the truth, sample the IMU, run the guidance, hand plans over."""

    def __init__(self, cfg: Config, sc: Scenario, sim: VehicleSim, det: FaultDetector, guide: ClosedLoop | OpenLoop, rp: Replanner, rng):
        self.cfg, self.sc, self.sim, self.det, self.guide, self.rp, self.rng = cfg, sc, sim, det, guide, rp, rng
        disp = sc.dispersion
        self.period = 1.0 / sc.imu_rate_hz
        noise = disp.imu_noise_mps2 if disp.imu_noise_mps2 > 0.0 else sc.imu_noise
        self.imu = replace(disp, imu_noise_mps2=noise, imu_bias_mps2=tuple(np.asarray(disp.imu_bias_mps2, float) + sc.imu_bias))
        self.nav_rng = np.random.default_rng([sc.seed, 1])  # its own stream: the IMU's is the seed's alone
        self.next_imu = 0.0
        self.busy: tuple[float, ActivePlan | None] | None = None  # (when the replan in work lands, its plan)
        self.plans: list[Plan] = []
        self.estimates: list[FaultEstimate] = []
        self.truth_at_detection: dict | None = None
        self.hist: dict[str, list] = {"t": [], "alt": [], "speed": [], "mass": [], "u": []}

    def fly(self) -> None:
        sim, sc = self.sim, self.sc
        while sim.phase not in ("done", "impact") and sim.t < self.sc.t_end_s:
            if sc.detection_only and (self.estimates or sim.phase != "ascent"):
                break
            sim.step(self._step_size())
            if self.busy is not None and sim.t >= self.busy[0] - 1e-9:
                if self.busy[1] is not None:
                    sim.set_plan(self.busy[1])
                self.busy = None
            if sim.t + 1e-12 >= self.next_imu:
                while self.next_imu <= sim.t + 1e-12:
                    self.next_imu += self.period
                self._imu_sample()
            if not sc.detection_only and self.busy is None:
                self._guide()
            self._record()

    def _step_size(self) -> float:
        h = self.sc.coast_dt if self.sim.phase == "coast" else min(self.sc.dt, self.period)
        if self.busy is not None:
            h = min(h, max(self.busy[0] - self.sim.t, 1e-9))
        return h

    def _imu_sample(self) -> None:
        sim = self.sim
        f = self.imu.imu_measurement(sim.specific_force(), self.rng)
        e = self.det.update(sim.t, f, sim.r, sim.v, sim.m, sim.phase)
        if e is not None:
            if not self.estimates:
                self.truth_at_detection = {"t_s": float(sim.t), "r_m": [float(x) for x in sim.r], "v_mps": [float(x) for x in sim.v],
                                           "m_kg": float(sim.m), "phase": sim.phase}
            self.estimates.append(e)
            self.guide.on_estimate(e)

    def _guide(self) -> None:
        sim = self.sim
        dr, dv, dm = nav_error(self.sc.dispersion, self.nav_rng)
        req = self.guide.request(sim.t, sim.r + dr, sim.v + dv, sim.m + dm, sim.phase)
        if req is None:
            return
        t0 = time.perf_counter()
        try:
            plan, reason = self.rp.plan(req.fault, req.previous), ""
        except (InputError, RuntimeError, ValueError) as exc:
            plan, reason = None, f"cannot plan: {exc}"
        latency = self.sc.lead_s if self.sc.lead_s is not None else time.perf_counter() - t0
        flown = self.guide.receive(req, plan, latency, reason)
        active = None
        if flown and plan is not None:
            self.plans.append(plan)
            active = ActivePlan(len(self.plans), plan.phases, cutoff_energy=self.guide.cutoff(plan))
        self.busy = (req.t_s + latency, active)

    def _record(self) -> None:
        sim, h = self.sim, self.hist
        h["t"].append(sim.t)
        h["alt"].append(sim.altitude)
        h["speed"].append(float(np.linalg.norm(sim.v)))
        h["mass"].append(sim.m)
        h["u"].append(sim.direction.copy())

    def result(self, fault: FaultProfile | None) -> ScenarioResult:
        sim, g = self.sim, self.guide
        counters = {"held": g.held, "cold_starts": g.cold_starts, "failures": list(g.failures)}
        return ScenarioResult(
            detection=self.estimates[0] if self.estimates else None,
            plans=self.plans,
            achieved=sim.orbit(),
            final_phase=sim.phase,
            final_mass=sim.m,
            history=self.hist,
            decisions=list(g.decisions),
            replans=g.replans,
            failed_replans=g.failed_replans,
            latencies_s=list(g.latencies_s),
            final_state=(sim.r.copy(), sim.v.copy(), float(sim.m)),
            dispersion=self.sc.dispersion,
            fault=fault,
            estimates=self.estimates,
            counters=counters,
            truth_at_detection=self.truth_at_detection,
        )
