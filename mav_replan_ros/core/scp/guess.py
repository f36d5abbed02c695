"""Cold-start initial guess for SJTR (controls and phase end times), nondimensional units.

Ascent: the thrust direction blends from the relative-velocity direction (radial up when at rest)
to a ``pitch`` above the local horizontal in the target plane (docs/problem.md, 'Prototype
findings': a straight-line guess crashes low-altitude faults). Coast: until the Keplerian apoapsis
of the guessed burn-out state (or of the coast state itself) less half the orbit burn, so the burn
straddles apoapsis. Orbit burn: horizontal, prograde in the target plane, turning with the orbital rate, for 95 % of the
propellant left. The phases already flown are skipped. State guesses for the Picard iterations
are the straight lines r0 + v0 (t - t0) (the paper's linear interpolation from the start point).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mcpi.chebyshev import ChebOps
from ..mcpi.picard import propagate_phase
from ..model.dynamics import relative_velocity
from ..model.orbit import eccentricity_vector, semi_major_axis, specific_energy
from .problem import PhaseSetup


@dataclass
class Guess:
    """u1, u3 [N+1, 3]; t2, t3 phase end times measured from the replan start (nd).

    u1 is None, and t2 is 0 (the burn's start), for a replan without an ascent or coast still to
    fly (see :class:`.problem.PhaseSetup`); they are ignored there.

    ``close`` marks a guess of the whole solution (controls and times) expected near the optimum
    (a solved neighbourhood, the previous plan): SJTR then starts from the smaller trust region
    ``trust_region.initial_warm``, which saves the rejected steps a cold-sized region costs there.
    """

    u1: np.ndarray | None
    u3: np.ndarray
    t2: float
    t3: float
    close: bool = False
    # a warm start's guess for the P2 rescue, should SJTR decide C on an eccentric orbit (a table
    # that holds each C fault's circularised plan besides its SJTR plan); None: this guess
    rescue: Guess | None = None


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def _rotate(vec: np.ndarray, axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues rotation of one vector about a unit axis by each angle -> [M, 3]."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return vec * c + np.cross(axis, vec) * s + axis * float(axis @ vec) * (1.0 - c)


def time_to_apoapsis(mu: float, r: np.ndarray, v: np.ndarray) -> float:
    """Keplerian time from (r, v) to the next apoapsis; 0 if descending or unbound."""
    rn = float(np.linalg.norm(r))
    energy = specific_energy(mu, r, v)
    if energy >= 0.0 or float(r @ v) <= 0.0:
        return 0.0
    a = semi_major_axis(mu, r, v)
    e = float(np.linalg.norm(eccentricity_vector(mu, r, v)))
    if e < 1e-9:
        return 0.0
    cos_e = max(-1.0, min(1.0, (1.0 - rn / a) / e))
    big_e = math.acos(cos_e)  # ascending: E in [0, pi]
    mean = big_e - e * math.sin(big_e)
    return (math.pi - mean) / math.sqrt(mu / a**3)


def _ascent_directions(ps: PhaseSetup, s: np.ndarray) -> np.ndarray:
    """Blend from the relative-velocity direction (radial up at rest) to ``pitch`` above the
    horizontal in the target plane, at the ascent's node fractions s in [0, 1]."""
    r0 = ps.r0
    rhat0 = r0 / np.linalg.norm(r0)
    vrel = relative_velocity(ps.model, r0[None], ps.v0[None])[0]
    d0 = vrel / np.linalg.norm(vrel) if np.linalg.norm(vrel) * ps.scale.speed > 1.0 else rhat0
    along = _unit(np.cross(ps.normal, rhat0))
    pitch = ps.cfg.solver.pitch
    d1 = math.cos(pitch) * along + math.sin(pitch) * rhat0
    return _unit((1.0 - s)[:, None] * d0[None] + s[:, None] * d1[None])


def cold_guess(ps: PhaseSetup, ops: ChebOps) -> Guess:
    """The cold start for the phases of ``ps``: ascent, coast and orbit burn as the module says."""
    s = (ops.tau + 1.0) / 2.0
    r, v, m, u1, t2 = ps.r0, ps.v0, ps.m0, None, 0.0
    if "ascent" in ps.phases:
        u1 = _ascent_directions(ps, s)
        ph1 = propagate_phase(ops, ps.model, r, v, m, u1, ps.t1 / 2, ps.thrust1, ps.mdot1)
        r, v, m = ph1.r[-1], ph1.v[-1], ph1.m[-1]
    burn = 0.95 * ps.burn_max
    if "coast" in ps.phases:
        coast = max(ps.t2_min - ps.t1, time_to_apoapsis(ps.model.mu, r, v) - 0.5 * burn)
        coast = max(coast, 1.0 / ps.scale.time)
        ph2 = propagate_phase(ops, ps.model, r, v, m, np.zeros((len(s), 3)), coast / 2, 0.0, 0.0)
        r = ph2.r[-1]
        t2 = ps.t1 + coast
    e_along = _unit(np.cross(ps.normal, r / np.linalg.norm(r)))
    rate = ps.v_star / float(np.linalg.norm(r))
    u3 = _rotate(e_along, ps.normal, rate * burn * s)
    return Guess(u1=u1, u3=_unit(u3), t2=t2, t3=t2 + burn)
