"""The lockstep clock on the graph (:mod:`...runtime.lockstep`): each node's signed word on its
``mav/lockstep/...`` topic, and what the replanner and the simulator make of the other's.

Every message is signed with the run's key and taken only when authentic, fresh and from the
sender expected (:mod:`.intake`), so an outsider can neither hold the clock nor release it."""

from __future__ import annotations

import math
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ..runtime.lockstep import Pace, chunk_end, flight_limit, replanner_pace, samples_to_fly
from . import state_conversions as cv
from . import topics as T
from .intake import Intake
from .provenance import Signer


class Sender:
    """A node's lockstep word: published when it changed."""

    def __init__(self, node, topic: str):
        self.cls = T.TOPICS[topic][1]
        self.pub = node.create_publisher(self.cls, topic, T.TOPICS[topic][2])
        self.sign = Signer(node.key, node.get_fully_qualified_name())
        self.last: tuple | None = None

    def send(self, through_s: float, hold_s: float = math.inf, plan_id: int = 0, declaration: int = 0) -> None:
        word = (through_s, hold_s, plan_id, declaration)
        if word == self.last:
            return
        self.last = word
        m = self.cls()
        m.header.stamp = cv.sim_time(max(through_s, 0.0))
        m.through_s, m.hold_s, m.plan_id, m.declaration = (
            float(through_s),
            float(hold_s),
            int(plan_id),
            int(declaration),
        )
        self.pub.publish(self.sign(m))


class Reader:
    """The newest authentic lockstep word of ``sender`` (a fully qualified name; empty: any holder
    of the key) on ``topic``; ``now()`` is the reader's flight time; ``on_new()``, if given, is
    called after each word taken (the reader acts on it at once instead of polling)."""

    def __init__(self, node, topic: str, sender: str, now, callback_group=None, on_new=None):
        self.intake = Intake(node.key, (sender,) if sender else (), role="the lockstep peer")
        self.now, self.msg, self.on_new = now, None, on_new
        node.create_subscription(
            T.TOPICS[topic][1], topic, self._take, T.TOPICS[topic][2], callback_group=callback_group
        )

    def _take(self, msg) -> None:
        stamp = cv.time_s(msg.header.stamp)
        if self.intake.take(msg, stamp, self.now(stamp)) is None:
            self.msg = msg
            if self.on_new is not None:
                self.on_new()


