"""Terminal conditions of the replanning problems P2-P5, as data the SCP engine consumes.

Each problem is a list of terminal functions psi(r_f, v_f) (nondimensional) and, for each, either
an L1 cost w |psi| (a penalised constraint, or an |.| objective) or a linear cost c psi, plus the
weight of (t3f - t2f) and whether the propellant bound (eq. 13) applies.

- P5 (SJTR, Section III-B): phi of eq. 8-12 with the paper's penalty weights.
- P4 (downgrade step 1): phi of eq. 8-12 hard; minimise t3f - t2f; no final-mass floor.
- P3 (step 2): eq. 8-10 hard; minimise lambda_i |i - i*| + lambda_W |W - W*|, mass floor.
- P2 (step 3): eq. 10 and 16 hard (circular at whatever radius); maximise a_f, mass floor.

"Hard" rows are exact-penalty rows with a weight far above every multiplier the objectives can
produce; a step is infeasible when its converged solution still violates them (see baseline.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config.params import Config
from ..model.orbit import decision_altitudes, terminal_constraints, wrap_angle
from .problem import PhaseSetup

TerminalFn = Callable[[np.ndarray, np.ndarray, "object"], tuple[np.ndarray, np.ndarray]]


# What each row of phi (eq. 8-12) measures: |r| - a* over a*, |v| - v* over v*, and angles
# (nearly, near the target orbit): r.v over a* v* the flight-path angle, r.1h over a* and v.1h
# over v* the two components of the plane's tilt. A row's tolerance is the verification's for
# its kind (see iteration.Search.negligible).
PHI_KINDS = ("length", "speed", "angle", "angle", "angle")


@dataclass(frozen=True)
class TerminalSpec:
    """A problem's terminal part. weights[i] > 0: cost w |psi_i|; else cost linear[i] psi_i.
    kinds[i]: what psi_i measures ("length" over a*, "speed" over v*, or an "angle" in rad)."""

    name: str
    functions: TerminalFn
    weights: np.ndarray
    linear: np.ndarray
    kinds: tuple[str, ...]
    time_cost: float = 1.0
    mass_floor: bool = True
    # the values of the objective rows (linear cost) at which the orbit type decided on the plan
    # changes (P2: its radius row at the safe altitude and at the edges of the target's altitude
    # band, :func:`p2_spec`); () for a problem whose objective decides no type
    decision_values: tuple[float, ...] = ()

    @property
    def n(self) -> int:
        return len(self.weights)

    @property
    def penalised(self) -> np.ndarray:
        return self.weights > 0

    @property
    def objective_rows(self) -> np.ndarray:
        """The rows with a linear cost (an objective, not a constraint)."""
        return (self.weights == 0) & (self.linear != 0)

    def decision_distance(self, psi: np.ndarray) -> float:
        """The least distance (row units) of an objective row of ``psi`` from a decision value;
        inf for a problem with none."""
        if not self.decision_values:
            return math.inf
        return float(np.min(np.abs(psi[self.objective_rows][:, None] - np.asarray(self.decision_values)[None, :])))

    def burn_cap(self, ps: PhaseSetup, unfloored_share: float) -> float:
        """Upper bound on t3f - t2f (nd): the propellant bound of eq. 13, or where the problem
        has no final-mass floor (P4), ``unfloored_share`` (solver.yaml ``terminal.p4_burn_share``)
        of the stage-2 ignition mass burnt."""
        return ps.burn_max if self.mass_floor else unfloored_share * ps.m30 / ps.mdot3


def _phi(r, v, ps):
    return terminal_constraints(r, v, ps.a_star, ps.v_star, ps.normal)


def sjtr_spec(weights) -> TerminalSpec:
    """P5: the paper's penalised terminal slacks (eq. 27, 29-30)."""
    return TerminalSpec("P5", _phi, np.asarray(weights, float), np.zeros(5), PHI_KINDS)


def p4_spec(hard: float) -> TerminalSpec:
    """P4: all five terminal constraints, maximise final mass, no final-mass floor."""
    return TerminalSpec("P4", _phi, np.full(5, hard), np.zeros(5), PHI_KINDS, time_cost=1.0, mass_floor=False)


