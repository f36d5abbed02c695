"""Reading recordings: every (topic, log_time ns, CDR bytes) of an MCAP file, tolerating a file
cut short by a killed recorder (records are read in order until the first incomplete one).

A record that fails to read before the file's end (a chunk whose bytes do not decompress or do
not match its CRC, a record that does not parse) is corruption, not truncation: an InputError
naming the file and the byte, never a traceback and never a silently shortened recording.

:func:`check_recording` refuses, with one line, what is not an MCAP file at all (a directory, an
empty or foreign file), so a reader never mistakes garbage for an empty recording."""

from __future__ import annotations

import os
import struct
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from zstandard import ZstdError

from ...core.errors import InputError

MCAP_MAGIC = b"\x89MCAP0\r\n"
# what a record cut short or corrupt can raise inside the mcap reader (struct.error: measured at
# some offsets; MemoryError: a length field past any size) and its decompressors (a flipped byte in
# a zstd chunk: ZstdError; lz4's: RuntimeError)
_READ_ERRORS = (
    McapError,
    EOFError,
    ValueError,
    OSError,
    AssertionError,
    struct.error,
    KeyError,
    IndexError,
    MemoryError,
    OverflowError,
    RuntimeError,
    ZstdError,
)


def check_recording(path) -> Path:
    """``path`` as a Path if it is a regular file that starts with the MCAP magic; else InputError."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"recording not found: {p}")
    if not p.is_file():
        raise InputError(f"recording {p} is not a regular file")
    try:
        with open(p, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise InputError(f"cannot read recording {p}: {exc.strerror}") from None
    if head != MCAP_MAGIC:
        raise InputError(f"recording {p} is {'empty' if not head else 'not an MCAP file'}")
    return p


def iter_raw(path):
    """Yield (topic, schema_name, log_time_ns, data) in file order; stop quietly at truncation,
    InputError at corruption."""
    channels, schemas = {}, {}
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, rec.schema_id)
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    topic, sid = channels[rec.channel_id]
                    yield topic, schemas.get(sid, ""), rec.log_time, rec.data
        except _READ_ERRORS as exc:
            if f.tell() >= size:
                return  # the last record is incomplete: a file cut short
            why = " ".join(str(exc).split()) or type(exc).__name__
            raise InputError(
                f"recording {path} is corrupt: a record ending at byte {f.tell()} of {size} does not read ({why})"
            ) from None
