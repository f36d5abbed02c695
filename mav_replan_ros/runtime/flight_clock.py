"""The replanner's flight time, from the navigation states it accepted, not from ``/clock``.

Any process on the bus can publish ``/clock``; the vehicle's own time is the stamp of its
navigation state. :class:`FlightClock` keeps the newest accepted stamp and the compute-clock time
it came, and the measured sim rate (sim seconds per compute second, over windows of at least
``RATE_WINDOW_S``: samples come in bursts). From these:

- ``age()``: how old the newest state is now [s of sim time], its time since arrival at the sim
  rate: what the staleness rule judges (the jitter of delivery through the executors is wall time);
- ``now()``: the flight time now, the newest stamp plus its age: the time a solve's answer is
  given to the cycle and a plan is stamped with.

On a lockstep graph (``extrapolate=False``) the simulator waits for the replanner, so the newest
state is the vehicle's time: ``age()`` is 0 and ``now()`` the newest stamp.

:class:`ClockWatch` only watches ``/clock``: a message that goes back, is negative, or runs further
ahead of the one before than the sim rate allows is an implausible jump, counted. Nothing of the
flight logic follows it.
"""

from __future__ import annotations

import time
from collections.abc import Callable

RATE_WINDOW_S = 0.5  # compute seconds a sim-rate measurement spans at least


class FlightClock:
    """The flight time from accepted state stamps; ``wall`` is the compute clock."""

    def __init__(self, wall: Callable[[], float] = time.perf_counter, extrapolate: bool = True):
        self.wall, self.extrapolate = wall, extrapolate
        self.t: float | None = None  # the newest accepted stamp [s]
        self.at = 0.0  # the compute-clock time it came
        self.rate: float | None = None  # measured sim seconds per compute second
        self._ref: tuple[float, float] | None = None  # (wall, sim) of the rate window's start

    def take(self, t: float) -> None:
        """A navigation state of stamp ``t`` was accepted."""
        now = self.wall()
        self.t, self.at = t, now
        if self._ref is None:
            self._ref = (now, t)
        elif now - self._ref[0] >= RATE_WINDOW_S:
            rate = (t - self._ref[1]) / (now - self._ref[0])
            if rate > 0.0:
                self.rate = rate if self.rate is None else 0.5 * (self.rate + rate)
            self._ref = (now, t)

    def age(self) -> float:
        """Sim seconds since the newest accepted state came (inf before the first)."""
        if self.t is None:
            return float("inf")
        if not self.extrapolate:
            return 0.0
        return (self.wall() - self.at) * max(self.rate or 1.0, 1.0)

    def now(self) -> float:
        """The flight time now [s]: the newest stamp and its age (0 before the first state)."""
        return 0.0 if self.t is None else self.t + self.age()


class ClockWatch:
    """Counts implausible ``/clock`` jumps: back, below zero, or ahead of the previous message by
    more than ``slack_s()`` plus twice the sim rate's worth of the compute time between them."""

    def __init__(
        self, rate: Callable[[], float], slack_s: Callable[[], float], wall: Callable[[], float] = time.perf_counter
    ):
        self.rate, self.slack_s, self.wall = rate, slack_s, wall
        self.last: tuple[float, float] | None = None  # (wall, clock) of the previous message
        self.jumps = 0

    def take(self, t: float) -> str | None:
        """A /clock of ``t`` [s]: why it is an implausible jump (counted), or None."""
        now = self.wall()
        prev, self.last = self.last, (now, t)
        why = None
        if t < 0.0:
            why = f"/clock at {t:.3f} s, before zero"
        elif prev is not None and t < prev[1]:
            why = f"/clock went back {prev[1] - t:.3f} s"
        elif prev is not None and t - prev[1] > self.slack_s() + 2.0 * max(self.rate(), 1.0) * (now - prev[0]):
            why = f"/clock jumped {t - prev[1]:.3f} s ahead in {now - prev[0]:.3f} s of wall time"
        self.jumps += why is not None
        return why
