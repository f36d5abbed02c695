"""Provenance of what commands or reports the flight: plans, decisions, fault events, fault
injections and navigation states are signed with the run's key; each receiver takes only a fresh,
authentic one from the sender it expects (:mod:`.intake`).

The launcher draws a fresh key per run (:func:`new_key`) and writes it to a file of its own
(:func:`key_file`: mode 0600 in a private 0700 directory, removed when the launch ends). The nodes
that need it (the detector, the replanner, the simulator, the scene) get only the file's path, in
their ``key_file`` parameter, and read it once (:func:`run_key`: a file that is not a regular
file of this user's, readable by this user only, is refused with one line). No parameter and no
environment variable of any node holds the key itself. The replanner signs every plan and the
detector every fault event, the simulator every vehicle state, the launch's monitor every
fault injection: ``publisher`` is the node's fully qualified name and ``auth`` the
HMAC-SHA256 of the message type's name and a canonical encoding of every field of the message but
``auth`` (:func:`canonical`; not the CDR bytes, whose alignment padding was measured to differ
between serialisations of the same message; the type's name keeps a tag of one type from
verifying as another's). The simulator flies a plan, and the replanner acts on a fault event,
only if its tag verifies under its own key (the replanner also wants the detector's name in
``publisher``); a node without a key flies no replanned plan and acts on no fault event (fails
closed).

What this protects against, and what not, is in docs/reliability.md's threat model: a node on the same
domain cannot forge or alter a signed message without the key; an old signed one replayed is
refused by its flight-time stamp or, within the freshness window, by its tag (:mod:`.intake`);
every message can still be read.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import os
import secrets
import shutil
import stat
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..core.errors import InputError

KEY_FILE_MAX = 4096  # bytes read from a key file (a key is 64 hex digits)


def new_key() -> str:
    """A fresh per-run key (hex, 256 bits)."""
    return secrets.token_hex(32)


@contextlib.contextmanager
def key_file(key: str) -> Iterator[Path]:
    """``key`` in a file of mode 0600 in a fresh private directory (0700); both removed on exit."""
    folder = Path(tempfile.mkdtemp(prefix="mav-replan-key-"))
    try:
        path = folder / "run.key"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(key)
        yield path
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def run_key(path: str | os.PathLike = "") -> bytes:
    """The key in the file at ``path`` (a node's ``key_file`` parameter); b"" for no path.
    InputError, one line, for a file that is not a regular file owned by this user and readable
    by this user only (mode 0600 or 0400), or that holds no key."""
    if not str(path):
        return b""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)  # (a FIFO would block)
    except OSError as exc:
        raise InputError(f"key file {path}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"key file {path}: not a regular file")
        if st.st_uid != os.geteuid() or st.st_mode & 0o077:
            raise InputError(
                f"key file {path}: must be owned by this user and readable by it only (mode "
                f"{stat.S_IMODE(st.st_mode):04o}, owner uid {st.st_uid})"
            )
        key = os.read(fd, KEY_FILE_MAX + 1).strip()
    finally:
        os.close(fd)
    if not key or len(key) > KEY_FILE_MAX:
        raise InputError(f"key file {path}: {'empty' if not key else f'longer than {KEY_FILE_MAX} bytes'}")
    return key


def canonical(msg, skip: str = "auth") -> bytes:
    """Every field of a ROS message, in declaration order, as length-prefixed bytes: numbers as
    float64 or int64, strings as UTF-8, arrays as float64, nested messages recursively."""
    out = bytearray()
    for name in msg.get_fields_and_field_types():
        if name != skip:
            _encode(getattr(msg, name), out)
    return bytes(out)


def _encode(value, out: bytearray) -> None:
    if hasattr(value, "get_fields_and_field_types"):
        out += canonical(value, skip="")
    elif isinstance(value, str):
        data = value.encode()
        out += struct.pack("<cQ", b"s", len(data)) + data
    elif isinstance(value, bool | int):
        out += struct.pack("<cq", b"i", int(value))
    elif isinstance(value, float):
        out += struct.pack("<cd", b"f", value)
    elif isinstance(value, bytes):
        out += struct.pack("<cQ", b"b", len(value)) + value
    elif len(value) and hasattr(value[0], "get_fields_and_field_types"):
        out += struct.pack("<cQ", b"m", len(value))
        for item in value:
            _encode(item, out)
    else:
        data = np.asarray(value, dtype="<f8").tobytes()
        out += struct.pack("<cQ", b"a", len(data)) + data


def _tag(msg, key: bytes) -> str:
    kind = type(msg).__name__.encode()  # "Plan", "FaultEvent": one type's tag is not another's
    return hmac.new(key, struct.pack("<Q", len(kind)) + kind + canonical(msg), hashlib.sha256).hexdigest()


def sign(msg, key: bytes, publisher: str):
    """Stamp ``msg`` (a Plan, FaultEvent, OrbitDecision, FaultInjection or VehicleState) with its
    publisher and its tag (none without a key); returns it."""
    msg.publisher = publisher
    msg.auth = _tag(msg, key) if key else ""
    return msg


def authentic(msg, key: bytes) -> bool:
    """True when ``msg`` carries a tag made with ``key`` over exactly its content."""
    return bool(key) and bool(msg.auth) and hmac.compare_digest(msg.auth, _tag(msg, key))


# -- commands: a lifecycle transition of a node in flight carries a token made with the run's key
TOKEN_PREFIX = "mav-command-1"
TOKEN_WINDOW_S = 60.0  # a token's time stamp may be this far from the node's wall clock (one use each: the nonce)


def command_token(key: bytes, node: str, transition: int, now_ns: int | None = None) -> str:
    """A one-use token for ``transition`` (a lifecycle_msgs Transition id) of the node named
    ``node``, time-stamped now: ``prefix:node:transition:time_ns:nonce:HMAC-SHA256``."""
    body = (
        f"{TOKEN_PREFIX}:{node}:{int(transition)}:{time.time_ns() if now_ns is None else now_ns}:{secrets.token_hex(8)}"
    )
    return f"{body}:{hmac.new(key, body.encode(), hashlib.sha256).hexdigest()}"


def command_refusal(
    key: bytes, token: str, node: str, transition: int, used: set, now_ns: int | None = None
) -> str | None:
    """Why ``token`` does not authorise ``transition`` of ``node`` (None: it does, and its nonce is
    now in ``used``): no key, no token, another key, another node or transition, too old or too
    far ahead, or already used."""
    if not key:
        return "no run key to check it against (fails closed)"
    parts = token.split(":")
    if len(parts) != 6 or parts[0] != TOKEN_PREFIX:
        return "no command token"
    body, tag = token.rsplit(":", 1)
    if not hmac.compare_digest(tag, hmac.new(key, body.encode(), hashlib.sha256).hexdigest()):
        return "a token not made with this run's key"
    who, what, stamp, nonce = parts[1:5]
    if who != node or what != str(int(transition)):
        return f"a token for transition {what} of {who}, not {int(transition)} of {node}"
    age_s = ((time.time_ns() if now_ns is None else now_ns) - int(stamp)) * 1e-9
    if abs(age_s) > TOKEN_WINDOW_S:
        return f"a token stamped {age_s:+.0f} s from now (limit {TOKEN_WINDOW_S:g} s)"
    if nonce in used:
        return "a token already used (a replayed command)"
    used.add(nonce)
    return None


class Signer:
    """One sender's signing of one message type: its name, the run's key and its own sequence
    (1, 2, 3, ... in the message's ``sequence``)."""

    def __init__(self, key: bytes, publisher: str):
        self.key, self.publisher, self.sequence = key, publisher, 0

    def __call__(self, msg):
        """``msg`` with the next sequence, the publisher and the tag; returns it."""
        self.sequence += 1
        msg.sequence = self.sequence
        return sign(msg, self.key, self.publisher)
