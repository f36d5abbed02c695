"""What every learned warm start shares: the fault features it reads (the network's inputs, the
neighbour table's keys), the feasible phase times it gives, and its files' format version."""

from __future__ import annotations

import numpy as np

from ..scp.problem import PhaseSetup

MODEL_FORMAT = 1


def fault_features(ps: PhaseSetup) -> np.ndarray:
    """alpha = [r (3) m, v (3) m/s, m kg, t_fail s, eta] of the replan's initial state."""
    f = ps.fault
    return np.concatenate([f.r, f.v, [f.m, f.t_fail, f.eta]]).astype(float)


def feasible_times(ps: PhaseSetup, t2: float, burn: float) -> tuple[float, float]:
    """Guessed coast end t2 and burn duration (nd) -> feasible (t2f, t3f) (nd, eq. 13).

    The coast ends no earlier than :attr:`PhaseSetup.t2_min`; the burn lasts at least 1 s and
    at most ``burn_max`` (the final-mass floor).
    """
    t2 = max(t2, ps.t2_min)
    return t2, t2 + min(max(burn, 1.0 / ps.scale.time), ps.burn_max)
