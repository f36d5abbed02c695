"""The replanner's policy around SJTR: where to plan from, what to start from, and the guidance
cycle that replans through the whole flight (issue 11).

The vehicle keeps flying while the replanner works, so a plan computed from the latest state would
start in the past. Policy: plan from the state *predicted at the expected completion time* (a
look-ahead of sim time), obtained by flying the plan in force with the estimated thrust fractions
from the latest navigation state; the simulator switches to the new plan at its start. Warm
starts come from the plan in force (:func:`~..planning.previous_plan.guess_from_plan`) or
:mod:`..planning.warmstart`.

:class:`GuidanceCycle` holds the rules of the cycle (its docstring states them); it decides what
to solve and what to fly, and leaves the solve to its caller (the ROS-free closed loop solves in
process, the ROS node in its solver process).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..mcpi.chebyshev import cgl_nodes
from ..model.dynamics import Model
from ..model.orbit import ORBIT_TYPES, specific_energy
from ..model.phases import FLIGHT_PHASES
from ..model.propulsion import stage1_burn_time
from ..planning.nominal import load_nominal_phases
from ..planning.plan import Plan, replan, result_to_plan
from ..planning.previous_plan import guess_from_phases, guess_from_plan
from ..planning.reintegration import BurnPhase, fly, node_times
from ..planning.rescue import decided_orbit, p2_for, plan_guess
from ..scp.problem import FaultState, PhaseSetup
from ..scp.solver import SJTRSolver
from ..scp.terminal import p3_spec
from .detection import FaultEstimate

ASCENT_MARGIN_KG = 0.5  # stage-1 propellant that must be left to plan with
# Stage-2 propellant the replans leave unburnt once a fault is estimated (:func:`keeps_reserve`):
# a burn to depletion's energy cut-off then comes before the propellant runs out. Sized
# on the dispersions: stage-2 Isp (0.5 %, ~0.25 kg of its 51 kg) and the navigation mass bias
# (0.2 kg) give ~0.32 kg 1 sigma; without a reserve, 21 % of B and 25 % of C flights (200-flight
# Monte Carlo) ran dry before cut-off, and 19 of 445 A flights (1 000) with it on B, C, D only.
DEPLETION_RESERVE_KG = 0.5
FLYING = FLIGHT_PHASES  # the flight phases a replan can start from
RANK = {t: k for k, t in enumerate(ORBIT_TYPES)}  # A < B < C < D: a larger rank is a worse type
# SCP iterations a replan on a new fault estimate is expected to take (warm from the plan in force,
# which was made for the thrust no longer there): 15-33 on the graph's case-2 runs and the four
# paper cases, 60 for case 3's rescue orbit; periodic replans take 2-7.
FAULT_REPLAN_ITERATIONS = 30


# A plan of type A counts as A for moving a decision up only with its plane within this share of
# mission.yaml's plane tolerance (:func:`upgrade_type`). On 1 000 faulted flights (seed 1) with no
# margin, 31 decisions moved up to A and 2 of them missed A's plane by 0.002-0.004 deg: a plan at
# the edge of the tolerance, flown with navigation errors, lands on either side of it.
UPGRADE_PLANE_SHARE = 0.5


# The look-ahead is this times the expected latency: periodic replans | replans on a new fault
# estimate (whose expectation already assumes FAULT_REPLAN_ITERATIONS, the upper end). On the
# dispersed case-2 flight (ROS-free loop, fixed look-ahead) B was reached from look-aheads of 5 and
# 20 s and lost from 40 and 60 s; a fault plan 14 s late lost it too.
LOOK_AHEAD_MARGIN = {False: 2.5, True: 1.2}


@dataclass(frozen=True)
class Solved:
    """One answered replan, as the latency rule needs it."""

    latency_s: float  # request to answer [s] (wall or sim: the caller's)
    iterations: int
    iterating_s: float  # of which the SCP iterations' build and conic time [s]
    urgent: bool  # it answered a new fault estimate

    @classmethod
    def of(cls, plan: Plan, latency_s: float, urgent: bool) -> Solved:
        t = plan.extra.get("timing", {})
        return cls(latency_s, int(plan.iterations), float(t.get("build_s", 0.0) + t.get("conic_s", 0.0)), urgent)

    def as_fault_replan(self) -> float:
        """This replan's latency had it taken :data:`FAULT_REPLAN_ITERATIONS` iterations."""
        per_iteration = self.iterating_s / self.iterations if self.iterations > 0 else 0.0
        return self.latency_s - self.iterating_s + FAULT_REPLAN_ITERATIONS * per_iteration


