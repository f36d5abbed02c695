"""Recordings that are not what they claim: one-line errors, every truncation offset read
without a traceback, a corrupt chunk a one-line error."""

import struct

import pytest
from mcap.writer import CompressionType, Writer
from rclpy.serialization import serialize_message

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.bag.bagio import MCAP_MAGIC, iter_raw
from mav_replan_ros.ros.bag.msgdefs import full_text

N_STATES = 40


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A small recording as the recorder writes it: ros2msg schema, CDR, zstd chunks."""
    path = tmp_path_factory.mktemp("rec") / "r.mcap"
    cls = T.TOPICS[T.STATE][1]
    name = "mav_replan_msgs/msg/VehicleState"
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=512, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="test")
        w.add_metadata("run", {"scenario": "test"})
        ch = w.register_channel(
            topic="/" + T.STATE,
            message_encoding="cdr",
            schema_id=w.register_schema(name=name, encoding="ros2msg", data=full_text(name).encode()),
        )
        for k in range(N_STATES):
            m = cls()
            m.t_s, m.mass_kg = 0.1 * k, 300.0 - k
            w.add_message(
                channel_id=ch, log_time=k * 100_000_000, data=serialize_message(m), publish_time=k, sequence=k
            )
        w.finish()
    return path


def test_the_whole_recording_reads_back(recording):
    assert len(list(iter_raw(recording))) == N_STATES


def test_every_truncation_offset_reads_a_prefix_without_error(recording, tmp_path):
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    counts = []
    for n in range(len(MCAP_MAGIC), len(data) + 1):
        cut.write_bytes(data[:n])
        counts.append(len(list(iter_raw(cut))))
    assert counts == sorted(counts)  # a longer prefix never yields fewer messages
    assert counts[0] == 0 and counts[-1] == N_STATES


def test_replay_of_a_truncated_file_is_no_traceback(recording, tmp_path, capsys):
    data = recording.read_bytes()
    cut = tmp_path / "cut.mcap"
    for n in (len(MCAP_MAGIC) + 1, len(data) // 3, len(data) // 2, len(data) - 1):
        cut.write_bytes(data[:n])
        rc = main(["replay", "--replan", str(cut)])
        out, err = capsys.readouterr()
        assert rc == 0 and "no replanned plan recorded" in out and "Traceback" not in err


@pytest.mark.parametrize(
    "make, argv_extra, message",
    [
        (lambda p: p.write_bytes(b""), [], "is empty"),
        (lambda p: p.write_bytes(b"garbage, not a recording\n" * 10), [], "not an MCAP file"),
        (lambda p: p.mkdir(), [], "not a regular file"),
        (lambda p: None, [], "recording not found"),
        (None, ["--rate", "0"], "--rate must be a positive"),
        (None, ["--rate", "-2"], "--rate must be a positive"),
    ],
)
def test_bad_recordings_and_rates_are_one_line_errors(recording, tmp_path, capsys, make, argv_extra, message):
    path = recording
    if make is not None:
        path = tmp_path / "bad.mcap"
        make(path)
    rc = main(["replay", str(path), *argv_extra])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and len(err.strip().splitlines()) == 1, err


def _chunk_data(data: bytes, k: int) -> tuple[int, int]:
    """(offset, length) of the compressed records of the ``k``-th chunk record of an MCAP file."""
    off, seen = len(MCAP_MAGIC), 0
    while off < len(data):
        opcode, length = data[off], struct.unpack_from("<Q", data, off + 1)[0]
        if opcode == 0x06:  # Chunk: start, end, uncompressed size, CRC, compression, records
            if seen == k:
                p = off + 9 + 8 + 8 + 8 + 4
                p += 4 + struct.unpack_from("<I", data, p)[0]
                return p + 8, struct.unpack_from("<Q", data, p)[0]
            seen += 1
        off += 9 + length
    raise AssertionError(f"no chunk {k}")


@pytest.mark.parametrize("where", [0.0, 0.5, 0.999])
@pytest.mark.parametrize("argv", [["--replan"], ["--rate", "1000"]], ids=["replan", "republish"])
def test_a_corrupt_chunk_is_a_one_line_error(recording, tmp_path, capsys, monkeypatch, where, argv):
    """One byte flipped inside a zstd chunk's compressed records, before the file's end: not a
    truncation (read quietly) but corruption, one line and status 2, whatever the reader."""
    from graph_rig import fresh_domain

    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain()))  # the republish: a node of its own domain
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    data = bytearray(recording.read_bytes())
    start, length = _chunk_data(bytes(data), 1)
    data[start + int(where * (length - 1))] ^= 0xFF
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(InputError, match="is corrupt"):
        list(iter_raw(bad))
    rc = main(["replay", *argv, str(bad)])
    _, err = capsys.readouterr()
    assert rc == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "corrupt" in err and str(bad) in err, err
