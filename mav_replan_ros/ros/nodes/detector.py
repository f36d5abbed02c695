"""Fault-detector node: declares thrust drops from mav/imu and the expected thrust and mass
(core.flight.detection) and publishes every declaration on mav/fault (topics in the node's
namespace), the first and each re-declaration, stamped with the sample's time. Never reads the
injection topic. It subscribes to the states and the IMU best effort (``topics.subscription_qos``),
so an IMU driver's ``SensorDataQoS`` publisher matches as the simulator's reliable one does.

Each IMU sample is paired with the vehicle state of the same stamp, never with the newest state:
after a stall (the node stopped, then resumed) its backlog is worked off sample by sample, each
with its own state. Both streams come in stamp order (DDS delivers a publisher's samples in order,
best effort included: it drops, never reorders), so the pairing is a merge of two queues: a sample
whose state never came (a newer state came first) is dropped, and so is a state without its
sample. A message whose stamp does not move its stream forward is rejected, and a gap in the
states' sequence (the simulator numbers them) is counted as lost (``states_lost``). Counters of
everything kept, dropped and rejected (the core's too) are published on /diagnostics every
second of sim time (ros/sim_clock.py) and with each declaration, stamped with the node's sim time.

Every declaration is signed (:mod:`..provenance`): ``publisher`` is this node's fully qualified
name and ``auth`` the HMAC under the run's key (read from the file its ``key_file`` parameter
names, which the launcher sets), so that the replanner acts on this detector's declarations only.
Without a key the declarations go out unsigned, and no replanner of a launch acts on them.

The current declaration is published again every ``repeat_s`` of wall time (a steady timer) for the rest of the
flight (the same sequence and estimate, stamped with the newest sample's time, signed afresh), so
that a flood of other writers' events on mav/fault cannot push the genuine one out of a reader's
queue for good; the replanner acts on each declaration once and counts the repeats.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections import deque

import numpy as np

from ...core.config.params import load_config
from ...core.flight.detection import DetectorParams, FaultDetector, FaultEstimate
from .. import state_conversions as cv
from .. import topics as T
from ..lockstep_link import Reader, Sender
from ..managed import ManagedNode
from ..node_parameters import detector_params, parameter_reader
from ..provenance import sign
from ..runner import spin_node

QUEUE_DEPTH = 2000  # messages held per stream while its partner is late (the TELEMETRY_IN QoS depth)


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class DetectorNode(ManagedNode):
    """The detector, a managed node (:mod:`..managed`): samples are taken only while active."""

    which = "detector"

    def __init__(self, context=None, **overrides):
        defaults = load_config(
            overrides.get("config_dir") or None
        ).detector  # the settings' defaults: its detector.yaml
        super().__init__("mav_fault_detector", context, overrides, extra_params=detector_params(defaults))

    def setup(self) -> None:
        g = parameter_reader(self)
        self.cfg = load_config(g("config_dir") or None)
        if not self.key:
            self.get_logger().warning(
                "no run key (parameter key_file): fault events go out unsigned and no replanner of a launch will act "
                "on them"
            )
        self.det = FaultDetector(self.cfg, DetectorParams(**{k: g(k) for k in dataclasses.asdict(self.cfg.detector)}))
        self.states: deque = deque()  # (stamp ns, VehicleState) not yet paired, in stamp order
        self.imus: deque = deque()  # (stamp ns, Imu)
        self.last = {"state": -1, "imu": -1}  # newest stamp taken per stream [ns]
        self.counters = {
            "paired": 0,
            "imu_without_state": 0,
            "state_without_imu": 0,
            "imu_stamp_not_forward": 0,
            "state_stamp_not_forward": 0,
            "queue_overflow": 0,
        }
        self._reported = self._rejections()
        self.current: FaultEstimate | None = None  # the declaration in force, repeated
        self.counters["repeats"] = 0
        self._repeated_ns = -1  # the sample stamp of the last repeat [ns]
        self.counters["states_lost"] = (
            0  # gaps in the states' sequence (a signed simulator numbers them): lost in transport
        )
        self._state_seq = 0
        self.pub = self.create_publisher(T.TOPICS[T.FAULT][1], T.FAULT, T.TOPICS[T.FAULT][2])
        # best effort (qos.py): an IMU driver's SensorDataQoS publisher matches, and so does the simulator's reliable
        # one
        # on a lockstep graph (runtime/lockstep.py) reliable, and every sample processed is said on
        # mav/lockstep/detector
        self.pace = Sender(self, T.LOCKSTEP_DETECTOR) if bool(g("lockstep")) else None
        # the simulator's chunk ends: the word goes out once a chunk is processed, not after every
        # sample (a word after each was ~30 % of the node's CPU)
        self.chunks = (
            Reader(self, T.LOCKSTEP_SIMULATOR, "", lambda stamp: max(self.last["imu"], 0) * 1e-9, on_new=self._say)
            if self.pace
            else None
        )
        self._through_ns = -1  # the newest sample processed [ns]
        self._said_declaration = 0
        self._said_end = -math.inf  # the newest chunk end the word was sent at [s]
        qos = (lambda topic: T.TOPICS[topic][2]) if self.pace else T.subscription_qos
        self.create_subscription(T.TOPICS[T.STATE][1], T.STATE, self.on_state, qos(T.STATE))
        self.create_subscription(T.TOPICS[T.IMU][1], T.IMU, self.on_imu, qos(T.IMU))

    def start(self) -> None:
        self.timer(float(self.get_parameter("repeat_s").value), self.repeat, steady=True)

    def repeat(self) -> None:
        """The declaration in force again, stamped with the newest sample's time (once per sample: a
        repeat with an old stamp would be an exact replay to the replanner)."""
        if self.current is not None and self.last["imu"] > self._repeated_ns:
            self._repeated_ns = self.last["imu"]
            self.counters["repeats"] += 1
            self._send(self.current, cv.sim_time(self.last["imu"] * 1e-9))

    def on_state(self, msg) -> None:
        seq = int(msg.sequence)
        if self.active and seq > self._state_seq > 0:
            self.counters["states_lost"] += seq - self._state_seq - 1
        self._state_seq = max(self._state_seq, seq)
        self._queue("state", self.states, msg)

    def on_imu(self, msg) -> None:
        self._queue("imu", self.imus, msg)

    def _queue(self, stream: str, queue: deque, msg) -> None:
        if not self.active:
            return
        ns = stamp_ns(msg)
        if ns <= self.last[stream]:
            self.counters[f"{stream}_stamp_not_forward"] += 1
            return
        self.last[stream] = ns
        if len(queue) >= QUEUE_DEPTH:
            queue.popleft()
            self.counters["queue_overflow"] += 1
        queue.append((ns, msg))
        self._pair()

    def _pair(self) -> None:
        """Merge the two queues by stamp: equal stamps are processed, an unmatched head is dropped."""
        while self.states and self.imus:
            ks, ki = self.states[0][0], self.imus[0][0]
            if ki < ks:  # its state would have come before this newer one
                self.imus.popleft()
                self.counters["imu_without_state"] += 1
            elif ks < ki:
                self.states.popleft()
                self.counters["state_without_imu"] += 1
            else:
                self._process(self.imus.popleft()[1], self.states.popleft()[1])
                self._through_ns = ks
        self._say()

    def _say(self) -> None:
        """On a lockstep graph, the detector's word (runtime/lockstep.py): up to which sample it has
        processed and its newest declaration, once it has processed the last sample of the
        simulator's newest chunk or made a declaration (before the simulator's first word: each
        sample)."""
        if self.pace is None or self.chunks is None or self._through_ns < 0:
            return
        msg = self.chunks.msg
        end = -math.inf if msg is None else float(msg.through_s)  # the newest chunk's end the simulator said
        declaration = self.current.sequence if self.current is not None else 0
        through_s = self._through_ns * 1e-9
        # (samples past an end said already belong to a chunk whose end is not said yet)
        at_end = through_s >= end - 1e-6 and (msg is None or end > self._said_end)
        if at_end or declaration != self._said_declaration:
            self._said_declaration, self._said_end = declaration, max(self._said_end, end)
            self.pace.send(through_s, declaration=declaration)

    def _process(self, imu, st) -> None:
        self.counters["paired"] += 1
        a = imu.linear_acceleration
        est = self.det.update(
            cv.time_s(imu.header.stamp),
            np.array([a.x, a.y, a.z]),
            np.asarray(st.position_m, float),
            np.asarray(st.velocity_mps, float),
            float(st.mass_kg),
            st.phase,
        )
        if est is not None:
            self._publish(est, imu.header.stamp)

    def _publish(self, est: FaultEstimate, stamp) -> None:
        self.current = est
        self._repeated_ns = self.last["imu"]  # its sample's stamp: a repeat needs a newer one
        self._send(est, stamp)
        what = "thrust drop declared" if est.sequence == 1 else f"thrust estimate moved (declaration {est.sequence})"
        self.get_logger().info(
            f"stage {est.stage} {what} at {est.detection_time:.2f} s: onset {est.fault_time:.2f} s, eta {est.eta:.4f} "
            f"({self.counters['paired']} IMU samples processed)"
        )
        self.report()

    def _send(self, est: FaultEstimate, stamp) -> None:
        m = T.TOPICS[T.FAULT][1]()
        m.header.stamp = stamp
        m.detection_time_s, m.estimated_fault_time_s = est.detection_time, est.fault_time
        m.estimated_eta, m.confidence, m.samples = est.eta, est.confidence, est.samples
        m.stage, m.sequence = est.stage, est.sequence
        self.pub.publish(sign(m, self.key, self.get_fully_qualified_name()))

    def _rejections(self) -> int:
        """Messages and samples not used so far (paired samples the core skipped included)."""
        dropped = sum(v for k, v in self.counters.items() if k not in ("paired", "repeats"))
        return dropped + sum(v for k, v in self.det.counters.items() if k != "accepted")

    def report(self) -> None:
        """Counters on /diagnostics: WARN when anything was rejected or dropped since the last report."""
        rejected = self._rejections()
        level = 1 if rejected > self._reported else 0
        message = (
            f"{rejected - self._reported} inputs rejected or unpaired since the last report"
            if level
            else "inputs nominal"
        )
        self._reported = rejected
        vals: dict[str, object] = {
            **self.counters,
            **{f"sample_{k}": v for k, v in self.det.counters.items()},
            "declarations": len(self.det.declarations),
            "commands_refused": self.commands_refused,
        }
        if self.det.declared is not None:
            vals |= {"stage": self.det.declared.stage, "eta": f"{self.det.declared.eta:.4f}"}
        self._diagnostics(level, message, vals)
        if level:
            self.get_logger().warning(f"{message}: {vals}")


def main(args=None):
    return spin_node(DetectorNode, args)


if __name__ == "__main__":
    sys.exit(main())