def expected_latency(history: list[Solved], urgent: bool, prior_s: float, window: int = 5) -> float:
    """The latency to expect of the next replan [s], in the units of ``history``: the largest of
    ``prior_s`` and the last ``window`` replans of the same kind; for a replan on a new fault
    estimate, also the last ``window`` replans scaled to :data:`FAULT_REPLAN_ITERATIONS`.

    Periodic replans (a few iterations) and fault replans (tens) are kept apart: with one window
    for both, the 3.3 s of a loaded machine's fault replan set the look-ahead of every periodic
    replan after it to 60 s of sim time, and a C flight cut off at e 0.0019 (CI, rtf 10). The
    scaled term sizes the first fault replan on the machine's current speed: with only the prior,
    the same run's case-2 fault plan (25 iterations, 3.2 s) arrived 14 s of sim time after its
    start and B was lost."""
    same = [s.latency_s for s in history if s.urgent == urgent][-window:]
    expected = max([prior_s] + same)
    if urgent:
        expected = max([expected] + [s.as_fault_replan() for s in history[-window:]])
    return expected


def ascent_time_left(cfg: Config, m: float, eta: float) -> float:
    """Seconds of stage-1 burn at eta T1 from mass m until the planning margin before burn-out."""
    return max(stage1_burn_time(cfg, m - cfg.vehicle.stage1_burnout_mass - ASCENT_MARGIN_KG, eta), 0.0)


def predict_state(cfg: Config, t: float, r, v, m: float, eta: float, t_fail: float, ascent: BurnPhase, lead_s: float) -> FaultState:
    """The state at t + lead (capped before stage-1 burn-out), flying ``ascent``'s directions at eta T1."""
    lead = float(np.clip(lead_s, 0.0, ascent_time_left(cfg, m, eta)))
    x0 = np.concatenate([r, v, [m]])
    if lead > 0.0:
        ph = BurnPhase.ascent(cfg, t, t + lead, eta, _resampled(ascent, t, t + lead))
        x0 = fly(Model.from_mars(cfg.mars), x0, [ph], rtol=1e-9)[-1]
    return FaultState(t + lead, x0[:3], x0[3:6], float(x0[6]), eta, min(t_fail, t + lead))


def _resampled(ph: BurnPhase, t0: float, tf: float) -> np.ndarray:
    n = len(ph.u) - 1 if ph.u is not None else 20
    return ph.direction(node_times(t0, tf, cgl_nodes(n)))


def remaining_phases(cfg: Config, phases: list[BurnPhase], t: float, m: float, phase: str, eta: float, eta2: float) -> list[BurnPhase]:
    """The plan in force from time t on, as the vehicle flies it from mass m in ``phase``.

    Stage 1 burns its propellant left at eta T1 (its burn-out follows from m), the coast ends at
    the plan's coast end (not before burn-out), stage 2 burns at eta2 T2 (whatever thrust the
    plan was made for); the current phase
    starts at t, its directions resampled there, with no stage drop once stage 2 burns.
    """
    by = {p.name: p for p in phases}
    out: list[BurnPhase] = []
    t0 = t
    if phase == "ascent":
        t_bo = stage1_burnout(cfg, t, m, eta)
        out.append(BurnPhase.ascent(cfg, t, t_bo, eta, _resampled(by["ascent"], t, t_bo)))
        t0 = t_bo
    if phase in ("ascent", "coast"):
        t_end = max(by["coast"].tf, t0)
        out.append(BurnPhase.coast(t0, t_end))
        t0 = t_end
    orb = by["orbit"]
    tf = max(orb.tf, t0)
    u = orb.u if phase != "orbit" else _resampled(orb, t0, tf)
    # the phase was planned at some thrust fraction of its own: fly it at eta2 T2, not eta2 times that
    # (a plan made after a stage-2 drop to 0.3 was predicted at 0.09 T2)
    k = eta2 * cfg.vehicle.stage2.thrust / orb.thrust if orb.thrust > 0.0 else 0.0
    out.append(replace(orb, t0=t0, tf=tf, u=u, thrust=k * orb.thrust, mdot=k * orb.mdot, drop_mass=orb.drop_mass if phase != "orbit" else 0.0))
    return out


