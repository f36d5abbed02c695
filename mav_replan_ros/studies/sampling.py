"""Monte Carlo fault sampling (paper Section IV-A): t_fail ~ U[0, t1_std], eta uniform over ``faults.eta_range``.

The one sampler of ``dataset``, ``evaluate`` and ``compare --n``: a seed means the same faults
in all three. The Monte Carlo's fault profiles (:func:`~..core.flight.faults.random_fault`) draw
their stage-1 (t_fail, eta) over the same ranges (the eta range is written once, in
config/dispersions.yaml: the paper's)."""

from __future__ import annotations

import numpy as np

from ..core.config.params import Config
from ..core.planning.nominal_file import stage1_burnout_time


def sample_faults(cfg: Config, n: int, seed: int) -> np.ndarray:
    """[n, 2] array of (t_fail s, eta), reproducible from ``seed`` and ``n``: index i is the same
    fault for the same (seed, n); another n draws other etas (its t_fail are the same)."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, stage1_burnout_time(cfg), n)
    lo, hi = cfg.dispersions.faults.eta_range
    eta = rng.uniform(lo, hi, n)
    return np.stack([t, eta], axis=1)
