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

It also guards the node's time source. rclpy's own ``/clock`` callback raises on a stamp before
zero (``rclpy.time.Time`` refuses negative times), and the exception would end the node's spin:
any process on the bus could stop every node with one forged ``/clock``. The guard replaces that
subscription (rclpy's private ``Node._time_source``, its ``_clock_sub``) with one that passes
every other ``/clock`` on to rclpy and counts such a stamp (``time_clock_negative``) instead.
"""

from __future__ import annotations

from rclpy.clock import Clock, ClockChange, ClockType, JumpHandle, JumpThreshold
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

DIAGNOSTICS_PERIOD_S = 1.0  # sim seconds between a node's periodic /diagnostics
JUMP_AHEAD_S = 10.0  # a /clock step further ahead than this [s of sim time] is a jump (a sample is 0.1 s)


def steady_clock() -> Clock:
    """A steady (monotonic) clock for the timers that must not follow /clock."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class JumpCounter:
    """Counts the jumps of ``node``'s ROS clock through an rclpy jump callback, and guards its time
    source against a /clock before zero (counted)."""

    def __init__(self, node):
        self.clock = clock = node.get_clock()
        self.counters = {"time_jumps_back": 0, "time_jumps_ahead": 0, "time_clock_negative": 0}
        self._guard(node)
        threshold = JumpThreshold(
            min_forward=Duration(seconds=JUMP_AHEAD_S), min_backward=Duration(nanoseconds=-1), on_clock_change=False
        )
        self._handle: JumpHandle | None = clock.create_jump_callback(
            threshold, post_callback=self._on_jump
        )  # kept: the callback lives with it

    def _on_jump(self, jump) -> None:
        if jump.clock_change != ClockChange.ROS_TIME_NO_CHANGE:
            return
        delta = jump.delta.nanoseconds
        if delta > 0 and self.clock.now().nanoseconds - delta == 0:
            return  # the first /clock: ROS time was unset (0) before it
        self.counters["time_jumps_back" if delta < 0 else "time_jumps_ahead"] += 1

    def _guard(self, node) -> None:
        source = getattr(node, "_time_source", None)
        if source is None or getattr(source, "_clock_sub", None) is None:
            return  # use_sim_time false: no /clock subscription

        def take(msg) -> None:
            if msg.clock.sec < 0:
                self.counters["time_clock_negative"] += 1
                return
            source.clock_callback(msg)

        node.destroy_subscription(source._clock_sub)
        source._clock_sub = node.create_subscription(
            ClockMsg, "/clock", take, QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        )

    def close(self) -> None:
        if self._handle is not None:
            self._handle.unregister()
            self._handle = None
