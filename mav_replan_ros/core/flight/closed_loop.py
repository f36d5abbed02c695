"""A whole flight without ROS: truth simulator, detector and guidance in one loop.

The same pieces the ROS nodes wrap, stepped synchronously. The guidance is the cycle
(:class:`~.cycle.GuidanceCycle`, ``"closed"``), whose rules the ROS graph flies too; this loop only
carries its requests to the in-process :class:`~.replanner.Replanner` and the answers back. A
replan takes effect ``compute_scale`` x its *measured* compute time later, in sim seconds (the
compute scale stands for a flight computer that many times slower than this one), unless
``Scenario.lead_s`` fixes the latency (deterministic runs). ``"open"`` is the comparison guidance
of :class:`OpenLoop`: one replan on the first fault declaration and one refinement, the stage-2
burn ended on the plan's clock. Used by the tests, the cadence study and the Monte Carlo.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..model.orbit import OrbitState
from ..planning.nominal_file import load_nominal_phases
from ..planning.plan import Plan
from .cycle import GuidanceCycle, Outcome, Request
from .detection import DetectorParams, FaultDetector, FaultEstimate
from .dispersions import IMU_RATE_HZ, Dispersion, nav_error
from .faults import FaultProfile
from .latency import Solved, look_ahead
from .prediction import predict_state
from .replanner import Replanner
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
    cadence_s: float | None = None  # the cycle's cadence in the burns (None: guidance.yaml's)
    compute_scale: float = 1.0  # a replan takes effect this many times its measured compute time later
    dt: float = 0.1  # simulator step in the burns [s] (at most the IMU period)
    coast_dt: float = 1.0  # simulator step in the coast [s] (no thrust, nothing to detect)
    imu_rate_hz: float = IMU_RATE_HZ
    imu_noise: float | None = None  # m/s^2, 1 sigma per axis, when the dispersion draws none (None: dispersions.yaml's)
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

    def guidance_params(self, cfg: Config):
        """guidance.yaml's settings, with this scenario's cadence in the burns if it sets one."""
        g = cfg.guidance
        return g if self.cadence_s is None else replace(g, cadence=replace(g.cadence, burn_s=float(self.cadence_s)))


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
    counters: dict = field(
        default_factory=dict
    )  # held downgrades, cold starts, failures [(t, reason)], switch steps [deg], late plans
    truth_at_detection: dict | None = None  # the true state at the first declaration: {t_s, r_m, v_mps, m_kg, phase}


class OpenLoop:
    """The comparison guidance: a replan on the first stage-1 fault declaration from the state
    predicted ``lead`` ahead, one refinement ``refine_after_s`` later while stage 1 burns (warm from
    the first), no periodic replans, the stage-2 burn ended on the plan's clock. Its look-ahead is
    the cycle's rule for a fault replan (:func:`.latency.look_ahead`)."""

    def __init__(self, cfg: Config, phases, refine_after_s: float | None, fixed_latency_s: float | None):
        self.cfg, self.phases = cfg, phases
        self.refine_after_s, self.fixed = refine_after_s, fixed_latency_s
        self.est: FaultEstimate | None = None
        self.plan: Plan | None = None
        self.refine_at: float | None = None
        self.first = False
        self.decisions: list[dict] = []
        self.solved: list[Solved] = []
        self.latencies_s: list[float] = []
        self.switch_deg: list[float] = []
        self.replans = self.failed_replans = self.held = self.cold_starts = 0
        self.failures: list[tuple[float, str]] = []

    def on_estimate(self, est: FaultEstimate) -> None:
        """Stage-1 declarations only (the open loop knows no stage-2 fault); the latest one counts.
        It flies no stretched plan in force: its plans are as flown."""
        if est.stage == 1:
            self.first, self.est = self.est is None, est

    def on_imu(self, *sample) -> None:
        """The open loop learns nothing of the vehicle."""

    def request(self, t: float, r, v, m: float, phase: str, rate: float = 1.0) -> Request | None:
        refine = self.refine_at is not None and t >= self.refine_at and phase == "ascent"
        if self.est is None or not (self.first or refine):
            return None
        self.first, self.refine_at = False, None
        lead = (
            self.fixed if self.fixed is not None else look_ahead(self.cfg.guidance.look_ahead, self.solved, True, rate)
        )
        ascent = next(p for p in self.phases if p.name == "ascent")
        try:
            fs = predict_state(self.cfg, t, r, v, m, self.est.eta, self.est.fault_time, ascent, lead)
        except RuntimeError as exc:  # the predicted flight stopped (e.g. a state below the surface at lift-off)
            self.first = not refine  # the first replan is retried on the next state
            self.failed_replans += 1
            self.failures.append((t, f"cannot predict the state: {exc}"))
            return None
        return Request(t, fs, self.plan if refine else None, not refine, lead)

    def receive(self, req: Request, plan: Plan | None, t_s: float, compute_s: float, reason: str = "") -> Outcome:
        self.latencies_s.append(compute_s)
        if plan is not None:
            self.solved.append(Solved.of(plan, compute_s, True))
        if req.previous is None and self.refine_after_s:
            self.refine_at = req.t_s + self.refine_after_s
        if plan is None or not plan.verified:
            self.failed_replans += 1
            self.failures.append((t_s, reason or "plan not verified"))
            return Outcome(req, plan, failure=reason or "plan not verified")
        self.replans += 1
        self.plan, self.phases = plan, list(plan.phases)
        d = {
            "t_s": t_s,
            "orbit_type": plan.orbit_type,
            "reason": "open-loop replan" if req.previous is None else "open-loop refinement",
        }
        self.decisions.append(d)
        return Outcome(req, plan, flown=True, decisions=(d,))

    def cutoff(self, plan: Plan | None) -> float | None:
        return None


