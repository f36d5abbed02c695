"""The guidance cycle: every rule of when to replan, from what, what to fly and what to decide.

:class:`GuidanceCycle` is the one owner of these rules; the ROS-free closed loop
(:mod:`.closed_loop`, which solves in process) and the replanner node (through
:mod:`...runtime.replan_loop` and the solver process) only carry its requests to a solver and the
answers back. Each call returns what happened (:class:`Outcome`). Times are sim seconds since
launch; settings are guidance.yaml's (:class:`~..config.params.GuidanceParams`).

- **Cadence**: a replan every ``cadence.burn_s`` in the burns and ``cadence.coast_s`` in the coast,
  with and without a fault; at once on a new fault estimate. A periodic replan waits until the plan
  in force has started (its state is predicted on that plan: with a 60 s look-ahead over the 20 s
  cadence a no-fault flight ended at e 0.0036 instead of 0.0000). After a replan asked for in the
  coast, the next is due at the planned ignition if that comes first, and ``burn_s`` on when the
  look-ahead carried it into the burn. No replan starts in the last ``ascent_margin_kg`` of stage 1.
- **State and start**: the latest navigation state flown ahead by the look-ahead (:mod:`.latency`,
  :mod:`.prediction`), with stage 2 as the vehicle estimate knows it (:mod:`.vehicle_estimate`),
  warm from the plan in force; after ``failures.cold_after`` failures in a row, cold.
- **Reserve**: while A is decided, the reserve the burn's end will need (should the burn find the
  vehicle weaker, A gives way to B on the plane steering still to fly); below A, the reserve of
  what is known now (a rescue orbit short at the burn's end is eccentric: D). A decision moved
  below A on a plan made with A's reserve has the next replan due at once, with today's.
- **Stretch**: a new fault estimate below the thrust the plan in force is flown for stretches that
  plan's burn to it at once (:mod:`..planning.stretched_plan`: the same propellant at the lower
  flow), flown until the fault replan answers; on a 100x slower computer a fault replan takes ~10 s
  of flight, flown before on the old clock, pitching over too early.
- **Final hold**: no replan starts within ``final_hold_s`` of the planned orbit-burn end; the energy
  cut-off (:func:`.decision_rules.cutoff_energy`) ends the burn. A new fault estimate lifts the hold
  (the burn end is judged again at the estimated thrust).
- **Failures** (no state to plan from, no plan, not verified, a plan the vehicle would refuse, a
  lost solve): the plan in force stays; retried ``failures.retry_s`` later from the newest state.
  After a fault estimate, ``failures.d_after_s`` without a verified replan decides D. A periodic
  plan answered after its start is not flown either, and the next replan is due at once; a late
  fault plan is flown (the plan in force was made for the thrust no longer there).
- **Decisions** (:class:`.decisions.DecisionRules`): a worse replan revises the decision at once
  when it answers a new fault estimate; a worse periodic one is held until the next replan (due at
  once) confirms it; a better one is flown, and two better in a row move the decision up, once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..config.params import Config, GuidanceParams
from ..errors import InputError
from ..model.phases import FLIGHT_PHASES
from ..model.propulsion import stage1_burn_time
from ..planning.burn_phase import BurnPhase
from ..planning.plan import Plan
from ..planning.stretched_plan import stretched_phases, stretched_plan
from ..scp.problem import FaultState
from .decision_rules import cutoff_energy, unverified_text
from .decisions import DecisionRules
from .detection import FaultEstimate
from .latency import Solved, look_ahead
from .plan_acceptance import plan_refusal
from .prediction import predict_ahead, stage1_burnout
from .vehicle_estimate import VehicleEstimator


@dataclass(frozen=True)
class Request:
    """One replan to solve: from ``fault`` (the predicted state), warm from ``previous`` (None:
    the cold or configured warm start)."""

    t_s: float  # the navigation state's time
    fault: FaultState
    previous: Plan | None
    urgent: bool  # asked for by a new fault estimate
    look_ahead_s: float
    keeps_a: bool = False  # planned with the reserve of a flight decided A (the burn end's)


@dataclass(frozen=True)
class Outcome:
    """What one call of the cycle did."""

    request: Request | None
    plan: Plan | None = None  # the answer, when one came
    flown: bool = False  # the plan is to be flown from its start
    held: bool = False  # a worse periodic replan held until the next one confirms it
    cutoff_energy: float | None = None  # the flown plan's stage-2 cut-off [J/kg]
    decisions: tuple[dict, ...] = ()  # decision changes, in order ({t_s, orbit_type, reason})
    failure: str = ""  # why the replan failed; '' when it did not
    next_due_s: float = 0.0  # when the next replan is due [s]
    switch_deg: float | None = None  # the thrust direction's step at the flown plan's start [deg]


@dataclass
class GuidanceCycle:
    cfg: Config
    phases: list[BurnPhase]  # the plan in force (at launch: the nominal ascent)
    params: GuidanceParams = None  # type: ignore[assignment]  # None: cfg.guidance (set in __post_init__)
    fixed_look_ahead_s: float | None = None  # a fixed look-ahead (deterministic runs)
    plan: Plan | None = None
    eta: float = 1.0
    eta2: float = 1.0
    t_fail: float | None = None
    replans: int = 0
    failures_in_row: int = 0
    cold_starts: int = 0
    holding: bool = False
    failures: list[tuple[float, str]] = field(default_factory=list)  # (t, reason) of each failed replan
    solved: list[Solved] = field(default_factory=list)  # the answered replans, for the look-ahead
    latencies_s: list[float] = field(default_factory=list)  # compute seconds of every answered solve
    switch_deg: list[float] = field(default_factory=list)  # the direction step at each flown plan's start
    next_due: float = 0.0
    urgent: bool = False  # the next replan answers a new fault estimate
    unplanned_since: float | None = None  # the fault estimate no verified replan has answered yet [s]
    flown_for: tuple[float, float] = (1.0, 1.0)  # the stage thrust fractions the plan in force is flown for
    stretched: int = 0  # plans in force stretched to a new fault estimate

    def __post_init__(self):
        if self.params is None:
            self.params = self.cfg.guidance
        self.next_due = self.params.cadence.burn_s
        self.rules = DecisionRules(self.cfg)
        self._nav: tuple | None = None  # the newest IMU sample's navigation state (t, r, v, m, phase)
        self.estimator = VehicleEstimator(self.cfg)

    @property
    def decided(self) -> str:
        return self.rules.decided

    @property
    def decisions(self) -> list[dict]:
        return self.rules.decisions

    @property
    def held(self) -> int:
        return self.rules.held

    @property
    def upgraded(self) -> bool:
        return self.rules.upgraded

    @property
    def failed_replans(self) -> int:
        return len(self.failures)

    # -- inputs
    def on_estimate(self, est: FaultEstimate) -> Outcome | None:
        """A new fault estimate: its thrust fraction is in force from now on and a replan is due.
        Returns the plan in force stretched to it (:mod:`..planning.stretched_plan`), flown from the
        declaration until the replan answers; None when the estimate asks for no stretch (a thrust
        not below the one the plan in force is flown for) or no navigation state came yet."""
        old = self.flown_for[est.stage - 1]
        if est.stage == 2:
            self.eta2 = est.eta
            self.estimator.on_declaration(est.detection_time)
        else:
            self.eta = est.eta
        self.t_fail = est.fault_time if self.t_fail is None else self.t_fail
        self.urgent, self.next_due = True, -math.inf
        self.holding = False  # the hold was judged on the burn end at the thrust no longer there
        if self.unplanned_since is None:
            self.unplanned_since = est.detection_time
        return self._stretch(est, old)

    def _stretch(self, est: FaultEstimate, old: float) -> Outcome | None:
        if not (0.0 < est.eta < old) or self._nav is None:
            return None
        phases = stretched_phases(self.phases, est.detection_time, est.stage, old / est.eta)
        if phases is None:  # the stage's burn is not under way
            return None
        t, r, v, m, phase = self._nav
        now = max(est.detection_time, t)  # the newest state carried on a straight line to the declaration
        t_fail = min(self.t_fail if self.t_fail is not None else now, now)
        start = FaultState(now, r + v * (now - t), v, m, self.eta, t_fail, phase, self.eta2)
        plan = stretched_plan(self.plan, phases, start, self.decided, self.cfg.mars.g0)
        self.phases = phases
        self.flown_for = (est.eta, self.flown_for[1]) if est.stage == 1 else (self.flown_for[0], est.eta)
        self.stretched += 1
        cutoff = cutoff_energy(self.cfg, self.plan)
        return Outcome(None, plan, flown=True, cutoff_energy=cutoff, next_due_s=self.next_due)

    def on_imu(self, t: float, f_meas, r, v, m: float, phase: str) -> None:
        """An IMU sample with the navigation state of the same time (the vehicle estimate's input)."""
        self.estimator.update(t, f_meas, r, v, m, phase)
        self._nav = (t, np.asarray(r, float), np.asarray(v, float), float(m), phase)

    def look_ahead(self, rate: float = 1.0) -> float:
        """The next replan's look-ahead [s of sim time] at ``rate`` sim seconds per compute second."""
        if self.fixed_look_ahead_s is not None:
            return self.fixed_look_ahead_s
        return look_ahead(self.params.look_ahead, self.solved, self.urgent, rate)

    def prime(self, plan: Plan, compute_s: float, urgent: bool) -> None:
        """A solve timed outside the cycle (the replanner's warm-up, :func:`.latency.warm_up`): it
        sizes the next replans' look-ahead of its kind on this computer as it is now."""
        self.solved.append(Solved.of(plan, compute_s, urgent))

    # -- the cycle
    def request(self, t: float, r, v, m: float, phase: str, rate: float = 1.0) -> Request | Outcome | None:
        """The replan to solve now from the navigation state (t, r, v, m) in ``phase``; an
        :class:`Outcome` when the call itself failed a replan or decided; None when nothing is due."""
        if (d := self._no_plan_too_long(t)) is not None:
            return d
        if phase not in FLIGHT_PHASES or self.holding or t < self.next_due - 1e-9:
            return None
        if not self.urgent and self.plan is not None and t < self.plan.fault.t:
            return None  # a periodic replan waits for the plan in force to start
        lead = self.look_ahead(rate)
        if t + lead >= self.burn_end(t) - self.params.cadence.final_hold_s:
            self.holding = True
            return None
        keeps_a = self.decided == "A"
        m, known = self.estimator.knowledge(t, m, phase, self.eta2, keeps_a)
        if phase == "ascent":
            t_bo = stage1_burnout(self.cfg, t, m, self.eta)
            if t + lead > t_bo - stage1_burn_time(self.cfg, self.params.cadence.ascent_margin_kg, self.eta):
                self.next_due = t_bo
                return None
        t_fail = self.t_fail if self.t_fail is not None else t + lead
        self.next_due = t + (self.params.cadence.coast_s if phase == "coast" else self.params.cadence.burn_s)
        try:
            fs = predict_ahead(
                self.cfg, t, np.concatenate([r, v, [m]]), phase, self.phases, self.eta, self.eta2, t_fail, lead, known
            )
        except (InputError, RuntimeError, ArithmeticError, ValueError) as exc:
            return self._failed(None, t, f"no state to plan from: {exc}")
        if phase == "coast":
            self.next_due = self._due_after_coast_replan(t, fs)
        cold = self.plan is None or self.failures_in_row >= self.params.failures.cold_after
        self.cold_starts += int(cold and self.plan is not None)
        return Request(t, fs, None if cold else self.plan, self.urgent, lead, keeps_a)

    def receive(self, req: Request, plan: Plan | None, t_s: float, compute_s: float, reason: str = "") -> Outcome:
        """The answer to ``req`` (``plan``, None when none came: lost, raised; ``reason`` says why),
        in force from sim time ``t_s``, after ``compute_s`` of compute."""
        if plan is not None:
            self.latencies_s.append(compute_s)
            self.solved.append(Solved.of(plan, compute_s, req.urgent))
        if plan is None or not plan.verified:
            return self._failed(req, t_s, reason or (unverified_text(plan) if plan is not None else "no plan"), plan)
        if why := plan_refusal(self.cfg, plan):
            return self._failed(req, t_s, f"a plan the vehicle would refuse: {why}", plan)
        if not req.urgent and t_s > req.fault.t + 1e-9:
            return self._late(req, plan, t_s)
        self.replans += 1
        self.failures_in_row = 0
        self.unplanned_since = None
        verdict = self.rules.judge(t_s, plan, req.urgent, self.eta, self.eta2)
        if verdict.held:
            self.next_due = t_s  # the next replan confirms or drops the candidate
            return Outcome(req, plan, held=True, decisions=verdict.decisions, next_due_s=self.next_due)
        self.urgent = False
        if req.keeps_a and self.rules.decided != "A":
            self.next_due = t_s  # planned with the reserve of a flight that keeps A: again at once with today's
        step = self._direction_step(plan)
        if step is not None:
            self.switch_deg.append(step)
        self.plan, self.phases = plan, list(plan.phases)
        self.flown_for = (plan.fault.eta, plan.fault.eta2)
        return Outcome(
            req,
            plan,
            flown=True,
            cutoff_energy=cutoff_energy(self.cfg, plan),
            decisions=verdict.decisions,
            next_due_s=self.next_due,
            switch_deg=step,
        )

    def cutoff(self, plan: Plan | None) -> float | None:
        """The stage-2 cut-off energy for ``plan`` (the nominal's when None)."""
        return cutoff_energy(self.cfg, plan)

    # -- rules
    def _failed(self, req: Request | None, t: float, reason: str, plan: Plan | None = None) -> Outcome:
        self.failures_in_row += 1
        self.failures.append((t, reason))
        self.next_due = t + self.params.failures.retry_s
        return Outcome(req, plan, failure=reason, next_due_s=self.next_due)

    def _late(self, req: Request, plan: Plan, t: float) -> Outcome:
        """A periodic plan answered after its start: made for a state already flown past, it is
        not flown; the next replan is due at once, from the newest state (warm, as before)."""
        reason = f"late: answered at {t:.2f} s, after its start at {req.fault.t:.2f} s"
        self.failures.append((t, reason))
        self.next_due = t
        return Outcome(req, plan, failure=reason, next_due_s=self.next_due)

    def _no_plan_too_long(self, t: float) -> Outcome | None:
        """D once ``d_after_s`` has passed since a fault estimate without a verified replan."""
        since = self.unplanned_since
        if since is None or t - since < self.params.failures.d_after_s or self.decided == "D":
            return None
        self.unplanned_since = None
        d = self.rules.decide(
            t, "D", f"no verified replan in the {t - since:.1f} s since the fault estimate at {since:.2f} s"
        )
        return Outcome(None, decisions=(d,), next_due_s=self.next_due)

    def _direction_step(self, plan: Plan) -> float | None:
        """The angle [deg] between the plan in force's and ``plan``'s thrust directions at
        ``plan``'s start, when both steer the same burn there; None otherwise."""
        new = plan.phases[0] if plan.phases else None
        if new is None or new.u is None:
            return None
        old = next((p for p in self.phases if p.name == new.name and p.u is not None), None)
        if old is None:
            return None
        a, b = np.ravel(old.direction(new.t0)), np.ravel(new.direction(new.t0))
        return math.degrees(
            math.acos(float(np.clip(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)), -1.0, 1.0)))
        )

    def _due_after_coast_replan(self, t: float, fs: FaultState) -> float:
        """When the replan after one asked for at t in the coast is due: ``burn_s`` on when the
        look-ahead carried it into the burn, else the planned ignition if that comes first."""
        if fs.phase != "coast":
            return t + self.params.cadence.burn_s
        ignition = next(p.t0 for p in self.phases if p.name == "orbit")
        return min(self.next_due, ignition) if ignition > t else self.next_due

    def burn_end(self, t: float) -> float:
        """When the orbit burn is expected to end [s], seen from time t: the plan in force's end,
        with what is left of the burn stretched by the plan's stage-2 thrust over the estimated
        one (the same propellant at a lower mass flow). Without the stretch a stage-2 drop inside
        the final hold got no replan: 4 of the 7 unreached A-C flights of a 300-flight Monte
        Carlo were stage-2 drops after 565 s, flown on the old plan until the propellant ran out."""
        orbit = next(p for p in self.phases if p.name == "orbit")
        start = max(orbit.t0, t)
        return start + max(orbit.tf - start, 0.0) * self.flown_for[1] / max(self.eta2, 1e-9)