def predict_ahead(cfg: Config, t: float, x: np.ndarray, phase: str, phases: list[BurnPhase], eta: float, eta2: float, t_fail: float, lead_s: float) -> FaultState:
    """The replan's initial state: ``x`` = [r, v, m] at t in ``phase``, flown on the plan in force
    (:func:`remaining_phases`) to t + lead, in the phase it is then in."""
    x = np.asarray(x, float)
    ahead = remaining_phases(cfg, phases, t, float(x[6]), phase, eta, eta2)
    t_end = t + max(lead_s, 0.0)
    flown = fly(Model.from_mars(cfg.mars), x, ahead, rtol=1e-9, t_end=t_end) if t_end > t else [x]
    xe = flown[-1]
    return FaultState(t_end, xe[:3], xe[3:6], float(xe[6]), eta, min(t_fail, t_end), phase=ahead[len(flown) - 1].name, eta2=eta2)


def stage1_burnout(cfg: Config, t: float, m: float, eta: float) -> float:
    """When stage 1 burns out [s], burning from mass m at t at eta T1 (the planner's propellant)."""
    return t + stage1_burn_time(cfg, max(m - cfg.vehicle.stage1_burnout_mass, 0.0), eta)


def cutoff_energy(cfg: Config, plan: Plan | None) -> float | None:
    """The stage-2 cut-off rule: the burn ends at this specific energy [J/kg], not on the clock.

    The target orbit's -mu / (2 a*) for a plan of type A or B (and for the nominal, ``plan`` None);
    the plan's own predicted final energy for C and D; None when that is not finite.
    """
    mu = cfg.mars.mu
    if plan is None or plan.orbit_type in ("A", "B"):
        return -mu / (2.0 * cfg.mission.target.radius)
    e = specific_energy(mu, plan.final[:3], plan.final[3:6])
    return e if math.isfinite(e) else None


def upgrade_type(cfg: Config, plan: Plan) -> str:
    """The type ``plan`` counts as for moving a decision up: its own, but B for an A plan whose
    plane is off by more than :data:`UPGRADE_PLANE_SHARE` of the tolerance (the hysteresis that
    keeps a marginal plane from moving the decision up and the next plan from moving it down)."""
    if plan.orbit_type != "A":
        return plan.orbit_type
    o = decided_orbit(plan)
    tol = UPGRADE_PLANE_SHARE * cfg.mission.classification.plane_tol  # rad
    return "A" if o is not None and max(abs(o.delta_i), abs(o.delta_raan)) <= tol else "B"


def faulted(fault: FaultState) -> bool:
    """Whether a thrust fault is estimated (eta or eta2 below 1)."""
    return fault.eta < 1.0 or fault.eta2 < 1.0


def keeps_reserve(fault: FaultState) -> bool:
    """Whether a replan warm from the plan in force keeps :data:`DEPLETION_RESERVE_KG` unburnt:
    whenever a thrust fault is estimated, whatever type is decided.

    A plan without a plan in force (:meth:`Replanner.plan` with no ``previous``: the paper cases,
    a fault before the cycle's first periodic replan, a cold start after failures) is the paper's
    decision, without the reserve: case 2 is B at the propellant floor, and would be C with it.
    The replans after it downgrade the decision when its orbit is out of reach with the reserve:
    case 1, A with 0.21 kg to spare, then flies B. A fault-free flight keeps none, whatever its
    type: with one, each downgrade made the next type unreachable (no-fault flight 14 of seed 1
    went A -> B -> D; session 5: 100 no-fault flights B -> C -> D, 78 % reached A).

    A plan's final mass is the model's: the stage-2 Isp (0.5 %, 1 sigma) and the navigation mass
    bias (0.2 kg) make the vehicle's ~0.32 kg (1 sigma) less or more. On 1 000 faulted flights
    (seed 1), with the reserve on B, C and D only, every decided flight that missed its orbit was
    an A flight that ran dry (19 of 445, at the 75.4 kg floor, e 0.0013-0.012); with it on A too,
    705 of 705 reach their orbit, and A reached falls from 432 to 296 (B 120 to 288, a rerun of
    the same flights): the price of a sure orbit is the plane of the marginal A flights (README,
    "Closed-loop guidance"). Spending the reserve when keeping it gives D (a retry without it)
    was measured and not kept: 792 flights reached an orbit, but 34 of 826 decided ones missed
    it, every one run dry at the floor (32 C, 2 B)."""
    return faulted(fault)