def run_scenario(cfg: Config, sc: Scenario, replanner: Replanner | None = None) -> ScenarioResult:
    """Fly ``sc`` from the pad to cut-off (or impact, or ``MAX_FLIGHT_S``)."""
    if sc.guidance not in ("closed", "open"):
        raise InputError(f"guidance is 'closed' or 'open', got {sc.guidance!r}")
    if not (np.isfinite(sc.compute_scale) and sc.compute_scale > 0.0):
        raise InputError(f"the compute scale must be a number > 0, got {sc.compute_scale!r}")
    rng = np.random.default_rng(sc.seed)
    fault = sc.fault_profile()
    nominal = load_nominal_phases(cfg.mars.g0)
    guide: GuidanceCycle | OpenLoop
    if sc.guidance == "closed":
        guide = GuidanceCycle(cfg, list(nominal), sc.guidance_params(cfg), sc.lead_s)
    else:
        guide = OpenLoop(cfg, list(nominal), sc.refine_after_s, sc.lead_s)
    sim = VehicleSim.at_launch(
        cfg,
        ActivePlan(0, nominal, cutoff_energy=guide.cutoff(None)),
        dispersion=sc.dispersion,
        fault=fault,
        drag_scale=sc.drag_scale,
    )
    det = FaultDetector(cfg, sc.detector)
    rp = replanner or Replanner(cfg)
    if isinstance(guide, GuidanceCycle) and sc.lead_s is None:
        for plan, compute_s, urgent in rp.warm_up():  # the node's warm-up at configure
            guide.prime(plan, compute_s, urgent)
    flight = _Flight(cfg, sc, sim, det, guide, rp, rng)
    flight.fly()
    return flight.result(fault)


def solve_in_process(
    guide, rp, req: Request, compute_scale: float = 1.0, lead_s: float | None = None, clock=time.perf_counter
) -> tuple[Outcome, float]:
    """Solve ``req`` with ``rp`` here and hand the answer to ``guide``: (its outcome, the sim time
    the answer takes effect: the request's state time plus ``lead_s``, or ``compute_scale`` x the
    measured compute time)."""
    t0 = clock()
    try:
        plan, reason = rp.plan(req.fault, req.previous), ""
    except (InputError, RuntimeError, ValueError) as exc:
        plan, reason = None, f"cannot plan: {type(exc).__name__}: {exc}"
    compute = clock() - t0
    t_answer = req.t_s + (lead_s if lead_s is not None else compute_scale * compute)
    return guide.receive(req, plan, t_answer, compute, reason), t_answer


