"""How far ahead of the flight time the replanner takes a navigation state
(``ReplannerInputs.on_state``): in real time up to the staleness limit past /clock; on a lockstep
graph, whose simulator publishes /clock at a chunk's end, after the chunk's states, up to the limit
past the newer of /clock and the newest state taken. So a coast chunk's states, up to 10 s ahead
of its /clock, are taken whatever the measured sim rate, and one far ahead of them is refused."""

from __future__ import annotations

from collections import deque
from types import SimpleNamespace

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from mav_replan_ros.ros import conversions as cv
from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.replanner_inputs import ReplannerInputs

STALE_S = 2.0  # the staleness limit: 2 s x a measured sim rate of 1 (a flood slowed the flight)
CLOCK_S = 100.0


class _Inputs(ReplannerInputs):
    """The node's state intake, as ``ReplannerNode.setup`` makes it, without a node; every state
    authentic (the intake's own checks are ``test_plan_provenance.py``'s)."""

    def __init__(self, cfg, lockstep: bool):
        self.cfg, self.lockstep, self.pace = cfg, lockstep, None
        self.nav_intake = SimpleNamespace(take=lambda msg, t, now: None)  # type: ignore[assignment]
        self.clock_s, self.latest, self._navs = CLOCK_S, None, deque()
        self.flight = SimpleNamespace(take=lambda t: None)  # type: ignore[assignment]
        self.stale_limit = lambda: STALE_S
        self.rejected: list[str] = []

    def _reject(self, why: str) -> None:
        self.rejected.append(why)


def _state(cfg, t: float):
    m = T.TOPICS[T.NAV_STATE][1]()
    m.header.stamp = cv.sim_time(t)
    m.position_m = [cfg.mars.radius + 150e3, 0.0, 0.0]
    m.velocity_mps = [0.0, 3400.0, 0.0]
    m.mass_kg, m.phase = 200.0, "coast"
    return m


def _taken(cfg, lockstep: bool, stamps) -> tuple[list[float], list[str]]:
    inp = _Inputs(cfg, lockstep)
    for t in stamps:
        inp.on_state(_state(cfg, t))
    return [n.t for n in inp._navs], inp.rejected


CHUNK = [CLOCK_S + 0.1 * k for k in range(1, 101)]  # a 10 s coast chunk, its /clock not yet in


def test_on_a_lockstep_graph_a_chunks_states_ahead_of_its_clock_are_taken(cfg):
    taken, rejected = _taken(cfg, True, CHUNK)
    assert taken == CHUNK and not rejected


def test_on_a_lockstep_graph_a_state_far_ahead_of_the_newest_is_refused(cfg):
    taken, rejected = _taken(cfg, True, [*CHUNK, CHUNK[-1] + STALE_S + 0.5])
    assert taken == CHUNK and rejected == ["navigation state rejected: stamped 2.50 s ahead of the clock"]


def test_in_real_time_a_state_past_the_clock_by_more_than_the_limit_is_refused(cfg):
    taken, rejected = _taken(cfg, False, CHUNK[:25])
    assert taken == CHUNK[:20] and len(rejected) == 5
    assert rejected[0] == "navigation state rejected: stamped 2.10 s ahead of the clock"
