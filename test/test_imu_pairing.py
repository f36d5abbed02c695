"""The replanner's IMU pairing (:meth:`~mav_replan_ros.ros.replanner_inputs.ReplannerInputs.pair_imu`):
each IMU sample reaches the vehicle estimate with the navigation state of its own stamp, in stamp
order, whatever order the two streams arrive in; so a lockstep flight's estimate repeats. And the
tick the pairing's lockstep kick asks for from inside a tick runs after it."""

from __future__ import annotations

import itertools
import math
import random
from collections import deque
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")

from sensor_msgs.msg import Imu

from mav_replan_ros.ros import conversions as cv
from mav_replan_ros.ros.replanner_inputs import ReplannerInputs
from mav_replan_ros.runtime.replan_loop import NavState

DT = 0.01  # the simulator's sample period [s]


class _Estimate:
    """The cycle's IMU input, recorded: (t, the sample's x, the state's mass)."""

    def __init__(self):
        self.got: list[tuple[float, float, float]] = []

    def on_imu(self, t, f, r, v, m, phase) -> None:
        self.got.append((round(t, 6), float(f[0]), m))


class _Inputs(ReplannerInputs):
    """The node's pairing state, as ``ReplannerNode.setup`` makes it, without a node."""

    def __init__(self):
        self._navs, self._imus, self._nav_at = deque(maxlen=100), deque(maxlen=100), None
        self.imu_through_s, self.pace = -math.inf, None
        self.loop = SimpleNamespace(cycle=_Estimate())  # type: ignore[assignment]


def _nav(k: int) -> NavState:
    return NavState(k * DT, np.zeros(3), np.zeros(3), 100.0 + k, "orbit")


def _imu(k: int, x: float | None = None) -> Imu:
    m = Imu()
    m.header.stamp = cv.sim_time(k * DT)
    m.linear_acceleration.x = float(k) if x is None else x
    return m


def _fly(order: list[tuple[str, int]], skip_navs: frozenset[int] = frozenset()) -> list[tuple[float, float, float]]:
    """The estimate's input after ``order`` (("nav" | "imu", sample)), with a tick after each."""
    inp = _Inputs()
    for kind, k in order:
        if kind == "imu":
            inp.on_imu(_imu(k))
        elif k not in skip_navs:
            inp._navs.append(_nav(k))
        inp.pair_imu()
    return inp.loop.cycle.got


def test_each_sample_goes_with_its_own_state_whatever_the_arrival_order():
    n = 12
    states_first = [("nav", k) for k in range(n)] + [("imu", k) for k in range(n)]
    imus_first = [("imu", k) for k in range(n)] + [("nav", k) for k in range(n)]
    mixed = list(itertools.chain.from_iterable((("imu", k), ("nav", k)) for k in range(n)))
    rng = random.Random(3)
    shuffled = []  # each stream in order, the two interleaved at random
    navs, imus = deque(range(n)), deque(range(n))
    while navs or imus:
        pick = "nav" if imus and navs and rng.random() < 0.5 or not imus else "imu"
        shuffled.append((pick, (navs if pick == "nav" else imus).popleft()))
    want = [(round(k * DT, 6), float(k), 100.0 + k) for k in range(n)]
    for order in (states_first, imus_first, mixed, shuffled):
        assert _fly(order) == want, order


def test_a_sample_waits_for_its_state():
    inp = _Inputs()
    inp._navs.extend([_nav(0), _nav(1)])
    for k in range(3):
        inp.on_imu(_imu(k))
    assert [g[0] for g in inp.loop.cycle.got] == [0.0, 0.01] and inp.imu_through_s == pytest.approx(0.01)
    inp._navs.append(_nav(2))
    inp.pair_imu()
    assert inp.loop.cycle.got[-1] == (0.02, 2.0, 102.0) and inp.imu_through_s == pytest.approx(0.02)


def test_a_sample_whose_state_never_came_goes_with_the_newest_before_it():
    order = [("nav", k) for k in range(5)] + [("imu", k) for k in range(5)]
    assert [g[2] for g in _fly(order, skip_navs=frozenset({2, 3}))] == [100.0, 101.0, 101.0, 101.0, 104.0]


def test_a_sample_not_finite_or_not_forward_is_passed_over():
    inp = _Inputs()
    inp._navs.extend([_nav(0), _nav(1), _nav(2)])
    inp.on_imu(_imu(0))
    inp.on_imu(_imu(1, x=math.nan))
    inp.on_imu(_imu(0))  # a stamp not forward
    inp.on_imu(_imu(2))
    assert inp.loop.cycle.got == [(0.0, 0.0, 100.0), (0.02, 2.0, 102.0)]
    assert inp.imu_through_s == pytest.approx(0.02)  # the lockstep pace waits on this: the NaN sample did not hold it


def test_a_tick_asked_for_while_one_runs_runs_after_it_not_inside_it():
    """On one thread the pace's kick calls the tick; a sample the tick's pairing hands over kicks it
    again from inside the tick: that tick runs once the first has ended."""
    from mav_replan_ros.ros.nodes.replanner import TICK_S, ReplannerNode

    depth, seen = [0], []
    node = SimpleNamespace(
        _ticking=False,
        _tick_again=False,
        pace=None,
        _tick_s=TICK_S,
        loop=SimpleNamespace(solving=False),
        action=SimpleNamespace(goal_pending=False),
    )

    def step():
        depth[0] += 1
        seen.append(depth[0])
        if len(seen) == 1:
            ReplannerNode.tick(node)  # the kick from inside the step
        depth[0] -= 1

    node._step = step
    ReplannerNode.tick(node)
    assert seen == [1, 1] and not node._ticking