class _Flight:
    """The loop of one flight: step the truth, sample the IMU, run the guidance, hand plans over."""

    def __init__(
        self,
        cfg: Config,
        sc: Scenario,
        sim: VehicleSim,
        det: FaultDetector,
        guide: GuidanceCycle | OpenLoop,
        rp: Replanner,
        rng,
    ):
        self.cfg, self.sc, self.sim, self.det, self.guide, self.rp, self.rng = cfg, sc, sim, det, guide, rp, rng
        disp = sc.dispersion
        self.period = 1.0 / sc.imu_rate_hz
        noise = (
            disp.imu_noise_mps2
            if disp.imu_noise_mps2 > 0.0
            else cfg.dispersions.imu_noise
            if sc.imu_noise is None
            else sc.imu_noise
        )
        self.imu = replace(
            disp, imu_noise_mps2=noise, imu_bias_mps2=tuple(np.asarray(disp.imu_bias_mps2, float) + sc.imu_bias)
        )
        self.nav_rng = np.random.default_rng([sc.seed, 1])  # its own stream: the IMU's is the seed's alone
        self.imu_nav_rng = np.random.default_rng([sc.seed, 2])  # the navigation states that go with the IMU samples
        self.next_imu = 0.0
        self.busy: tuple[float, ActivePlan | None] | None = None  # (when the replan in work lands, its plan)
        self.plans: list[Plan] = []
        self.active_id = 0  # the newest plan handed to the vehicle (0: the nominal)
        self.stretched = 0  # plans in force stretched to a new fault estimate
        self.late = 0  # flown plans whose answer came after their start (the look-ahead fell short)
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
                self.truth_at_detection = {
                    "t_s": float(sim.t),
                    "r_m": [float(x) for x in sim.r],
                    "v_mps": [float(x) for x in sim.v],
                    "m_kg": float(sim.m),
                    "phase": sim.phase,
                }
            self.estimates.append(e)
            self._fly_stretched(self.guide.on_estimate(e))
        r, v, m = self._navigation(self.imu_nav_rng)
        self.guide.on_imu(sim.t, f, r, v, m, sim.phase)

    def _fly_stretched(self, out: Outcome | None) -> None:
        """The plan in force stretched to a new fault estimate, flown from now: it supersedes a
        plan still to land (the cycle stretched that one)."""
        if out is None or out.plan is None:
            return
        self.stretched += 1
        self.sim.set_plan(ActivePlan(self._next_id(), out.plan.phases, cutoff_energy=out.cutoff_energy))
        if self.busy is not None and self.busy[1] is not None:
            self.busy = (self.busy[0], None)

    def _next_id(self) -> int:
        self.active_id += 1
        return self.active_id

    def _navigation(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
        """The navigation state now: the truth with this flight's navigation error."""
        dr, dv, dm = nav_error(self.sc.dispersion, rng)
        return self.sim.r + dr, self.sim.v + dv, self.sim.m + dm

    def _guide(self) -> None:
        sim, sc = self.sim, self.sc
        r, v, m = self._navigation(self.nav_rng)
        req = self.guide.request(sim.t, r, v, m, sim.phase, sc.compute_scale)
        if not isinstance(req, Request):
            return  # nothing due, or the call itself failed a replan or decided (the cycle keeps it)
        out, t_answer = solve_in_process(self.guide, self.rp, req, sc.compute_scale, sc.lead_s)
        plan = out.plan
        active = None
        if out.flown and plan is not None:
            self.plans.append(plan)
            self.late += int(t_answer > req.fault.t + 1e-9)
            active = ActivePlan(self._next_id(), plan.phases, cutoff_energy=self.guide.cutoff(plan))
        self.busy = (t_answer, active)

    def _record(self) -> None:
        sim, h = self.sim, self.hist
        h["t"].append(sim.t)
        h["alt"].append(sim.altitude)
        h["speed"].append(float(np.linalg.norm(sim.v)))
        h["mass"].append(sim.m)
        h["u"].append(sim.direction.copy())

    def result(self, fault: FaultProfile | None) -> ScenarioResult:
        sim, g = self.sim, self.guide
        counters = {
            "held": g.held,
            "cold_starts": g.cold_starts,
            "failures": list(g.failures),
            "switch_deg": list(g.switch_deg),
            "late": self.late,
            "stretched": self.stretched,
        }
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
