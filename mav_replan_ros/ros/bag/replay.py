"""``mav-replan replay FILE``: republish a recording with its timing (and /clock), or with
``--replan`` re-solve each recorded solved plan (a stretched plan in force was not solved) from
its initial state (any flight phase, with the thrust fractions it was made with) and check that
the solve reaches the recorded plan's orbit type (a regression check for solver changes)."""

from __future__ import annotations

import time

from rclpy.serialization import deserialize_message

from ...core.planning.stretched_plan import STRETCHED
from .. import topics as T
from .bagio import iter_raw


def replan_check(path, config_dir=None, warm_start: str = "neighbour") -> list[dict]:
    """For each recorded plan: the state it was planned from (its initial state, in its flight
    phase, with its eta and eta2), re-solved now as the guidance cycle solved it, warm-started
    from the recorded plan before it (the first, and one the plan before cannot warm-start, with
    ``warm_start``); compare the orbit type with the recorded plan's. The decision in force is not
    the measure: the guidance cycle may keep a decision that a single plan does not show."""
    from ...core.config.params import load_config
    from ...core.flight.replanner import Replanner
    from ...core.planning.warmstart import make_warm_start
    from ...core.scp.problem import PHASE_STRUCTURES
    from ..conversions import fault_state_from_msg, plan_from_msg

    cfg = load_config(config_dir)
    rp = Replanner(cfg, warm_start=make_warm_start(warm_start))
    plans = {}
    for topic, _, _, data in iter_raw(path):
        if T.key(topic) == T.PLAN:  # in whatever namespace it was recorded
            m = deserialize_message(data, T.TOPICS[T.PLAN][1])
            if m.plan_id > 0 and m.status != STRETCHED:  # a stretched plan in force was not solved
                plans[m.plan_id] = m
    out, previous = [], None
    for pid, m in sorted(plans.items()):
        fs = fault_state_from_msg(m)
        usable = previous is not None and set(PHASE_STRUCTURES[fs.phase]) <= {ph.name for ph in previous.phases}
        p = rp.plan(fs, previous if usable else None)
        previous = plan_from_msg(m, cfg.mars.g0)
        out.append(
            {
                "plan_id": pid,
                "recorded": m.orbit_type,
                "replanned": p.orbit_type,
                "verified": p.verified,
                "iterations": p.iterations,
                "solve_time_s": p.solve_time,
                "same": m.orbit_type == p.orbit_type,
            }
        )
    return out


def republish(path, rate: float = 1.0, context=None) -> int:
    """Publish every recorded message on its topic, paced by its sim-time log_time / rate. A topic
    is published under the name it was recorded with (``/veh1/mav/state`` stays in ``/veh1``),
    with the QoS the graph offers on it; a topic not of the graph is skipped."""
    import rclpy

    node = rclpy.create_node("mav_replay", context=context)
    pubs: dict = {}
    n = 0
    t_first, w_first = None, time.perf_counter()
    try:
        for topic, _, log_ns, data in iter_raw(path):
            if topic not in pubs:
                which = T.key(topic)
                pubs[topic] = (
                    None if which is None else node.create_publisher(T.TOPICS[which][1], topic, T.TOPICS[which][2])
                )
            if pubs[topic] is None:
                continue
            if t_first is None:
                t_first = log_ns
            due = w_first + (log_ns - t_first) * 1e-9 / rate
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)  # pacing the stream (a tool, not a test)
            pubs[topic].publish(data)  # already serialized: published as it was recorded
            n += 1
    finally:
        node.destroy_node()
    return n
