"""The replanner's policy around SJTR: what each replan starts from and which problem it solves.

- With a plan in force: warm from it (:func:`~..planning.previous_plan.guess_from_plan`). Once
  rescue orbit II (C) is decided, P2 (the highest circular orbit, :mod:`..planning.rescue`);
  before A or B is given up for C, P3 checks that B is out of reach (:meth:`Replanner._b_check`).
- Without one and without a fault: from the nominal ascent (the plan in force before any replan;
  the warm-start tables hold faults only). Without one after a fault: the configured warm start
  (the cold start by default): the paper's decision.

What the vehicle is known to be (stage 2's thrust and Isp, the propellant reserve) travels with
the state to plan from (``FaultState.stage2``, :mod:`.vehicle_estimate`), so one solver serves
every replan.
"""

from __future__ import annotations

from ..config.params import Config
from ..model.orbit import ORBIT_TYPES
from ..planning.burn_phase import BurnPhase
from ..planning.nominal_file import load_nominal_phases
from ..planning.plan import Plan, result_to_plan
from ..planning.previous_plan import guess_from_phases, guess_from_plan
from ..planning.replan import replan
from ..planning.rescue import plan_guess
from ..planning.step_solvers import step_solver_for
from ..scp.problem import FaultState, PhaseSetup
from ..scp.solver import SJTRSolver
from .latency import warm_up

RANK = {t: k for k, t in enumerate(ORBIT_TYPES)}  # A < B < C < D: a larger rank is a worse type


def faulted(fault: FaultState) -> bool:
    """Whether a thrust fault is estimated (eta or eta2 below 1)."""
    return fault.eta < 1.0 or fault.eta2 < 1.0


class Replanner:
    """SJTR with the warm-start and rescue policy of the module docstring; its solvers are reused."""

    def __init__(self, cfg: Config, warm_start=None):
        self.cfg = cfg
        self.solver = SJTRSolver(cfg)
        self.warm_start = warm_start
        self.last: Plan | None = None
        self._nominal: list[BurnPhase] | None = None  # the nominal ascent's phases, read once
        self._warm_up: list[tuple[Plan, float, bool]] | None = None

    def warm_up(self) -> list[tuple[Plan, float, bool]]:
        """:func:`.latency.warm_up` with this replanner, timed on the first call only (a Monte
        Carlo worker flies all its flights with one replanner, as the node does with its child)."""
        if self._warm_up is None:
            self._warm_up = warm_up(self.cfg, self.plan)
        return self._warm_up

    def plan(self, fault: FaultState, previous: Plan | None = None, *, warm_start=None, on_iteration=None) -> Plan:
        """A verified-or-not plan from ``fault``, warm-started from ``previous`` when given.

        ``warm_start``: this request's warm start in place of the replanner's own (used where no
        plan is in force); ``on_iteration``: called with (record, iterations so far) after each
        iteration of the SCP solver, for this request only."""
        self.solver.on_iteration = on_iteration
        try:
            if previous is not None:
                p = self._from_previous(fault, previous)
            elif not faulted(fault):
                p = self._from_nominal(fault)
            else:
                p = replan(self.cfg, fault, solver=self.solver, warm_start=warm_start or self.warm_start)
        finally:
            self.solver.on_iteration = None
        self.last = p
        return p

    def _from_nominal(self, fault: FaultState) -> Plan:
        if self._nominal is None:
            self._nominal = load_nominal_phases(self.cfg.mars.g0)
        guess = guess_from_phases(self._nominal, PhaseSetup.build(self.cfg, fault), self.solver.ops)
        p = replan(self.cfg, fault, solver=self.solver, guess=guess)
        p.extra["warm_start"] = {
            "method": "nominal",
            "used": True,
            "reason": "no thrust fault: the nominal ascent is the plan in force",
        }
        return p

    def _from_previous(self, fault: FaultState, previous: Plan) -> Plan:
        """Warm from the plan in force; P2 once C is decided (P5 the fallback when P2 gives no
        verified C: P5's penalties would pull back towards the unreachable target altitude and
        leave the orbit eccentric); the B check before A or B is given up for C."""
        solver = self.solver
        ps = PhaseSetup.build(self.cfg, fault)
        guess = guess_from_plan(previous, ps, solver.ops)
        if previous.orbit_type == "C":
            rescue = result_to_plan(self.cfg, step_solver_for(solver, "P2").solve(fault, guess=guess))
            if rescue.verified and rescue.orbit_type == "C":
                rescue.extra["warm_start"] = {
                    "method": "previous-plan",
                    "used": True,
                    "reason": "P2: rescue orbit II decided",
                }
                return rescue
        p = replan(self.cfg, fault, solver=solver, guess=guess)
        p.extra["warm_start"] = {"method": "previous-plan", "used": True, "reason": ""}
        if p.verified and p.orbit_type == "C" and RANK[previous.orbit_type] <= RANK["B"]:
            return self._b_check(fault, p)
        return p

    def _b_check(self, fault: FaultState, p: Plan) -> Plan:
        """``p`` (a verified P5 plan of type C, from a plan in force of A or B) re-solved as P3
        (target altitude and circular hard, least plane deviation: B's own problem, the
        baseline's step 2), warm from ``p``; the P3 plan when it verifies as B, else ``p``.

        Why: P5's L1 penalties price 1 deg of plane like ~3.9 km of altitude (weights 6e5 : 1e7),
        so near the propellant floor P5 ends at C (e.g. 297.4 km, plane 0.45 deg off) where B
        (300 km, plane 6 deg off) is reachable, and decisions never move back up. On 200 no-fault
        flights all 5 C decisions and the 2 D ones (each through C) were such flights: once C was
        decided, P2 reached circular orbits 4 to 13 km above the target altitude."""
        p3 = result_to_plan(
            self.cfg,
            step_solver_for(self.solver, "P3").solve(fault, guess=plan_guess(p, PhaseSetup.build(self.cfg, fault))),
        )
        if p3.verified and p3.orbit_type == "B":
            p3.extra["warm_start"] = {
                "method": "previous-plan",
                "used": True,
                "reason": f"P3: B reachable where P5 gave {p.orbit_type}",
            }
            return p3
        return p
