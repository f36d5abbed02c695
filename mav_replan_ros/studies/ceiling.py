"""Each flight's ceiling: the best orbit type a guidance with perfect knowledge could have reached.

The planner is *told* the flight's draws (:func:`told_for`: ``dispersions.told_config``, the
density's altitude perturbation folded into its scale by the nominal's drag-loss weighting,
:func:`drag_weights`) and its true fault profile (the stage's settled thrust fraction:
``eta_second`` of a double drop, else ``eta``). A faulted flight is solved from the true state at
its first fault declaration (the record's ``truth_at_detection``), a no-fault flight from the pad.
Then the baseline's ladder (``planning/baseline.py``), best type first, each problem warm and then
cold, stopping at the first type verified:

- A: P4 (the target orbit hard, the final mass maximised, no floor) with its verified final mass at
  or above the floor; from the pad, first the told nominal re-solve (:func:`told_solve`, as
  ``benchmarks/margin_budget.py --flights`` does), P4 the fallback;
- B: P3 (target altitude and circular hard, least plane deviation, mass floor: B's own problem);
- C: P2 (the highest circular orbit, mass floor), C at or above the safe altitude;
- D: none of these.

"Warm" starts from the SJTR (P5) answer of ``replan`` from the same state with the onboard warm
start (from the pad: from the nominal); "cold" from the solver's cold guess. A verified plan of
any solve counts for the type its verified orbit is, the P5 answer included, so the ceiling is
never below what SJTR decides for the told state; B and C take a certificate already in hand
before their own problem is solved (A does not: its margin is P4's optimum). Two shortcuts keep
a flight's ceiling near 0.4 s (32 sampled faults, mean 0.40 s against 1.5 s for the whole ladder,
on the loaded 2-core machine): a cold solve is skipped where the warm one verified and misses its
type by far more than the local optima spread (:data:`COLD_SKIP`), and when SJTR decides C or D,
P2 is solved first: a highest circular orbit far below the target altitude puts A and B out of
reach (:data:`P2_BOUND_M`), and the climb starts at C.

What the ceiling is not: every solve stops at a local SCP optimum, so a type above the ceiling
may still be reachable (the ceiling is what these solves found, not a proof that no guidance can
do better, nor that the type found is the best); a ceiling of A, B or C is a verified plan of the
told model, whose navigation and IMU errors cost an omniscient guidance nothing and are left out;
and a fault that settles after its declaration (a progressive decay, a double drop) is planned
at its settled fraction from the declaration on, a little below what the vehicle still had.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from ..core.config.params import Config, load_config
from ..core.errors import InputError
from ..core.flight.dispersions import Dispersion, dispersion_from_dict, told_config
from ..core.flight.replanner import RANK
from ..core.model.dynamics import Model, density, relative_velocity
from ..core.model.orbit import ORBIT_TYPES, classify, orbit_state
from ..core.planning.baseline import GeneralReplanner
from ..core.planning.nominal import solve_nominal
from ..core.planning.nominal_file import launch_state, load_nominal_phases
from ..core.planning.plan import Plan, result_to_plan
from ..core.planning.previous_plan import guess_from_plan
from ..core.planning.reintegration import flight_bounds, fly
from ..core.planning.replan import replan
from ..core.planning.rescue import plan_guess
from ..core.planning.warmstart import log as warm_start_log
from ..core.scp.guess import Guess
from ..core.scp.problem import FaultState, PhaseSetup, no_thrust_reason
from ..core.scp.solver import SJTRSolver

CEILING_KEYS = ("ceiling_type", "ceiling_margin_kg", "ceiling_start")
# the problem that tests each type, best first (planning/baseline.py's steps)
LADDER = (("A", "P4"), ("B", "P3"), ("C", "P2"))
# a verified final mass this far [kg] below the floor still counts as at the floor (the baseline's)
FLOOR_TOL_KG = 1e-6
# A verified warm solve that misses its type by more than this is not retried cold: P4 (A) by its
# final mass [kg] below the floor, P3 (B) by its altitude [m] off the target, P2 (C) by its
# apoapsis [m] below the safe altitude. The local optima of one problem from warm and cold starts
# differ by far less (the four paper cases and 16 sampled faults): P4 0.001-0.26 kg, P3 0-0.32 km,
# P2 0.03-0.16 km.
COLD_SKIP = {"P4": 0.5, "P3": 5e3, "P2": 2e3}
# A P2 plan whose apoapsis (its altitude: circular) ends this far [m] below the target's altitude
# band puts A and B out of reach (:func:`target_out_of_reach`): P2's optimum moves by 0.03-0.16 km
# between starts, and ends 15-45 km below the target on the sampled faults that come out C.
P2_BOUND_M = 5e3


def drag_weights(cfg: Config, dt: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Altitudes [m] along the nominal ascent inside the atmosphere, every ``dt`` s, and the share
    of the drag's velocity loss (drag acceleration x dt) at each (the force model's own density
    and relative velocity)."""
    mars, x0 = cfg.mars, launch_state(cfg)
    phases, model = load_nominal_phases(mars.g0), Model.from_mars(mars)
    start = np.concatenate([x0.r, x0.v, [x0.m]])
    states = []
    for t in np.arange(dt, phases[-1].tf, dt):
        x = fly(model, start, phases, t_end=float(t), **flight_bounds(cfg))[-1]
        if np.linalg.norm(x[:3]) - mars.radius >= mars.atmosphere_top:
            break
        states.append(x)
    X = np.asarray(states)
    hs = np.linalg.norm(X[:, :3], axis=1) - mars.radius
    v_rel = relative_velocity(model, X[:, :3], X[:, 3:6])
    loss = density(model, hs)[0] * np.einsum("ij,ij->i", v_rel, v_rel) / X[:, 6]
    return hs, loss / loss.sum()


