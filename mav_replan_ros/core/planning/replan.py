"""The one call the CLI and the ROS nodes make to plan: SJTR, then an independent
re-integration of the plan, then the orbit-type decision on the verified terminal state, with
the warm start's guess before and the P2 rescue of a C plan after. It plans from a state in any
flight phase; what it returns is a :class:`.plan.Plan`.
"""

from __future__ import annotations

import time

from ..config.params import Config
from ..scp.problem import FaultState, PhaseSetup, no_thrust_reason, validate_fault
from ..scp.solver import SJTRSolver
from .plan import Plan, latency_timing, no_thrust_plan, result_to_plan
from .rescue import circularise
from .step_solvers import step_solver_for
from .warmstart import make_guess


def replan(cfg: Config, fault: FaultState, solver: SJTRSolver | None = None, guess=None, warm_start=None) -> Plan:
    """SJTR from ``fault`` (any flight phase), verified and classified. Raises InputError for
    unusable input only; a state with no thrust left to plan with gives :func:`no_thrust_plan`.

    ``warm_start`` (see :mod:`.warmstart`) supplies the initial guess from a stage-1 state (its
    tables hold stage-1 faults); it falls back to the cold start, with the reason logged and
    recorded in ``plan.extra['warm_start']``. From a coast or stage-2 state pass ``guess``
    (:func:`.previous_plan.guess_from_plan`) or take the cold start. The time spent on the guess
    counts in the solve time. A C decision whose orbit is not circular is rescued by a P2 solve
    (:func:`.rescue.circularise`, from the warm start's guess when there is one), so C always
    means a circular orbit above the safe altitude.

    ``plan.latency`` is the wall time of this call (the request to the verified plan), and
    ``plan.extra['timing']`` its split: the warm start's guess, the SCP build and conic time and
    the verification, of the SJTR solve and its P2 rescue together.
    """
    t_request = time.perf_counter()
    validate_fault(cfg, fault)
    why = no_thrust_reason(cfg, fault)
    if why:
        plan = no_thrust_plan(cfg, fault, why)
        plan.extra["warm_start"] = {"method": "none", "used": False, "reason": why}
        plan.latency = time.perf_counter() - t_request
        plan.extra["timing"] = latency_timing(0.0, 0.0, 0.0, 0.0, plan.latency, 0.0, 0)
        return plan
    solver = solver or SJTRSolver(cfg)
    t0 = time.perf_counter()
    info = None
    table_guess = None  # a warm start's guess, P2's start too should SJTR decide C (see circularise)
    if guess is None and warm_start is not None:
        if fault.phase == "ascent":
            guess, info = make_guess(warm_start, PhaseSetup.build(cfg, fault), solver.ops)
            table_guess = guess.rescue if guess is not None and guess.rescue is not None else guess
        else:
            info = {
                "method": warm_start.name,
                "used": False,
                "reason": f"the warm-start tables hold stage-1 states, not {fault.phase} ones",
            }
    t_guess = time.perf_counter() - t0
    info = info or {"method": "given" if guess is not None else "cold", "used": guess is not None, "reason": ""}
    plan = result_to_plan(cfg, solver.solve(fault, guess=guess), verified=False)
    if guess is not None and plan.status == "propagation_failed" and plan.iterations == 0:
        # the warm guess itself does not propagate (e.g. a network's times for a severe early
        # fault): the cold start, whose guess is built to propagate, rather than no plan
        first = plan
        plan = result_to_plan(cfg, solver.solve(fault, guess=None), verified=False)
        plan.solve_time += first.solve_time
        table_guess = None
        info = {
            "method": info["method"],
            "used": False,
            "reason": f"its guess did not propagate ({first.message}): cold start",
        }
    plan.solve_time += t_guess
    plan.extra["warm_start"] = info
    out = circularise(cfg, plan, step_solver_for(solver, "P2"), table_guess)
    out.latency = time.perf_counter() - t_request
    solved = [plan] if out is plan else [plan, out]  # a rescued plan: the SJTR solve, then P2
    parts = [
        p.extra["timing"] | {"verification_s": p.verification.time if p.verification is not None else 0.0}
        for p in solved
    ]
    if out is plan and "timing" in plan.extra.get("circularise", {}):
        parts.append(plan.extra["circularise"]["timing"])  # a P2 rescue that gave D: its time counts too
    build, conic, verification = (sum(p[k] for p in parts) for k in ("build_s", "conic_s", "verification_s"))
    out.extra["timing"] = latency_timing(
        t_guess, build, conic, verification, out.latency, out.solve_time, out.iterations
    )
    return out