class Replanner:
    """SJTR with the look-ahead and warm-start policy; two solvers (without and with the
    reserve), each reused."""

    def __init__(self, cfg: Config, warm_start=None, reserve_kg: float = DEPLETION_RESERVE_KG):
        self.cfg = cfg
        self.solver = SJTRSolver(cfg)
        # the solver for the replans that keep the reserve (keeps_reserve): the floor raised
        self.reserve_solver = SJTRSolver(cfg.with_solver(propellant_reserve=cfg.solver.propellant_reserve + reserve_kg)) if reserve_kg > 0 else self.solver
        self.warm_start = warm_start
        self._p3: dict[int, SJTRSolver] = {}  # the B check's P3 solver for each of the two solvers above
        self.last: Plan | None = None
        self._nominal: list[BurnPhase] | None = None  # the nominal ascent's phases, read once

    def plan(self, fault: FaultState, previous: Plan | None = None) -> Plan:
        """A verified-or-not plan from ``fault``: warm-started from ``previous`` when given; else,
        with no thrust fault estimated, from the nominal ascent (the plan in force before any
        replan; the warm-start tables hold faults only); else from the configured warm start
        (the cold start by default)."""
        if previous is not None:
            p = self._from_previous(fault, previous)
        elif not faulted(fault):
            p = self._from_nominal(fault)
        else:
            p = replan(self.cfg, fault, solver=self.solver, warm_start=self.warm_start)
        self.last = p
        return p

    def _from_nominal(self, fault: FaultState) -> Plan:
        if self._nominal is None:
            self._nominal = load_nominal_phases(self.cfg.mars.g0)
        guess = guess_from_phases(self._nominal, PhaseSetup.build(self.cfg, fault), self.solver.ops)
        p = replan(self.cfg, fault, solver=self.solver, guess=guess)
        p.extra["warm_start"] = {"method": "nominal", "used": True, "reason": "no thrust fault: the nominal ascent is the plan in force"}
        return p

    def _from_previous(self, fault: FaultState, previous: Plan) -> Plan:
        """Warm from the plan in force. Once rescue orbit II (C) is decided, the problem is P2's
        (the highest circular orbit, :mod:`..planning.rescue`): P5's penalties would pull back
        towards the unreachable target altitude and leave the orbit eccentric. P5 is the fallback
        when P2 does not give a verified C. Before A or B is given up for C, P3 checks that B is
        out of reach (:meth:`_b_check`)."""
        solver = self.reserve_solver if keeps_reserve(fault) else self.solver
        ps = PhaseSetup.build(solver.cfg, fault)
        guess = guess_from_plan(previous, ps, solver.ops)
        if previous.orbit_type == "C":
            rescue = result_to_plan(solver.cfg, p2_for(solver).solve(fault, guess=guess))
            if rescue.verified and rescue.orbit_type == "C":
                rescue.extra["warm_start"] = {"method": "previous-plan", "used": True, "reason": "P2: rescue orbit II decided"}
                return rescue
        p = replan(solver.cfg, fault, solver=solver, guess=guess)
        p.extra["warm_start"] = {"method": "previous-plan", "used": True, "reason": ""}
        if p.verified and p.orbit_type == "C" and RANK[previous.orbit_type] <= RANK["B"]:
            return self._b_check(solver, fault, p)
        return p

    def _b_check(self, solver: SJTRSolver, fault: FaultState, p: Plan) -> Plan:
        """``p`` (a verified P5 plan of type C, from a plan in force of A or B) re-solved as P3
        (target altitude and circular hard, least plane deviation: B's own problem, the
        baseline's step 2), warm from ``p``; the P3 plan when it verifies as B, else ``p``.

        Why: P5's L1 penalties price 1 deg of plane like ~3.9 km of altitude (weights 6e5 : 1e7),
        so near the propellant floor P5 ends at C (e.g. 297.4 km, plane 0.45 deg off) where B
        (300 km, plane 6 deg off) is reachable, and decisions never move back up. On the 200
        no-fault flights of seed 1 (session 4) all 5 C decisions and the 2 D ones (each through
        C) were such flights: once C was decided, P2 reached circular orbits 4 to 13 km above the
        target altitude."""
        key = id(solver)
        if key not in self._p3:
            b = solver.cfg.baseline
            self._p3[key] = SJTRSolver(solver.cfg.with_solver(max_iterations=b.max_iterations), p3_spec(b.hard_p3, b.lambda_i, b.lambda_raan))
        p3 = result_to_plan(solver.cfg, self._p3[key].solve(fault, guess=plan_guess(p, PhaseSetup.build(solver.cfg, fault))))
        if p3.verified and p3.orbit_type == "B":
            p3.extra["warm_start"] = {"method": "previous-plan", "used": True, "reason": f"P3: B reachable where P5 gave {p.orbit_type}"}
            return p3
        return p


