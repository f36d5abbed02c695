"""The baseline's step solvers: P4, P3 and P2 with baseline.yaml's weights and iteration cap.

The baseline scheme (:mod:`.baseline`) solves them in turn; the P2 rescue of a C plan
(:mod:`.rescue`) and the flight's B check (P3) solve one of them beside an SJTR solver, and take
it from :func:`step_solver_for`, which builds it once per SJTR solver.
"""

from __future__ import annotations

import weakref

from ..config.params import Config
from ..scp.solver import SJTRSolver
from ..scp.terminal import TerminalSpec, p2_spec_for, p3_spec, p4_spec

STEPS = ("P4", "P3", "P2")  # the baseline's order


def step_spec(cfg: Config, step: str) -> TerminalSpec:
    """The terminal problem of baseline step ``step`` (one of ``STEPS``)."""
    b = cfg.baseline
    if step == "P4":
        return p4_spec(b.hard_p4)
    if step == "P3":
        return p3_spec(b.hard_p3, b.lambda_i, b.lambda_raan, cfg.solver.tie_break)
    if step == "P2":
        return p2_spec_for(cfg)
    raise ValueError(f"no baseline step {step!r} (one of {', '.join(STEPS)})")


def step_solver(cfg: Config, step: str) -> SJTRSolver:
    """A new solver of baseline step ``step`` as the baseline builds it (baseline.yaml's
    ``max_iterations`` in place of solver.yaml's)."""
    return SJTRSolver(cfg.with_solver(max_iterations=cfg.baseline.max_iterations), step_spec(cfg, step))


_FOR: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def step_solver_for(solver: SJTRSolver, step: str) -> SJTRSolver:
    """The solver of baseline step ``step`` that goes with ``solver`` (same configuration),
    built once per solver and step."""
    steps = _FOR.setdefault(solver, {})
    if step not in steps:
        steps[step] = step_solver(solver.cfg, step)
    return steps[step]
