"""Sim time on the graph: the two clocks a node's timers run on, and its time jumps counted.

Every node runs with ``use_sim_time`` true (its params file, config/nodes/<node>.yaml): its ROS
clock is the newest ``/clock``, which the simulator publishes with every sample. Timers run on one
of two clocks, by what they are for:

- **sim time** (the node's ROS clock): the periodic /diagnostics (every ``DIAGNOSTICS_PERIOD_S`` of
  sim time) and the stamps of what a node reports. It stands still while the simulator holds its
  clock and runs ``real_time_factor`` times faster than the wall.
- **steady** (:func:`steady_clock`, monotonic wall time): whatever must go on whatever ``/clock``
  does. The simulator's pacing (it makes ``/clock``: a timer on its own clock would never fire),
  the replanner's guidance cycle and liveliness heartbeat (a frozen, stopped or forged ``/clock``
  must not stop the cycle), the detector's repeats.

Any process on the bus can publish ``/clock``. The flight logic never follows it (the replanner's
time is the navigation states', ``runtime/flight_clock.py``), so a forged one can at worst delay
a sim-time timer (a report) or move a report's stamp.

:class:`JumpCounter` registers an rclpy time-jump callback on the node's clock: ROS time going
back, or ahead by more than ``JUMP_AHEAD_S`` in one step, is counted (``time_jumps_back``,
``time_jumps_ahead`` on the node's /diagnostics). The activation of ROS time and the first
``/clock`` a node sees (it may join a flight late) are not jumps.
"""
from __future__ import annotations

from rclpy.clock import Clock, ClockChange, ClockType, JumpHandle, JumpThreshold
from rclpy.duration import Duration

DIAGNOSTICS_PERIOD_S = 1.0  # sim seconds between a node's periodic /diagnostics
JUMP_AHEAD_S = 10.0  # a /clock step further ahead than this [s of sim time] is a jump (a sample is 0.1 s)


def steady_clock() -> Clock:
    """A steady (monotonic) clock for the timers that must not follow /clock."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class JumpCounter:
    """Counts the jumps of ``clock`` (a node's ROS clock) through an rclpy jump callback."""

    def __init__(self, clock: Clock):
        self.clock = clock
        self.counters = {"time_jumps_back": 0, "time_jumps_ahead": 0}
        threshold = JumpThreshold(min_forward=Duration(seconds=JUMP_AHEAD_S), min_backward=Duration(nanoseconds=-1), on_clock_change=False)
        self._handle: JumpHandle | None = clock.create_jump_callback(threshold, post_callback=self._on_jump)  # kept: the callback lives with it

    def _on_jump(self, jump) -> None:
        if jump.clock_change != ClockChange.ROS_TIME_NO_CHANGE:
            return
        delta = jump.delta.nanoseconds
        if delta > 0 and self.clock.now().nanoseconds - delta == 0:
            return  # the first /clock: ROS time was unset (0) before it
        self.counters["time_jumps_back" if delta < 0 else "time_jumps_ahead"] += 1

    def close(self) -> None:
        if self._handle is not None:
            self._handle.unregister()
            self._handle = None