def plane_elements(r, v, ps):
    """[i - i*, wrap(W - W*)] (rad) and their Jacobian [2, 6], from h = r x v."""
    h = np.cross(r, v)
    hn = float(np.linalg.norm(h))
    tgt = ps.cfg.mission.target
    c = h[2] / hn
    inc = math.acos(max(-1.0, min(1.0, c)))
    raan = math.atan2(h[0], -h[1])
    dc_dh = np.array([0.0, 0.0, 1.0]) / hn - h[2] * h / hn**3
    s = math.sqrt(max(1e-300, 1.0 - c * c))
    di_dh = -dc_dh / s
    q = h[0] ** 2 + h[1] ** 2
    dw_dh = np.array([-h[1], h[0], 0.0]) / q

    # dh/dr = -[v x], dh/dv = [r x]
    def skew(a):
        return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])

    dh_dr, dh_dv = -skew(v), skew(r)
    J = np.zeros((2, 6))
    J[0, :3], J[0, 3:] = di_dh @ dh_dr, di_dh @ dh_dv
    J[1, :3], J[1, 3:] = dw_dh @ dh_dr, dw_dh @ dh_dv
    return np.array([inc - tgt.inclination, wrap_angle(raan - tgt.raan)]), J


def p2_spec_for(cfg: Config) -> TerminalSpec:
    """P2 with the baseline's weights (baseline.yaml), solver.yaml's tie break and the decision
    radii of the orbit types."""
    b, a = cfg.baseline, cfg.mission.target.radius
    return p2_spec(
        b.hard_p2,
        b.altitude_gain,
        cfg.solver.tie_break,
        tuple((cfg.mars.radius + h) / a for h in decision_altitudes(cfg)),
    )


def p3_spec(hard: float, lam_i: float, lam_raan: float, tie_break: float) -> TerminalSpec:
    """P3: target altitude, circular (eq. 8-10 hard); least weighted plane deviation.

    P2 and P3 say nothing about propellant; where their optimum leaves it free (a reachable
    plane, say) the burn would be arbitrary and the thrust could be wasted (|u| < 1). The weight
    ``tie_break`` on (t3f - t2f) (solver.yaml ``terminal.tie_break``, a thousandth of P4's and
    P5's) breaks that tie towards the shortest burn."""

    def fn(r, v, ps):
        phi, J = _phi(r, v, ps)
        pl, Jp = plane_elements(r, v, ps)
        return np.concatenate([phi[:3], pl]), np.vstack([J[:3], Jp])

    return TerminalSpec(
        "P3",
        fn,
        np.array([hard, hard, hard, lam_i, lam_raan]),
        np.zeros(5),
        PHI_KINDS[:3] + ("angle", "angle"),
        time_cost=tie_break,
    )


def p2_spec(
    hard: float, altitude_gain: float, tie_break: float, decision_radii: tuple[float, ...] = ()
) -> TerminalSpec:
    """P2: the highest circular orbit: |v| = sqrt(mu/|r|) (eq. 16), r.v = 0 (eq. 10), max a_f;
    ``tie_break`` weighs (t3f - t2f) as P3's does (:func:`p3_spec`).

    ``decision_radii``: the terminal radii over a* (the radius row is r_f / a* - 1) at which a
    circular orbit changes type (:func:`~..model.orbit.decision_altitudes`): where the iterate is
    far from all of them, the solve may stop on a coarser step (``stationary.objective``); without
    them (the default) it never does (:func:`p2_spec_for` gives them).
    """

    def fn(r, v, ps):
        rn = float(np.linalg.norm(r))
        vn = float(np.linalg.norm(v))
        mu = ps.model.mu
        vc = math.sqrt(mu / rn)
        psi = np.array([(vn - vc) / ps.v_star, float(r @ v) / (ps.a_star * ps.v_star), rn / ps.a_star - 1.0])
        J = np.zeros((3, 6))
        J[0, :3] = 0.5 * vc / rn * r / rn / ps.v_star  # d(-vc)/dr = +vc/(2 rn) rhat
        J[0, 3:] = v / vn / ps.v_star
        J[1, :3] = v / (ps.a_star * ps.v_star)
        J[1, 3:] = r / (ps.a_star * ps.v_star)
        J[2, :3] = r / (rn * ps.a_star)
        return psi, J

    return TerminalSpec(
        "P2",
        fn,
        np.array([hard, hard, 0.0]),
        np.array([0.0, 0.0, -altitude_gain]),
        ("speed", "angle", "length"),
        time_cost=tie_break,
        decision_values=tuple(float(x) - 1.0 for x in decision_radii),
    )
