"""What the replanner node reports on /diagnostics: every counter, the latency percentiles and
their split, the decision and the plan in force (the node's ``diagnostic_values``)."""

from __future__ import annotations

import numpy as np

from ..core.planning.plan import TIMING_SPLIT


def replanner_values(node) -> dict:
    """Every counter, the latency percentiles and the decision, as published on /diagnostics."""
    cyc, solver = node.loop.cycle, node.solver
    p50, p99 = np.percentile(cyc.latencies_s, [50, 99]) if cyc.latencies_s else (np.nan, np.nan)
    vals: dict[str, object] = {
        **node.counters,
        **{f"solves_{k}": v for k, v in node.loop.counters.items()},
        "commands_refused": node.commands_refused,
    }
    vals |= {
        "replans": cyc.replans,
        "failed_replans": cyc.failed_replans,
        "cold_starts": cyc.cold_starts,
        "held": cyc.held,
        "solver_restarts": solver.restarts,
        "spare_restarts": solver.spare_restarts,
        "latency_p50_s": f"{p50:.4f}",
        "latency_p99_s": f"{p99:.4f}",
        **split_medians(node.splits),
        "plan_id": node.plan_id,
        "decided": cyc.decided,
    } | {f"action_{k}": v for k, v in node.action.counters.items()}
    if node.plan is not None:  # plan_from_t_s: the navigation state's time the plan in force was asked for at
        vals |= {
            "iterations": node.plan.iterations,
            "status": node.plan.status,
            "orbit_type": node.plan.orbit_type,
            "plan_from_t_s": f"{node.plan_from_t:.3f}",
        }
    return vals


def split_medians(splits) -> dict[str, str]:
    """The median of each part of the recent plans' latency split (guess, build, conic,
    verification, other), ``latency_<part>_p50_ms``; nan before the first plan."""
    return {f"latency_{k[:-2]}_p50_ms": f"{_median_ms(splits, k):.2f}" for k in TIMING_SPLIT}


def _median_ms(splits, k: str) -> float:
    """The median of part ``k`` of the latency splits, in ms; nan when there are none."""
    return 1e3 * float(np.median([t.get(k, np.nan) for t in splits])) if splits else np.nan