class ReplannerPace:
    """The replanner's side: after each tick of the cycle, its pace from its newest state, the
    detector's word and the replan loop (:func:`...runtime.lockstep.replanner_pace`)."""

    def __init__(self, node):
        self.node = node
        # a tick of the cycle at each input the pace waits for (the peers' words, the states and
        # fault estimates: :meth:`kick`), not only at the cycle's timer
        self.guard = None
        self.detector = Reader(node, T.LOCKSTEP_DETECTOR, node.detector_name, node.vehicle_now, on_new=self.kick)
        self.simulator = Reader(node, T.LOCKSTEP_SIMULATOR, "", node.vehicle_now, on_new=self.kick)
        self.sender = Sender(node, T.LOCKSTEP_REPLANNER)
        self.last: Pace | None = None

    def kick(self) -> None:
        """An input came in: a tick of the cycle now. On one thread (an EventsExecutor, which has no
        guard conditions) the input's callback is the cycle's turn; on a multi-threaded executor
        the tick is the guard condition's, on the cycle's group."""
        executor = self.node.executor
        if executor is None or isinstance(executor, _rclpy.EventsExecutor):
            self._on_kick()
            return
        if self.guard is None:
            self.guard = self.node.create_guard_condition(self._on_kick, callback_group=self.node.group)
        self.guard.trigger()

    def may_be_chunk_end(self, t: float) -> bool:
        """Whether a state at ``t`` may end the simulator's newest chunk (at or after the end it
        said last): only such a state can let a replan start or the pace move."""
        sim = self.simulator.msg
        return sim is None or t >= float(sim.through_s) - 1e-6

    def _on_kick(self) -> None:
        if self.node.active:
            self.node.tick()

    def ready(self) -> bool:
        """Whether a replan may start now: the newest state is the last sample of the simulator's
        newest chunk (not one before it: the chunk is all in, nor one after an older chunk's end),
        the detector has processed it, its IMU samples are in the vehicle estimate and every
        declaration reached the cycle; so a replan starts from the same state and estimate whatever
        the order the messages came in."""
        det = self.detector.msg
        if det is None or not self._at_chunk_end():
            return False
        end = float(self.simulator.msg.through_s) - 1e-6
        return (
            float(det.through_s) >= end
            and self.node.imu_through_s >= end
            and not self.node.declaration_pending(int(det.declaration))
        )

    def _at_chunk_end(self) -> bool:
        """Whether the newest state is the last sample of the simulator's newest chunk."""
        latest, sim = self.node.latest, self.simulator.msg
        return latest is not None and sim is not None and abs(latest.t - float(sim.through_s)) <= 1e-6

    def after_tick(self) -> None:
        """The pace after a tick of the cycle; none while the newest state is not the last sample of
        the simulator's newest chunk (the simulator's word on it is not in yet): the cycle could not
        start a replan due at that state, and a pace now would let the simulator fly past it."""
        node, det = self.node, self.detector.msg
        if det is None or not self._at_chunk_end():
            return
        pending = node.declaration_pending(int(det.declaration))
        loop = node.loop
        self.last = replanner_pace(
            min(node.latest.t, node.imu_through_s),  # taken: the state and its IMU sample (ready())
            float(det.through_s),
            pending,
            loop.solving,
            loop.answer_due_s,
            loop.cycle.next_due,
            loop.cycle.holding,
            node.plan_id,
            self.last,
        )
        self.sender.send(self.last.through_s, self.last.hold_s, self.last.plan_id)


class SimulatorGate:
    """The simulator's side: how many samples it may fly now (:func:`...runtime.lockstep.flight_limit`);
    after ``timeout_s`` of wall time without leave it flies one chunk anyway, counted in ``timeouts``
    (a lost peer must not hang the flight). ``on_word()`` runs on each replanner word taken: the
    simulator flies on at once (a word is what it waits for), not at its next timer tick."""

    def __init__(self, node, step_s: float, coast_step_s: float, timeout_s: float, on_word=None):
        self.replanner = Reader(node, T.LOCKSTEP_REPLANNER, "", lambda stamp: node.sim.t, on_new=on_word)
        self.sender = Sender(node, T.LOCKSTEP_SIMULATOR)
        self.step_s, self.coast_step_s, self.timeout_s = float(step_s), float(coast_step_s), float(timeout_s)
        self.waiting_since: float | None = None
        self.timeouts = 0

    def flew(self, t: float) -> None:
        """A chunk (or the first sample) was flown and published: it ends at ``t``."""
        self.sender.send(t)

    def samples(self, t: float, plan_seen: int, dt: float, phase: str = "", coast_end_s: float | None = None) -> int:
        """Samples of ``dt`` to fly from ``t`` now, in ``phase`` (in the coast, planned to end at
        ``coast_end_s``), in a chunk to :func:`...runtime.lockstep.chunk_end`."""
        m = self.replanner.msg
        pace = None if m is None else Pace(float(m.through_s), float(m.hold_s), int(m.plan_id))
        end = chunk_end(phase, t, coast_end_s, self.step_s, self.coast_step_s)
        n = samples_to_fly(t, flight_limit(t, pace, plan_seen), end, dt)
        if n:
            self.waiting_since = None
            return n
        now = time.monotonic()
        if self.waiting_since is None:
            self.waiting_since = now
        if now - self.waiting_since < self.timeout_s:
            return 0
        self.waiting_since, self.timeouts = None, self.timeouts + 1
        return samples_to_fly(t, math.inf, chunk_end("", t, None, self.step_s, self.coast_step_s), dt)
