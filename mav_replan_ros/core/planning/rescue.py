"""Rescue orbit II on an orbit: circularising an SJTR plan that decides C on an eccentric orbit.

SJTR's penalised terminal rows (problem P5, Section III-B) trade altitude against circularity
when the target altitude is out of reach: paper case 3 ends at 283.1 km with e = 0.0046 and its
perigee at 249.7 km, below the safe altitude. The orbit-type decision on an orbit
(:func:`~..model.orbit.classify_with_reason`) makes that D. The rescue is the baseline's last step,
P2 (the highest circular orbit, eq. 10 and 16 hard, mass floor: :func:`~..scp.terminal.p2_spec`),
warm-started from the SJTR plan (its directions and phase times, a close guess), which ends
circular at 284.0 km on case 3. The rescued plan is decided on its verified orbit by the same rule.

Measured: 31 P2 iterations on case 3 from the SJTR plan against 47 from the cold guess, and on
12 sampled faults that SJTR decides C a median of 33 against 40, ending on the cold P2's orbit
within 0.03 km. A warm replan's own close guess is a better start still: the neighbour table
holds circularised plans, so on 8 dispersed C faults (300 m, 3 m/s, 0.5 kg) P2 took 3-33
iterations from it against 12-50 from the SJTR plan, to the same orbit within 0.01 km. P2 leaves
the plane free, so its orbit may reach the target altitude: then the rescue is B.
"""

from __future__ import annotations

import time

from ..config.params import Config
from ..model.orbit import OrbitState, classify_with_reason
from ..scp.guess import Guess
from ..scp.problem import PhaseSetup
from ..scp.solver import SJTRSolver
from .plan import Plan, complete_verification, result_to_plan
from .step_solvers import step_solver


def decided_orbit(plan: Plan) -> OrbitState | None:
    """The orbit a plan is decided on: the verified one when the verification agrees, else the predicted."""
    v = plan.verification
    return v.orbit if (v is not None and v.ok) else plan.final_orbit


def needs_circularising(cfg: Config, plan: Plan) -> bool:
    """Whether a converged plan ends on a closed orbit with its terminal altitude at or above the
    safe altitude that is still not A, B or C on an orbit: too eccentric, or its perigee below the
    safe altitude (the case-3 plan; the rule that looked at the altitude alone called it C)."""
    o = decided_orbit(plan)
    if o is None or not plan.converged or not 0.0 <= o.eccentricity < 1.0:
        return False
    return o.altitude >= cfg.mission.safe_altitude and classify_with_reason(cfg, o)[0] == "D"


def plan_guess(plan: Plan, ps: PhaseSetup) -> Guess:
    """The plan's own solution as a close guess for a re-solve from the same state (nd times).

    Its ascent directions (None when no ascent is left to fly), and its orbit burn's directions
    and times: t2 is the burn's start (0 when the burn is under way), t3 its end."""
    by_name = {ph.name: ph for ph in plan.phases}
    ascent, orbit = by_name.get("ascent"), by_name["orbit"]
    assert orbit.u is not None  # the orbit burn is steered
    t0, unit = ps.fault.t, ps.scale.time
    return Guess(
        u1=ascent.u if ascent is not None else None,
        u3=orbit.u,
        t2=(orbit.t0 - t0) / unit,
        t3=(orbit.tf - t0) / unit,
        close=True,
    )


def circularise(cfg: Config, plan: Plan, solver_p2: SJTRSolver | None = None, guess: Guess | None = None) -> Plan:
    """``plan`` itself, verified, when it needs no rescue (:func:`needs_circularising`); else the P2 rescue,
    started from ``guess`` when it is a close one (a warm start's: the neighbour table holds
    circularised plans, the plan in force of a C flight is one), else from the SJTR plan.

    The rescued plan carries the decision on its verified orbit: C when circular with its perigee
    at or above the safe altitude, B when P2's highest circular orbit reaches the target altitude
    (P2 leaves the plane free), and ``extra['circularise']``: the P2 iterations, time and status,
    and the SJTR orbit it replaced. Its solve time and iterations are the sum of both solves.
    When P2 gives D too, the SJTR plan is kept, verified, and decided D with the reasons of both.

    ``plan`` may come unverified (:func:`.plan.result_to_plan` with ``verified=False``): whether
    it needs the rescue is then judged on its predicted orbit, which is what a verification that
    fails leaves too, and one that passes agrees with it on the orbit type (:func:`.plan.verify`).
    It is verified only if it is kept: a rescued plan's SJTR part is never flown.
    """
    if not needs_circularising(cfg, plan):
        return complete_verification(cfg, plan)
    t0 = time.perf_counter()
    solver = solver_p2 or step_solver(cfg, "P2")
    if guess is None or not guess.close:
        guess = plan_guess(plan, PhaseSetup.build(cfg, plan.fault))
    rescue = result_to_plan(cfg, solver.solve(plan.fault, guess=guess), method=plan.method)
    # the baseline's feasibility rule: a verified plan meeting the conditions is a certificate,
    # whether or not the SCP reached its convergence test (see baseline.py)
    ver = rescue.verification
    orbit = ver.orbit if ver is not None and ver.ok else None
    verified = orbit is not None
    orbit_type, reason = classify_with_reason(cfg, orbit, feasible=verified)
    if orbit_type == "D":
        complete_verification(cfg, plan)  # kept, so verified and decided on its verified orbit
    sjtr_orbit = decided_orbit(plan)
    sjtr_type, sjtr_reason = classify_with_reason(cfg, sjtr_orbit)
    elapsed = time.perf_counter() - t0
    info = {
        "iterations": rescue.iterations,
        "time_s": elapsed,
        "status": rescue.status,
        "verified": verified,
        "reason": reason,
        "sjtr_orbit": sjtr_orbit.as_dict() if sjtr_orbit is not None else None,
        "sjtr_reason": sjtr_reason,
    }
    if orbit_type == "D":
        # the attempt's time still counts in the replan's latency split (replan.replan)
        info["timing"] = {k: rescue.extra["timing"][k] for k in ("build_s", "conic_s")} | {
            "verification_s": ver.time if ver is not None else 0.0
        }
        plan.orbit_type = sjtr_type
        plan.extra["decision_reason"] = f"{sjtr_reason}; circularisation gave {orbit_type}: {reason}"
        plan.extra["circularise"] = info
        return plan
    rescue.orbit_type, rescue.verified = orbit_type, verified
    rescue.rescued_from = plan
    rescue.iterations += plan.iterations
    rescue.solve_time = plan.solve_time + elapsed
    rescue.extra["decision_reason"] = reason
    rescue.extra["circularise"] = info
    if "warm_start" in plan.extra:
        rescue.extra["warm_start"] = plan.extra["warm_start"]
    return rescue
