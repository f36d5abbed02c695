"""The replanner node's input intake: /clock (watched only), the navigation states, the IMU
samples and the fault events, each checked at the boundary, counted and, when refused, reported.

Fault events are acted on only when they are this run's detector's (:mod:`.intake`): the tag
verifies under the run's key (file parameter ``key_file``), ``publisher`` is ``detector_name``
(relative: in the node's namespace) and the stamp is within ``freshness_s`` of the newest
authentic state's, no exact replay. Any other event is refused before its content is looked at,
counted (``fault_events_refused``, ``rejected_inputs``), reported at most once a second per kind;
without a key no fault event is acted on (fails closed, like the simulator for plans). The
detector repeats its current declaration: a repeat (the same declaration and detection time) is
counted in ``fault_repeats`` and not acted on again; an older declaration of the detector's is
refused. Navigation states are taken only when they are signed with the key and fresh the same
way; the rest are counted in ``nav_states_refused``.

Inputs are checked at the boundary and counted: a navigation state must be finite, within the
physical ranges of the detector's samples, with a stamp that moves forward; a fault estimate must
have eta in (0, 1] (below the solver's eta floor the cycle's replan is "no thrust"), finite times
that move forward and a stage of 1 or 2. /clock is watched only (:mod:`.nodes.replanner`, Time).

:class:`ReplannerInputs` is a base of :class:`~.nodes.replanner.ReplannerNode`: its callbacks
read and fill the node's state (the attributes declared below, set by the node's ``setup``).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.config.declarations import Config
from ..core.flight.detection import FaultEstimate, sample_problem
from ..runtime.flight_clock import ClockWatch, FlightClock
from ..runtime.replan_loop import NavState, ReplanLoop
from . import conversions as cv
from .commands import REPORT_PERIOD_S
from .intake import Intake, Throttle
from .lockstep_link import ReplannerPace

PHASES = cv.VEHICLE_PHASES  # VehicleState.phase: its PHASE_* constants


class ReplannerInputs:
    """The replanner's input callbacks and the checks they make; a base of the node class."""

    # the node's state the callbacks read and fill (ReplannerNode.setup sets them)
    cfg: Config
    counters: dict[str, int]
    loop: ReplanLoop
    flight: FlightClock
    clock_watch: ClockWatch
    fault_intake: Intake
    nav_intake: Intake
    _throttles: dict[str, Throttle]
    _acted: set[tuple[int, float]]
    _estimates: deque[FaultEstimate]
    _jump_reported: float
    _last_fault_t: float
    clock_s: float | None
    latest: NavState | None
    lockstep: bool
    _navs: deque[NavState]  # accepted states the IMU pairing has not passed (the states' callback appends)
    _imus: deque[tuple[float, np.ndarray]]  # IMU samples (t, specific force) waiting for their state
    _nav_at: NavState | None  # the newest state the pairing passed: at or before the oldest waiting sample
    imu_through_s: float  # the newest IMU sample handed to the cycle [s]
    pace: ReplannerPace | None  # on a lockstep graph: kicked at each state and estimate
    # the node's methods the callbacks call
    stale_limit: Callable[[], float]
    _diag: Callable[[int, str], None]
    _publish: Callable[[Any], None]  # an Outcome of the cycle, as messages (replanner_outputs.py)

    def on_clock(self, msg) -> None:
        t = cv.time_s(msg.clock)
        if why := self.clock_watch.take(t):
            self.counters["clock_jumps"] = self.clock_watch.jumps
            if time.perf_counter() - self._jump_reported >= REPORT_PERIOD_S:
                self._jump_reported = time.perf_counter()
                self._diag(1, f"implausible clock jump: {why} (the flight time follows the navigation states)")
        if self.clock_s is None or t > self.clock_s:
            self.clock_s = t

    def vehicle_now(self, stamp_s: float) -> float:
        """The flight time a signed message is judged against: the newest authentic state's stamp
        (the vehicle's time, not the bus's); before the first, the message's own."""
        return self.latest.t if self.latest is not None else stamp_s

    def on_state(self, msg) -> None:
        t = cv.time_s(msg.header.stamp)
        if (refused := self.nav_intake.take(msg, t, self.vehicle_now(t))) is not None:
            self.counters["nav_states_refused"] += 1
            self._refusal(
                f"nav {refused[0]}",
                f"navigation state refused ({msg.publisher or 'an unnamed publisher'}): {refused[1]}",
            )
            return
        r, v = np.asarray(msg.position_m, float), np.asarray(msg.velocity_mps, float)
        problem = sample_problem(self.cfg, t, np.zeros(3), r, v, float(msg.mass_kg))
        if problem is None and msg.phase not in PHASES:
            problem = f"unknown phase {msg.phase!r}"
        if problem is None and self.latest is not None and not t > self.latest.t:
            problem = "stamp not forward"
        if problem is None and (ref := self._time_reference()) is not None and t > ref + self.stale_limit():
            problem = f"stamped {t - ref:.2f} s ahead of the clock"  # it would hold off every true state
        if problem is not None:
            self._reject(f"navigation state rejected: {problem}")
            return
        self.flight.take(t)
        self.latest = NavState(t, r, v, float(msg.mass_kg), msg.phase)
        self._navs.append(self.latest)
        if self.pace is not None and self.pace.may_be_chunk_end(t):
            self.pace.kick()

    def _time_reference(self) -> float | None:
        """What a state's stamp may lead by at most the staleness limit: /clock; on a lockstep graph
        the newer of /clock and the newest accepted state, as the simulator publishes /clock at a
        chunk's end, after the chunk's states (they lead it by up to a chunk, 10 s in the coast;
        measured against /clock alone, a sim rate that dropped under a flood refused every true
        state of a coast chunk, and the flight stalled on the lockstep timeouts)."""
        if self.clock_s is None or not self.lockstep or self.latest is None:
            return self.clock_s
        return max(self.clock_s, self.latest.t)

    def on_imu(self, msg) -> None:
        """An IMU sample: to the cycle's vehicle estimate with its navigation state (:meth:`pair_imu`)."""
        t = cv.time_s(msg.header.stamp)
        a = msg.linear_acceleration
        f = np.array([a.x, a.y, a.z], float)
        if t > (self._imus[-1][0] if self._imus else self.imu_through_s):
            self._imus.append((t, f))  # (not finite: passed over, but it still marks its stamp handled)
        self.pair_imu()

    def pair_imu(self) -> None:
        """Hand the waiting IMU samples to the cycle in stamp order, each with the navigation state
        of its stamp, so the estimate is the same whatever order the two streams came in. A sample
        waits until a state at or after its stamp has come; where its own never comes (a newest-only
        subscription skips states), it goes with the newest before it, within 1 s, or not at all.
        Runs on the cycle's group (the IMU callback, the tick)."""
        handed = False
        while self._imus:
            t, f = self._imus[0]
            while self._navs and self._navs[0].t <= t + 1e-6:
                self._nav_at = self._navs.popleft()
            nav = self._nav_at
            if not (nav is not None and abs(nav.t - t) <= 1e-6) and not self._navs:
                break  # its own state may still come
            self._imus.popleft()
            self.imu_through_s, handed = t, True
            if nav is not None and t - nav.t <= 1.0 and np.all(np.isfinite(f)):
                self.loop.cycle.on_imu(t, f, nav.r, nav.v, nav.m, nav.phase)
        if handed and self.pace is not None and self.pace.may_be_chunk_end(self.imu_through_s):
            self.pace.kick()

    def _refusal(self, kind: str, why: str) -> None:
        """A refused input: counted (``rejected_inputs``); reported at most once a second per kind."""
        self.counters["rejected_inputs"] += 1
        n = self._throttles.setdefault(kind, Throttle(1.0)).due(time.perf_counter())
        if n:
            self._diag(1, why + (f" ({n} refused since the last report)" if n > 1 else ""))

    def on_fault(self, msg) -> None:
        eta, t_fail, t_det = float(msg.estimated_eta), float(msg.estimated_fault_time_s), float(msg.detection_time_s)
        stamp = cv.time_s(msg.header.stamp)
        kind, why = self.fault_intake.take(msg, stamp, self.vehicle_now(stamp)) or ("", None)
        if why is None and (int(msg.sequence), t_det) in self._acted:
            self.counters["fault_repeats"] += 1  # the detector's repeat of a declaration acted on
            return
        if (
            why is None and np.isfinite(t_det) and not t_det > self._last_fault_t
        ):  # an older declaration of the detector's
            kind, why = (
                "older",
                (
                    f"declared at {t_det:g} s, not after the last one acted on ({self._last_fault_t:g} s): "
                    "a replayed event"
                ),
            )
        if why is not None:
            self.counters["fault_events_refused"] += 1
            self._refusal(
                f"fault {kind}", f"fault event refused ({msg.publisher or 'an unnamed publisher'}, eta {eta!r}): {why}"
            )
            return
        if not (
            np.isfinite(eta)
            and 0.0 < eta <= 1.0
            and np.isfinite(t_fail)
            and t_fail >= 0.0
            and np.isfinite(t_det)
            and msg.stage in (1, 2)
        ):
            self._reject(
                f"fault event rejected: eta {eta!r}, onset {t_fail!r} s, detection {t_det!r} s, stage {msg.stage}"
            )
            return
        self._last_fault_t = t_det
        self._acted.add((int(msg.sequence), t_det))
        self.counters["fault_events"] += 1
        self._estimates.append(
            FaultEstimate(
                t_det, t_fail, eta, float(msg.confidence), int(msg.samples), int(msg.stage), int(msg.sequence)
            )
        )
        if self.pace is not None:
            self.pace.kick()

    def declaration_pending(self, declaration: int) -> bool:
        """The detector's declaration ``declaration`` (its sequence) has not yet reached the cycle."""
        return bool(self._estimates) or declaration > max((seq for seq, _ in self._acted), default=0)

    def _take_estimates(self) -> None:
        """Hand the fault estimates accepted since the last tick to the cycle (on its tick)."""
        while self._estimates:
            est = self._estimates.popleft()
            busy = self.loop.busy
            stretched = self.loop.on_estimate(est)
            self._diag(
                1 if busy else 0,
                f"stage {est.stage} fault estimate eta {est.eta:.4f} (declaration {est.sequence})"
                + (": the solve in progress is superseded" if busy else "")
                + "; replanning",
            )
            if stretched is not None:
                self._publish(stretched)

    def _reject(self, why: str) -> None:
        self.counters["rejected_inputs"] += 1
        self._diag(1, why)