@dataclass(frozen=True)
class CycleParams:
    """The cycle's settings (times in s of sim time). The defaults are the measured choice
    (benchmarks/cadence_study.py)."""

    cadence_s: float = 20.0  # periodic replans in the stage-1 and stage-2 burns
    coast_cadence_s: float = 150.0  # periodic replans in the coast (nothing but drag and nav error acts)
    final_hold_s: float = 15.0  # no replan starts this close to the planned orbit-burn end
    max_failures: int = 3  # failed replans in a row after which the next one is a cold start
    retry_s: float = 1.0  # a failed replan on a new fault estimate is retried this soon
    look_ahead_s: float = 1.0  # the look-ahead before any latency was measured
    latency_margin: float = 1.5  # the look-ahead is this times the largest of the recent latencies
    latency_window: int = 5  # how many recent latencies


@dataclass(frozen=True)
class Request:
    """One replan to solve: from ``fault`` (the predicted state), warm-started from ``previous``
    (None: the cold or configured warm start)."""

    t_s: float  # when the navigation state was taken
    fault: FaultState
    previous: Plan | None
    urgent: bool  # asked for by a new fault estimate
    look_ahead_s: float


@dataclass
class GuidanceCycle:
    """The guidance cycle around the replanner (issue 11, item 2). Rules:

    - Cadence: a replan every ``cadence_s`` in the burns and every ``coast_cadence_s`` in the coast,
      with and without a fault; at once on a new fault estimate (stage 1: eta, stage 2: eta2).
      A periodic replan waits until the plan in force has started (its state is predicted on
      that plan, which the vehicle does not fly before its start: with a 60 s look-ahead over
      the 20 s cadence a no-fault flight ended at e 0.0036 instead of 0.0000). After a replan
      asked for in the coast, the next one is due at the planned ignition if that comes before
      ``coast_cadence_s``, and ``cadence_s`` on when the look-ahead carried the replan into the
      burn (without this, the first 58 to 160 s of the 196 s burn went without a replan when
      the look-ahead was long, and a B flight missed its orbit at e 0.0016).
    - Each replan starts from the latest navigation state flown ahead on the plan in force by the
      expected latency (:meth:`look_ahead`), warm-started from the plan in force; after
      ``max_failures`` failed replans in a row the next one is a cold start.
    - Final hold: no replan starts when its state would lie within ``final_hold_s`` of the planned
      orbit-burn end; from then on the cut-off is commanded by energy (:func:`cutoff_energy`).
      A new fault estimate lifts the hold: the burn end is judged again at the estimated thrust
      (:meth:`_burn_end`).
    - Decisions (published with a reason). A replan worse than the decided type revises it at
      once when it answers a new fault estimate (the plan in force was made for a thrust no
      longer there); a periodic replan worse than the decided type is not flown but held as a
      candidate and confirmed by the next replan (due at once): when that one is worse too, the
      decision moves to the better of the two and the later plan is flown; when it is not, the
      candidate is dropped. A replan better than the decided type is flown (its orbit also meets
      the decided type's rule); when the next flown replan is better too, the decision moves up
      to the worse of the two, once per flight (:meth:`_better_after`). Against flip-flopping: every
      change needs two replans in a row that agree (but a fault estimate's downgrade), and a
      decision moves up at most once, so it turns back at most once (A -> B -> A -> B, or
      A -> B -> C -> B -> C -> D: flight 105 of the 1 000 faulted flights of seed 1).
    - Failures (an unusable state, no plan, a plan that does not verify): the plan in force is kept
      and the failure counted; a failed urgent replan is retried after ``retry_s``.
    """

    cfg: Config
    phases: list[BurnPhase]  # the plan in force (at launch: the nominal ascent)
    params: CycleParams = CycleParams()
    fixed_latency_s: float | None = None  # a fixed look-ahead (deterministic runs) instead of the measured one
    plan: Plan | None = None
    decided: str = "A"
    eta: float = 1.0
    eta2: float = 1.0
    t_fail: float | None = None
    replans: int = 0
    failed_replans: int = 0
    failures_in_row: int = 0
    cold_starts: int = 0
    held: int = 0
    holding: bool = False
    decisions: list[dict] = field(default_factory=list)
    latencies_s: list[float] = field(default_factory=list)
    failures: list[tuple[float, str]] = field(default_factory=list)  # (t [s], reason) of each failed replan
    _next_due: float = 0.0
    _urgent: bool = False
    _candidate: str | None = None
    _better: str | None = None  # the type of the last flown replan, when better than the decided one
    upgraded: bool = False  # the decision has moved up once (the rule allows one move up per flight)

    def __post_init__(self):
        self._next_due = self.params.cadence_s
        self._decide(0.0, self.decided, "nominal ascent")

    # -- inputs
    def on_estimate(self, est: FaultEstimate) -> None:
        """A new fault estimate: its thrust fraction is in force from now on and a replan is due."""
        if est.stage == 2:
            self.eta2 = est.eta
        else:
            self.eta = est.eta
        self.t_fail = est.fault_time if self.t_fail is None else self.t_fail
        self._urgent, self._next_due = True, -math.inf
        self.holding = False  # the hold was judged on the burn end at the thrust no longer there (_burn_end)

    @property
    def urgent(self) -> bool:
        """Whether the next replan answers a new fault estimate."""
        return self._urgent

    def look_ahead(self) -> float:
        """The expected latency [s]: the fixed one, or ``latency_margin`` x the largest recent one."""
        if self.fixed_latency_s is not None:
            return self.fixed_latency_s
        recent = self.latencies_s[-self.params.latency_window:]
        return self.params.latency_margin * max(recent) if recent else self.params.look_ahead_s

    # -- the cycle
    def request(self, t: float, r, v, m: float, phase: str) -> Request | None:
        """The replan to solve now from the navigation state (t, r, v, m) in ``phase``, or None.

        A replan that would start in the last ``ASCENT_MARGIN_KG`` of stage 1 waits for the coast.
        """
        if phase not in FLYING or self.holding or t < self._next_due - 1e-9:
            return None
        if not self._urgent and self.plan is not None and t < self.plan.fault.t:
            return None  # a periodic replan waits for the plan in force to start
        lead = self.look_ahead()
        if t + lead >= self._burn_end(t) - self.params.final_hold_s:
            self.holding = True
            return None
        if phase == "ascent":
            t_bo = stage1_burnout(self.cfg, t, m, self.eta)
            if t + lead > t_bo - stage1_burn_time(self.cfg, ASCENT_MARGIN_KG, self.eta):
                self._next_due = t_bo
                return None
        t_fail = self.t_fail if self.t_fail is not None else t + lead
        self._next_due = t + (self.params.coast_cadence_s if phase == "coast" else self.params.cadence_s)
        try:
            fs = predict_ahead(self.cfg, t, np.concatenate([r, v, [m]]), phase, self.phases, self.eta, self.eta2, t_fail, lead)
        except (InputError, RuntimeError) as exc:
            self.fail(t, f"no state to plan from: {exc}", self._urgent)
            return None
        if phase == "coast":
            self._next_due = self._due_after_coast_replan(t, fs)
        cold = self.plan is None or self.failures_in_row >= self.params.max_failures
        self.cold_starts += int(cold and self.plan is not None)
        return Request(t, fs, None if cold else self.plan, self._urgent, lead)

    def _due_after_coast_replan(self, t: float, fs: FaultState) -> float:
        """When the replan after one asked for at t in the coast is due: ``cadence_s`` on when the
        look-ahead carried it into the burn, else the planned ignition if that comes first."""
        if fs.phase != "coast":
            return t + self.params.cadence_s
        ignition = next(p.t0 for p in self.phases if p.name == "orbit")
        return min(self._next_due, ignition) if ignition > t else self._next_due

    def receive(self, req: Request, plan: Plan | None, latency_s: float, reason: str = "") -> bool:
        """The answer to ``req`` after ``latency_s``: True when ``plan`` is to be flown."""
        self.latencies_s.append(latency_s)
        t = req.t_s + latency_s
        if plan is None or not plan.verified:
            self.fail(t, reason or (_unverified_text(plan) if plan is not None else "no plan"), req.urgent)
            return False
        self.replans += 1
        self.failures_in_row = 0
        new = plan.orbit_type
        if RANK[new] > RANK[self.decided]:
            if not req.urgent and self._candidate is None:
                self._candidate, self._next_due = new, t
                self._better = None  # a worse replan between two better ones: not two in a row
                self.held += 1
                return False
            if req.urgent:
                self._decide(t, new, f"replan on a new fault estimate (eta {self.eta:.3f}, eta2 {self.eta2:.3f}) reaches {new}: {orbit_text(plan)}")
            else:
                to = min(self._candidate or new, new, key=RANK.__getitem__)
                self._decide(t, to, f"two replans in a row reach {self._candidate} then {new}: {orbit_text(plan)}")
        up = upgrade_type(self.cfg, plan)
        self._better = self._better_after(t, up, plan) if RANK[up] < RANK[self.decided] else None
        self._candidate = None
        self._urgent = False
        self.plan, self.phases = plan, list(plan.phases)
        return True

    def _better_after(self, t: float, new: str, plan: Plan) -> str | None:
        """A flown replan better than the decided type (``new``: its :func:`upgrade_type`): the
        decision moves up to the worse of it and the last flown replan when that one was better
        too, once per flight; returns what the next replan compares with (None after a move up).

        Why: a decision moved down in the stage-1 burn, on states whose drag and thrust the model
        does not know yet, stayed there while every later plan reached the better type. Of 200
        no-fault flights (seed 1, session 9), 6 of the 18 decided B did so at 60-80 s, and 2 of
        them ended 0.001-0.003 deg from A's inclination with 0.4-0.6 kg unburnt, counted B."""
        if self._better is None or self.upgraded:
            return new
        to = max(self._better, new, key=RANK.__getitem__)
        self.upgraded = True
        self._decide(t, to, f"two replans in a row reach {self._better} then {new}, better than {self.decided}: {orbit_text(plan)}")
        return None

    def fail(self, t: float, reason: str, urgent: bool = False) -> None:
        """A failed replan: the plan in force stays; counted."""
        self.failed_replans += 1
        self.failures_in_row += 1
        self.failures.append((t, reason))
        if urgent:
            self._next_due = t + self.params.retry_s

    def _burn_end(self, t: float) -> float:
        """When the orbit burn is expected to end [s], seen from time t: the plan in force's end,
        with what is left of the burn stretched by the plan's stage-2 thrust over the estimated
        one (the same propellant at a lower mass flow). Without the stretch a stage-2 drop inside
        the final hold got no replan: 4 of the 7 unreached A-C flights of a 300-flight Monte
        Carlo (seed 1) were stage-2 drops to eta2 0.16-0.28 after 565 s, flown open loop on the
        old plan's directions until the propellant ran out, e 0.001-0.010."""
        orbit = next(p for p in self.phases if p.name == "orbit")
        planned_eta2 = self.plan.fault.eta2 if self.plan is not None else 1.0
        start = max(orbit.t0, t)
        return start + max(orbit.tf - start, 0.0) * planned_eta2 / max(self.eta2, 1e-9)

    def _decide(self, t: float, orbit_type: str, reason: str) -> None:
        self.decided = orbit_type
        self.decisions.append({"t_s": float(t), "orbit_type": orbit_type, "reason": reason})


def _unverified_text(plan: Plan) -> str:
    """Why ``plan`` is not flown: the solver's status and message, and the re-integration's
    disagreement when there is one (a converged plan that does not verify says nothing else)."""
    v = plan.verification
    why = f"; re-integration: {v.reason}" if v is not None and v.reason else ""
    return f"plan not verified ({plan.status}: {plan.message}{why})"


def orbit_text(plan: Plan) -> str:
    o = plan.verification.orbit if plan.verification is not None else plan.final_orbit
    if o is None:
        return "no terminal orbit"
    return f"{o.altitude / 1e3:.2f} km, e {o.eccentricity:.2g}, plane off {math.degrees(max(abs(o.delta_i), abs(o.delta_raan))):.3f} deg"
