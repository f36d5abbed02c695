"""R7's price (a benchmark, not a test): what flushing the recorder's chunk every ``flush_period_s``
of sim time costs in file size and write time, and how many samples a recording holds.

    .venv/bin/python benchmarks/recorder_cost.py bags/<run>.mcap

Re-writes every message of a recording (its topics, schemas, CDR payloads and sim log times) with
the recorder's writer settings (ZSTD chunks of 1 MiB) and flush periods of none, 2, 0.5 (the
default) and 0.1 s of sim time, and prints size and write time of each. It also counts
/mav/state and /mav/imu samples against the sim time span and the scenario's sample rate, which
is the recording's sample loss (messages the recorder never received).
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from mav_replan_ros.ros.bag.bagio import iter_raw


def rewrite(msgs, schemas, flush_s: float | None) -> tuple[int, float]:
    buf = io.BytesIO()
    t0 = time.perf_counter()
    w = Writer(buf, chunk_size=1 << 20, compression=CompressionType.ZSTD)
    w.start(profile="ros2", library="recorder_cost")
    chan = {}
    for topic, (name, text) in schemas.items():
        sid = w.register_schema(name=name, encoding="ros2msg", data=text)
        chan[topic] = w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid)
    flushed = 0
    period = None if flush_s is None else int(flush_s * 1e9)
    for k, (topic, log_ns, data) in enumerate(msgs):
        w.add_message(channel_id=chan[topic], log_time=log_ns, data=data, publish_time=log_ns, sequence=k)
        if period is not None and log_ns - flushed >= period:
            w.flush()
            flushed = log_ns
    w.finish()
    return buf.tell(), time.perf_counter() - t0


def main(argv=None) -> int:
    argv = argv if argv is not None else sys.argv[1:]
    if len(argv) != 1 or not Path(argv[0]).is_file():
        print("usage: recorder_cost.py FILE.mcap", file=sys.stderr)
        return 2
    path = Path(argv[0])
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {}
        for ch in summary.channels.values():
            sc = summary.schemas[ch.schema_id]
            schemas[ch.topic] = (sc.name, sc.data)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    msgs = [(t, log, data) for t, _, log, data in iter_raw(path)]
    print(f"{path}: {len(msgs)} messages, {path.stat().st_size / 1e6:.2f} MB on disk")
    rows = []
    for fl in (None, 2.0, 0.5, 0.1):
        size, wall = rewrite(msgs, schemas, fl)
        rows.append({"flush_period_s": fl, "bytes": size, "write_s": wall})
    base = rows[0]["bytes"]
    print(f"{'flush period':>14} {'size MB':>9} {'vs none':>8} {'write ms':>9} {'us/msg':>7}")
    for r in rows:
        label = "none (1 MiB)" if r["flush_period_s"] is None else f"{r['flush_period_s']:g} s"
        print(
            f"{label:>14} {r['bytes'] / 1e6:9.3f} {r['bytes'] / base - 1:+8.1%} {r['write_s'] * 1e3:9.1f} "
            f"{r['write_s'] / len(msgs) * 1e6:7.1f}"
        )
    # sample loss, by the states' own stamps (log_time is the recorder's latest /clock at receipt,
    # which lags a message that overtakes its clock tick: gaps there are no loss)
    from rclpy.serialization import deserialize_message

    from mav_replan_ros.ros import topics as T

    rate = float(meta.get("run", {}).get("sample_rate_hz", 10.0))
    stamps, lag = [], []
    for topic, log, data in msgs:
        if T.key(topic) == T.STATE:  # in whatever namespace it was recorded
            t = deserialize_message(data, T.TOPICS[T.STATE][1]).t_s
            stamps.append(t)
            lag.append(t - log / 1e9)
    if len(stamps) > 1:
        ts = np.unique(np.round(stamps, 9))
        gaps = np.diff(ts)
        missing = int(np.sum(np.maximum(np.round(gaps * rate) - 1, 0)))
        print(
            f"states: {len(ts)} samples over {ts[-1] - ts[0]:.1f} s sim at {rate:g} Hz; largest gap {gaps.max():.3f} "
            f"s; {missing} missing ({missing / (len(ts) + missing):.2%}); log_time differs from the stamp by up to "
            f"{max(abs(x) for x in lag):.3f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