def effective_density_factor(disp: Dispersion, hs: np.ndarray, w: np.ndarray) -> float:
    """The density scale the planner's exponential model would need for the same drag loss."""
    return disp.density_scale * float(w @ np.exp([disp.density(h) for h in hs]))


def told_for(cfg: Config, disp: Dispersion, hs: np.ndarray, w: np.ndarray) -> Config:
    """``cfg`` told the vehicle and atmosphere ``disp`` flies, the density perturbation folded into
    its scale by the drag weights ``(hs, w)`` of :func:`drag_weights`."""
    return told_config(cfg, disp, effective_density_factor(disp, hs, w))


def told_solve(told: Config, base: Plan) -> tuple[Plan, str | None]:
    """The told vehicle's nominal: warm from ``base``, and if that is not a verified A, from the
    six cold starts (``solve_nominal``); (plan, the start that gave a verified A or None)."""
    warm = solve_nominal(told, start=base)
    if warm.verified and warm.orbit_type == "A":
        return warm, "warm"
    cold = solve_nominal(told)
    return (cold, "cold") if cold.verified and cold.orbit_type == "A" else (warm, None)


@dataclass(frozen=True)
class CeilingContext:
    """What every flight of one configuration shares: the nominal (``solve_nominal``), the drag
    weights, and the warm start of the SJTR solves (None: cold)."""

    cfg: Config
    base: Plan
    heights_m: np.ndarray
    weights: np.ndarray
    warm_start: object | None = None

    @classmethod
    def build(cls, cfg: Config, warm_start=None) -> CeilingContext:
        hs, w = drag_weights(cfg)
        return cls(cfg, solve_nominal(cfg), hs, w, warm_start)


_CONTEXTS: dict[str, CeilingContext] = {}


def context_for(config_dir, warm_start=None) -> CeilingContext:
    """The :class:`CeilingContext` of ``config_dir``, built once per process (a worker's shards
    share it: the nominal and the drag weights take seconds)."""
    key = str(config_dir)
    if key not in _CONTEXTS:
        _CONTEXTS[key] = CeilingContext.build(load_config(config_dir), warm_start)
    return _CONTEXTS[key]


def settled_eta(fault: dict) -> float:
    """The thrust fraction a fault profile (``FaultProfile.as_dict()``) settles at."""
    return float(fault["eta_second"] if fault["profile"] == "double" else fault["eta"])


def true_fault_state(fault: dict, truth: dict) -> FaultState:
    """The true state at detection (``truth_at_detection``) with the profile's settled fraction."""
    eta = settled_eta(fault)
    s1, s2 = (eta, 1.0) if fault["stage"] == 1 else (1.0, eta)
    return FaultState(
        float(truth["t_s"]),
        np.asarray(truth["r_m"], float),
        np.asarray(truth["v_mps"], float),
        float(truth["m_kg"]),
        s1,
        float(fault["t_fail_s"]),
        str(truth["phase"]),
        s2,
    )


@dataclass(frozen=True)
class Certificate:
    """A verified plan's type (by its verified orbit and final mass), margin [kg] and start."""

    orbit_type: str
    margin_kg: float | None
    start: str

    def as_dict(self) -> dict:
        return dict(zip(CEILING_KEYS, (self.orbit_type, self.margin_kg, self.start)))


NONE = Certificate("D", None, "none")


