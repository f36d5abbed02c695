"""Recorder node: every topic of the graph to bags/<run>.mcap (ros2msg schemas, CDR messages).

Each channel is the topic's fully qualified name in the recorder's namespace (``/veh1/mav/state``
under ``/veh1``; the namespace is also in the ``run`` metadata) and carries rosbag2's
``offered_qos_profiles`` (the profile the graph's publisher offers, :func:`..qos.rosbag2_profiles`),
so a rosbag2 player restores the latched plan and decision. Telemetry is subscribed best effort
(``topics.subscription_qos``).

Messages are taken serialized (raw subscriptions) and written as they are. log_time is the sim
time of the latest /clock (ns, :func:`clock_ns`), publish_time the wall time of receipt. A /clock
stamped before zero (MCAP's log_time is unsigned) leaves the log time where it was, and one that
goes back is taken (after an outsider's jump ahead, the true clock is again the log time): both
are recorded as they came and counted (``clock_negative``, ``clock_backwards``). The counters and
the messages recorded go on /diagnostics every second of sim time (ros/sim_clock.py), at WARN when
an anomaly came since the last report. Every ``flush_period_s``
of sim time (0.5 s) the chunk in progress is closed and flushed to the OS, so a SIGKILL loses at
most that much of the recording (plus what was in flight); the cost is a lower compression ratio
(see the closing notes for the measured size). The run's parameters go into the file as metadata.

With ``foxglove_port`` >= 0 (``mav-replan launch --foxglove [PORT]``; 0: any free port) it also
serves every message it records, live, on a Foxglove WebSocket server on localhost
(``ros/foxglove_live.py``, the optional foxglove-sdk), with the same schemas and sim-time stamps.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message

from .. import topics as T
from ..bag.msgdefs import full_text
from ..managed import ManagedNode
from ..node_parameters import parameter_reader
from ..qos import rosbag2_profiles
from ..runner import spin_node


def clock_ns(stamp) -> int:
    """A /clock stamp in ns (int32 seconds: negative for a stamp before zero)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class RecorderNode(ManagedNode):
    """The recorder, a managed node (:mod:`..managed`): configure opens the MCAP and subscribes to
    every topic (each managed node's ``transition_event`` included) and records from then on (a
    latched message delivered before activation, e.g. the scene's nominal path, is kept); cleanup
    completes the file."""

    which = "recorder"

    def __init__(self, context=None, **overrides):
        super().__init__("mav_recorder", context, overrides)

    def setup(self) -> None:
        g = parameter_reader(self)
        self.path = Path(g("output"))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # (an unbuffered file was measured to receive nothing from mcap's writer: buffered + flush)
        self.fh = open(self.path, "wb")  # noqa: SIM115 - owned by the node, closed in close()
        self.writer = Writer(self.fh, chunk_size=int(g("chunk_size")), compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="mav_replan_ros recorder")
        meta = json.loads(g("metadata_json") or "{}") | {"namespace": self.get_namespace()}
        self.writer.add_metadata("run", {str(k): str(v) for k, v in meta.items()})
        self.sim_ns = 0
        self.count = 0
        self.counters = {"clock_negative": 0, "clock_backwards": 0}
        self._reported = 0
        self.flush_ns = int(float(g("flush_period_s")) * 1e9)
        self.flushed_ns = 0
        self.channels = {}
        self.recorded: dict[str, str] = {}  # topic -> the fully qualified name it is recorded under
        self.live = None
        if int(g("foxglove_port")) >= 0:
            from ..foxglove_live import LiveServer

            self.live = LiveServer(int(g("foxglove_port")))
            self.get_logger().info(f"foxglove: live view on {self.live.url} (layout config/foxglove/mav_replan.json)")
        schemas: dict[str, int] = {}
        for topic, (tname, cls, qos) in T.TOPICS.items():
            if tname not in schemas:
                schemas[tname] = self.writer.register_schema(
                    name=tname, encoding="ros2msg", data=full_text(tname).encode()
                )
            name = self.recorded[topic] = self.resolve_topic_name(topic)  # in this node's namespace, remaps applied
            self.channels[topic] = self.writer.register_channel(
                topic=name,
                message_encoding="cdr",
                schema_id=schemas[tname],
                metadata={"offered_qos_profiles": rosbag2_profiles([qos])},
            )
            if self.live is not None:
                self.live.add_topic(
                    name, tname, full_text(tname), latched=qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                )
            self.create_subscription(
                cls, topic, functools.partial(self.on_message, topic), T.subscription_qos(topic), raw=True
            )
        self.finished = False

    def on_message(self, topic: str, data: bytes) -> None:
        if self.finished:
            return
        if topic == T.CLOCK:
            self._take_clock(clock_ns(deserialize_message(data, T.TOPICS[T.CLOCK][1]).clock))
        self.writer.add_message(
            channel_id=self.channels[topic],
            log_time=self.sim_ns,
            data=data,
            publish_time=time.time_ns(),
            sequence=self.count,
        )
        if self.live is not None:
            self.live.log(self.recorded[topic], data, self.sim_ns)
        self.count += 1
        if abs(self.sim_ns - self.flushed_ns) >= self.flush_ns:  # (abs: a clock that went back)
            # close the chunk in progress and push it to the OS: a SIGKILL loses at most this much
            self.writer.flush()
            self.flushed_ns = self.sim_ns

    def _take_clock(self, ns: int) -> None:
        """The log time from a /clock of ``ns``: kept where it was for a negative one, else taken."""
        if ns < 0:
            self.counters["clock_negative"] += 1
            return
        if ns < self.sim_ns:
            self.counters["clock_backwards"] += 1
        self.sim_ns = ns

    def report(self) -> None:
        """The counters on /diagnostics: WARN when a clock anomaly came since the last report."""
        anomalies = sum(self.counters.values())
        grew, self._reported = anomalies > self._reported, anomalies
        message = (
            f"/clock anomalies: {self.counters['clock_negative']} before zero (log time kept), "
            f"{self.counters['clock_backwards']} going back"
            if grew
            else f"recording {self.path.name}"
        )
        self._diagnostics(1 if grew else 0, message, {**self.counters, "recorded": self.count})
        if grew:
            self.get_logger().warning(message)

    def finish(self) -> None:
        """Write the summary and footer and close the file (safe to call twice)."""
        if not self.finished:
            self.finished = True
            self.writer.finish()
            self.fh.close()
            if self.live is not None:
                self.live.stop()

    def release(self) -> None:
        self.finish()  # whatever ends the run (cleanup, shutdown, destruction), the file is completed


def main(args=None):
    return spin_node(RecorderNode, args)


if __name__ == "__main__":
    sys.exit(main())
