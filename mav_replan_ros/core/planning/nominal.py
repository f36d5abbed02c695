"""The nominal (fault-free, eta = 1) ascent from the launch site to the target orbit.

Solved once with SJTR, cached as ``mav_replan_ros/data/nominal_ascent.json`` (the plan contract)
and regenerated with ``mav-replan nominal``. A fault at t_fail starts from the nominal state at
t_fail, obtained by flying the cached plan with DOP853.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..config.params import Config
from ..errors import InputError
from ..model.dynamics import Model
from ..scp.problem import FaultState, PhaseSetup
from ..scp.solver import SJTRSolver
from .nominal_file import DATA_FILE, launch_state, load_nominal_phases, stage1_burnout_time
from .nominal_track import GRID_STEP_S, NominalTrack
from .plan import Plan
from .previous_plan import guess_from_plan
from .reintegration import flight_bounds, fly
from .replan import replan

# The nominal's cold starts: the initial guess's final pitch [deg] (solver.yaml
# ``initial_guess.pitch_deg`` is one of them). Measured cold from the pad: 76.18-76.35 kg final
# mass across these, the coast ending anywhere from 463 to 522 s: local optima of one problem.
NOMINAL_PITCHES_DEG = (10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
# A warm re-solve from the best plan is repeated while it gains more than this [kg]: SJTR stops on
# its successive-iterate test with the final mass still rising by 0.01-0.06 kg per re-solve
# (measured from the 15 deg start: 76.349, 76.406, 76.414, 76.417 kg).
POLISH_TOL_KG = 1e-3
MAX_POLISH = 12


def solve_nominal(cfg: Config, start: Plan | None = None) -> Plan:
    """The nominal ascent: SJTR from the pad cold from each of ``NOMINAL_PITCHES_DEG`` (or warm
    from ``start``), the heaviest verified A kept, then re-solved warm from itself until a
    re-solve gains less than ``POLISH_TOL_KG`` of final mass (:func:`polish`). Every fault on
    the nominal starts from it, and the closed loop flies it from the pad: a nominal left at a
    worse optimum takes its loss (0.7 kg of the 1.0 kg margin, measured) from every flight."""
    solver = SJTRSolver(cfg)
    fs = launch_state(cfg)
    if start is None:
        starts = [
            replan(cfg, fs, solver=SJTRSolver(cfg.with_solver(pitch=math.radians(p)))) for p in NOMINAL_PITCHES_DEG
        ]
    else:
        starts = [replan(cfg, fs, solver=solver, guess=_guess(cfg, fs, start, solver))]
    good = [p for p in starts if p.verified and p.orbit_type == "A"]
    if not good:
        best = starts[0]
        best.method = "sjtr-nominal"
        return best  # unverified or not A: save_nominal refuses it
    plan = polish(cfg, max(good, key=lambda p: p.final[6]), solver)
    plan.method = "sjtr-nominal"
    return plan


def polish(cfg: Config, plan: Plan, solver: SJTRSolver) -> Plan:
    """``plan`` re-solved warm from itself while each re-solve stays a verified A and gains more
    than ``POLISH_TOL_KG`` of final mass (at most ``MAX_POLISH`` re-solves)."""
    fs = plan.fault
    for _ in range(MAX_POLISH):
        nxt = replan(cfg, fs, solver=solver, guess=_guess(cfg, fs, plan, solver))
        if not (nxt.verified and nxt.orbit_type == "A" and nxt.final[6] > plan.final[6]):
            break
        gain, plan = nxt.final[6] - plan.final[6], nxt
        if gain < POLISH_TOL_KG:
            break
    return plan


def _guess(cfg: Config, fs: FaultState, plan: Plan, solver: SJTRSolver):
    return guess_from_plan(plan, PhaseSetup.build(cfg, fs), solver.ops)


def save_nominal(plan: Plan, path: Path = DATA_FILE) -> Path:
    if not plan.verified:
        raise RuntimeError(f"nominal ascent is not verified ({plan.status}: {plan.message}); not saving it")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(plan.to_dict(), indent=1))
    tmp.replace(path)
    return path


def fault_on_nominal(cfg: Config, t_fail: float, eta: float, path: Path = DATA_FILE) -> FaultState:
    """The fault state for a thrust drop to ``eta`` at ``t_fail`` on the nominal ascent."""
    for name, val in (("t_fail", t_fail), ("eta", eta)):
        if not isinstance(val, (int, float)) or not math.isfinite(val):
            raise InputError(f"{name} must be a finite number, got {val!r}")
    if not 0.0 <= eta <= 1.0:
        raise InputError(f"eta must be in [0, 1], got {eta:g}")
    if t_fail < 0.0:
        raise InputError(f"t_fail must be at or after launch, got {t_fail:g} s")
    t_bo = stage1_burnout_time(cfg)
    if t_fail >= t_bo:
        raise InputError(f"no fault: stage 1 already burnt out (t_fail {t_fail:g} s >= burn-out {t_bo:.2f} s)")
    phases = load_nominal_phases(cfg.mars.g0, path)
    x0 = launch_state(cfg)
    x = fly(
        Model.from_mars(cfg.mars), np.concatenate([x0.r, x0.v, [x0.m]]), phases, t_end=t_fail, **flight_bounds(cfg)
    )[-1]
    return FaultState(float(t_fail), x[:3], x[3:6], float(x[6]), float(eta), float(t_fail))


def nominal_track(cfg: Config, step_s: float = GRID_STEP_S) -> NominalTrack:
    """Tabulate the shipped nominal ascent over the stage-1 burn (one re-integration per grid
    time: seconds, offline)."""
    t_bo = stage1_burnout_time(cfg)
    t = np.append(np.arange(0.0, t_bo, step_s), np.nextafter(t_bo, 0.0))
    states = [fault_on_nominal(cfg, float(tk), 1.0) for tk in t]
    x = np.array([np.concatenate([s.r, s.v, [s.m]]) for s in states])
    ascent = load_nominal_phases(cfg.mars.g0)[0]
    u = np.array([ascent.direction(float(tk))[0] for tk in t])
    return NominalTrack(t, x, ascent.thrust / x[:, 6:7] * u, float(ascent.mdot))