def certify(cfg: Config, plan: Plan, start: str) -> Certificate:
    """What ``plan`` proves: the type of its verified orbit when the verification agrees and the
    verified final mass is at the floor or above (the baseline's feasibility rule), else D."""
    v = plan.verification
    floor = cfg.vehicle.final_mass_floor
    if v is None or not v.ok or v.final[6] < floor - FLOOR_TOL_KG:
        return NONE
    t = classify(cfg, v.orbit)
    return NONE if t == "D" else Certificate(t, float(v.final[6] - floor), start)


def _apoapsis(cfg: Config, plan: Plan) -> float:
    """The apoapsis altitude [m] of a plan's verified orbit (its altitude when circular); inf on an
    open orbit or without a verified one."""
    v = plan.verification
    if v is None or not v.ok or not 0.0 <= v.orbit.eccentricity < 1.0:
        return float("inf")
    return float(v.orbit.semi_major_axis * (1.0 + v.orbit.eccentricity) - cfg.mars.radius)


def _misses_by_far(cfg: Config, step: str, plan: Plan) -> bool:
    """Whether a warm solve of ``step`` verified and missed its type by more than :data:`COLD_SKIP`
    (P2: even its apoapsis below the safe altitude)."""
    v = plan.verification
    if v is None or not v.ok:
        return False
    if step == "P4":
        return bool(v.final[6] < cfg.vehicle.final_mass_floor - COLD_SKIP[step])
    if step == "P3":
        return abs(v.orbit.delta_h) > COLD_SKIP[step]
    return _apoapsis(cfg, plan) < cfg.mission.safe_altitude - COLD_SKIP[step]


def target_out_of_reach(cfg: Config, p2: Plan) -> bool:
    """Whether a P2 plan puts A and B out of reach: verified, at the floor or above, and even its
    apoapsis (its highest circular orbit's altitude, circular) below the target's altitude band
    by more than :data:`P2_BOUND_M` (P2 relaxes both: any plane, any altitude, the same floor)."""
    v, c = p2.verification, cfg.mission.classification
    if v is None or v.final[6] < cfg.vehicle.final_mass_floor - FLOOR_TOL_KG:
        return False
    return _apoapsis(cfg, p2) < cfg.mission.target.radius - cfg.mars.radius - c.altitude_tol - P2_BOUND_M


class Ladder:
    """One state's climb down :data:`LADDER`: each solve (problem, warm or cold) made at most once,
    its certificate kept; ``warm(solver)`` gives the warm guess (None: no warm start)."""

    def __init__(
        self, told: Config, fs: FaultState, warm: Callable[[SJTRSolver], Guess | None], found: list[Certificate]
    ):
        self.told, self.fs, self.warm, self.found = told, fs, warm, found
        self.general = GeneralReplanner(told)  # the solvers as the baseline builds them
        self.solved: dict[tuple[str, str], tuple[Plan, Certificate] | None] = {}

    def solve(self, step: str, start: str) -> tuple[Plan, Certificate] | None:
        """``step`` ("P4", "P3", "P2") from the ``start`` ("warm", "cold") guess; None: no warm guess."""
        if (step, start) not in self.solved:
            solver = self.general.solvers[step]
            guess = self.warm(solver) if start == "warm" else None
            out = None
            if start == "cold" or guess is not None:
                plan = result_to_plan(self.general.cfg, solver.solve(self.fs, guess=guess))
                out = plan, certify(self.told, plan, f"{step}-{start}")
                self.found.append(out[1])
            self.solved[step, start] = out
        return self.solved[step, start]

    def climb(self, first: str = "A") -> Certificate:
        """The first type from ``first`` down that a solve verifies, warm then cold (cold skipped
        where the warm solve misses by far, :func:`_misses_by_far`); a certificate in hand counts
        at its type's turn, before the type's problem is solved (A's excepted: A's margin is P4's
        optimum) and after it."""
        for target, step in LADDER[RANK[first] :]:
            best = min(self.found, key=lambda c: RANK[c.orbit_type], default=NONE)
            if target != "A" and RANK[best.orbit_type] <= RANK[target]:
                return best
            for start in ("warm", "cold"):
                got = self.solve(step, start)
                if got is None:
                    continue
                if RANK[got[1].orbit_type] <= RANK[target]:
                    return got[1]
                if start == "warm" and _misses_by_far(self.told, step, got[0]):
                    break
            best = min(self.found, key=lambda c: RANK[c.orbit_type], default=NONE)
            if RANK[best.orbit_type] <= RANK[target]:
                return best
        return NONE


