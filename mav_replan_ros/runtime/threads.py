"""One BLAS/OpenMP thread per process: the rule every worker and the solver child apply."""

from __future__ import annotations

import os

_THREAD_VARS = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)
SINGLE_THREAD_ENV = {k: "1" for k in _THREAD_VARS}


def pin_threads() -> None:
    """One BLAS/OpenMP thread in this process (several solver processes on 2 cores
    with default threading ran 5-10x slower per iteration)."""
    os.environ.update(SINGLE_THREAD_ENV)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - threadpoolctl is a pinned dependency
        pass
