"""The multi-step baseline: the "general trajectory replanning method", downgrade scheme.

Paper Section III-A, Fig. 1: solve P4 (all five terminal constraints, maximise final mass, no
final-mass floor); if its optimum keeps the final mass above the floor (eq. 13), the original orbit
is reachable (A). Otherwise solve P3 (target altitude and circular hard, minimise the weighted
plane deviation, mass floor): feasible means rescue orbit I (B), or A when the plane deviation
vanishes too. Otherwise solve P2 (the highest circular orbit, mass floor): at or above the safe
altitude is rescue orbit II (C), below it (or infeasible) mission failure (D).

Feasibility rule. A step is feasible when its *verified* plan meets the step's conditions: the
re-integrated orbit is within the orbit-type tolerances of mission.yaml on the step's hard rows,
and the final mass is above the floor. Such a plan is a certificate, whether or not the SCP
reached its convergence test (an iteration cap only means the plan may not be optimal).

Infeasibility rule. Each step's "hard" rows are exact-penalty rows (weights ~100 times the rows'
multipliers, baseline.yaml), so every convex subproblem is feasible (no artificial infeasibility of the
linearised equalities) and the penalised optimum meets the hard rows exactly whenever the step is
feasible. A step is therefore declared infeasible when, after the SCP stops, the *verified*
terminal orbit still violates its hard conditions beyond the orbit-type tolerances of
mission.yaml (the same tolerances the SJTR decision uses). The conic solver's status cannot say
this: the slacks make every subproblem feasible by design.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..config.params import Config
from ..model.orbit import classify
from ..scp.problem import FaultState
from .plan import Plan, result_to_plan
from .step_solvers import STEPS, step_solver


@dataclass
class StepRecord:
    name: str
    status: str  # "feasible" | "infeasible"
    solver_status: str
    iterations: int
    time: float
    plan: Plan

    def as_dict(self) -> dict:
        o = self.plan.verification.orbit if self.plan.verification is not None else self.plan.final_orbit
        return {
            "name": self.name,
            "status": self.status,
            "solver_status": self.solver_status,
            "iterations": self.iterations,
            "time_s": self.time,
            "final_mass_kg": self.plan.final_mass,
            "delta_h_km": o.delta_h / 1e3 if o else None,
            "delta_i_deg": o.as_dict()["delta_i_deg"] if o else None,
            "delta_raan_deg": o.as_dict()["delta_raan_deg"] if o else None,
            "altitude_km": o.altitude / 1e3 if o else None,
        }


class GeneralReplanner:
    """P4 -> P3 -> P2 with one reusable SCP solver per step."""

    def __init__(self, cfg: Config):
        b = cfg.baseline
        cfg = cfg.with_solver(max_iterations=b.max_iterations)
        self.cfg = cfg
        self.solvers = {step: step_solver(cfg, step) for step in STEPS}

    def _step(self, name: str, fault: FaultState) -> Plan:
        plan = result_to_plan(self.cfg, self.solvers[name].solve(fault), method=f"general-{name}")
        return plan

    def replan(self, fault: FaultState) -> Plan:
        t0 = time.perf_counter()
        cfg = self.cfg
        c = cfg.mission.classification
        steps: list[StepRecord] = []

        def record(name, plan, feasible):
            steps.append(
                StepRecord(
                    name, "feasible" if feasible else "infeasible", plan.status, plan.iterations, plan.solve_time, plan
                )
            )

        def orbit_of(plan):
            v = plan.verification
            return v.orbit if (v is not None and v.ok) else None

        def mass_of(plan) -> float:  # the verified final mass [kg]; -inf without a verification
            v = plan.verification
            return float(v.final[6]) if v is not None else -np.inf

        # Step 1: P4
        p4 = self._step("P4", fault)
        o = orbit_of(p4)
        floor = cfg.vehicle.final_mass_floor - 1e-6
        ok4 = o is not None and classify(cfg, o) == "A" and mass_of(p4) >= floor
        record("P4", p4, ok4)
        if ok4:
            return self._finish(p4, "A", steps, t0)
        # Step 2: P3
        p3 = self._step("P3", fault)
        o = orbit_of(p3)
        ok3 = (
            o is not None
            and abs(o.delta_h) <= c.altitude_tol
            and o.eccentricity <= c.eccentricity_tol
            and mass_of(p3) >= floor
        )
        record("P3", p3, ok3)
        if ok3:
            return self._finish(p3, classify(cfg, o), steps, t0)
        # Step 3: P2
        p2 = self._step("P2", fault)
        o = orbit_of(p2)
        ok2 = o is not None and o.eccentricity <= c.eccentricity_tol and mass_of(p2) >= floor
        record("P2", p2, ok2)
        if ok2 and o.altitude >= cfg.mission.safe_altitude:
            return self._finish(p2, "C", steps, t0)
        return self._finish(p2, "D", steps, t0)

    def _finish(self, plan: Plan, orbit_type: str, steps: list[StepRecord], t0: float) -> Plan:
        plan.method = "general"
        plan.orbit_type = orbit_type
        # the chosen step's plan is verified if its re-integration agrees (it may have been cut
        # by the iteration cap: 'converged' keeps saying so)
        plan.verified = bool(plan.verification is not None and plan.verification.ok)
        plan.solve_time = time.perf_counter() - t0
        plan.iterations = sum(s.iterations for s in steps)
        plan.extra["steps"] = [s.as_dict() for s in steps]
        plan.extra["timing"] = {
            "build_s": sum(s.plan.extra["timing"]["build_s"] for s in steps),
            "conic_s": sum(s.plan.extra["timing"]["conic_s"] for s in steps),
            "per_iteration_ms": 1e3 * plan.solve_time / max(plan.iterations, 1),
        }
        return plan


def general_replan(cfg: Config, fault: FaultState, replanner: GeneralReplanner | None = None) -> Plan:
    return (replanner or GeneralReplanner(cfg)).replan(fault)