def faulted_ceiling(ctx: CeilingContext, told: Config, fs: FaultState) -> Certificate:
    """The ceiling from a true fault state: the ladder warm from the SJTR answer of ``replan``.
    When that answer is C or D, P2 comes first: if it proves the target altitude out of reach
    (:func:`target_out_of_reach`) the climb starts at C."""
    if no_thrust_reason(told, fs):
        return Certificate("D", None, "no thrust")
    p5 = replan(told, fs, warm_start=ctx.warm_start)
    close = plan_guess(p5, PhaseSetup.build(told, fs)) if p5.phases and p5.final_orbit is not None else None
    found = [certify(told, p5, "P5")]
    ladder = Ladder(told, fs, lambda _solver: close, found)
    if RANK[found[0].orbit_type] >= RANK["C"]:
        got = ladder.solve("P2", "warm") or ladder.solve("P2", "cold")
        if got is not None and target_out_of_reach(told, got[0]):
            return ladder.climb("C")
    return ladder.climb()


def pad_ceiling(ctx: CeilingContext, told: Config) -> Certificate:
    """The ceiling of a no-fault flight: the told nominal (:func:`told_solve`) for A, then the
    ladder from the pad warm from the nominal."""
    plan, start = told_solve(told, ctx.base)
    c = certify(told, plan, f"nominal-{start or 'warm'}")
    if start is not None and c.orbit_type == "A":
        return c
    fs = launch_state(told)
    ps = PhaseSetup.build(told, fs)
    return Ladder(told, fs, lambda solver: guess_from_plan(ctx.base, ps, solver.ops), [c]).climb()


def flight_ceiling(ctx: CeilingContext, rec: dict) -> dict:
    """One flight record's ceiling: ``{ceiling_type, ceiling_margin_kg, ceiling_start}`` (the
    margin: the verified final mass less the final-mass floor at that type's optimum; None for D).
    A faulted flight with no fault declared has no true state to solve from, and one whose state
    the solvers refuse has none to solve either: its type is None, ``ceiling_start`` says why."""
    told = told_for(ctx.cfg, dispersion_from_dict(rec["dispersion"]), ctx.heights_m, ctx.weights)
    if rec["fault"] is None:
        return pad_ceiling(ctx, told).as_dict()
    if rec.get("truth_at_detection") is None:
        return dict(zip(CEILING_KEYS, (None, None, "undetected")))
    try:
        return faulted_ceiling(ctx, told, true_fault_state(rec["fault"], rec["truth_at_detection"])).as_dict()
    except InputError as exc:
        return dict(zip(CEILING_KEYS, (None, None, f"unplannable: {exc}")))


@contextmanager
def _quiet() -> Iterator[None]:
    """The warm start's fallback warnings held back (nothing is printed per flight; each plan
    records why its warm start was not used)."""
    level = warm_start_log.level
    warm_start_log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        warm_start_log.setLevel(level)


def with_ceiling(ctx: CeilingContext, rec: dict) -> dict:
    """``rec`` with its ceiling's keys and the time it took (``ceiling_s``)."""
    t0 = time.perf_counter()
    with _quiet():
        out = flight_ceiling(ctx, rec)
    return rec | out | {"ceiling_s": time.perf_counter() - t0}


def achieved_type(cfg: Config, rec: dict) -> str:
    """The type a flight achieved: its final decision when reached, else the type of the orbit it
    ended on (``orbit.classify``; D when it is none of A-C)."""
    if rec["reached"]:
        return rec["orbit_type"]
    f = rec["final"]
    return classify(cfg, orbit_state(cfg, np.asarray(f["r_m"], float), np.asarray(f["v_mps"], float)))


def ceiling_summary(cfg: Config, flights: list[dict]) -> dict:
    """Over the flights with a ceiling type: how many achieved it, the confusion table (ceiling type
    -> achieved type -> flights) and, for the no-fault flights, A reached among those whose
    ceiling is A; ``without``: the flights with no ceiling type (see :func:`flight_ceiling`)."""

    def share(k: int, m: int) -> float | None:
        return 100.0 * k / m if m else None

    rated = [f for f in flights if f.get("ceiling_type") is not None]
    achieved = [achieved_type(cfg, f) for f in rated]
    table = {c: dict.fromkeys(ORBIT_TYPES, 0) for c in ORBIT_TYPES}
    for f, a in zip(rated, achieved):
        table[f["ceiling_type"]][a] += 1
    attained = sum(f["ceiling_type"] == a for f, a in zip(rated, achieved))
    clean_a = [f for f in rated if f["fault"] is None and f["ceiling_type"] == "A"]
    reached_a = sum(f["orbit_type"] == "A" and f["reached"] for f in clean_a)
    return {
        "flights": len(rated),
        "without": len(flights) - len(rated),
        "attained": attained,
        "attained_pct": share(attained, len(rated)),
        "confusion": table,
        "no_fault_ceiling_a": {
            "flights": len(clean_a),
            "reached_a": reached_a,
            "reached_a_pct": share(reached_a, len(clean_a)),
        },
    }
