"""Length-prefixed pickles on pipes, read and written without waiting (the solver child's link).

``Connection.poll()`` of ``multiprocessing`` promises one readable byte, after which ``recv()``
blocks for the rest of the message. Answers are ~7 kB, more than a pipe writes atomically
(PIPE_BUF, 4 kB), so a half-written answer (a child stopped mid-write) would block its reader.
Here the parent's ends are non-blocking and read incrementally into a buffer
(:class:`FrameReader`, :class:`FrameWriter`): a read takes what has arrived and returns.
"""

from __future__ import annotations

import os
import pickle
import struct
from typing import Any, BinaryIO

_HEADER = struct.Struct("<Q")  # payload length in bytes
_CHUNK = 1 << 16


def frame(obj: Any) -> bytes:
    """``obj`` as one message: its pickle, prefixed by the pickle's length."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return _HEADER.pack(len(data)) + data


def read_frame(fh: BinaryIO) -> bytes:
    """The next message's pickle from a blocking file (the child's side); EOFError at the end."""
    head = fh.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError("request pipe closed")
    (n,) = _HEADER.unpack(head)
    payload = fh.read(n)
    if len(payload) < n:
        raise EOFError("request pipe closed mid-message")
    return payload


class FrameReader:
    """Messages from a pipe, read without waiting: the bytes that have arrived are kept until a
    whole message is there, so a message written in pieces never blocks the reader."""

    def __init__(self, fd: int):
        os.set_blocking(fd, False)
        self.fd = fd
        self._buf = bytearray()

    def next(self) -> bytes | None:
        """The next whole message's pickle, or None while there is none; EOFError once the
        writer has gone and no whole message is left."""
        while (payload := self._take()) is None:
            try:
                chunk = os.read(self.fd, _CHUNK)
            except BlockingIOError:
                return None
            if not chunk:
                raise EOFError(
                    f"pipe closed mid-message, {len(self._buf)} bytes unread" if self._buf else "pipe closed"
                )
            self._buf += chunk
        return payload

    def _take(self) -> bytes | None:
        if len(self._buf) < _HEADER.size:
            return None
        (n,) = _HEADER.unpack_from(self._buf)
        end = _HEADER.size + n
        if len(self._buf) < end:
            return None
        payload = bytes(self._buf[_HEADER.size : end])
        del self._buf[:end]
        return payload

    def close(self) -> None:
        os.close(self.fd)


class FrameWriter:
    """Messages to a pipe, written without waiting: what the pipe does not take now stays queued
    for the next :meth:`flush`. BrokenPipeError once the reader has gone."""

    def __init__(self, fd: int):
        os.set_blocking(fd, False)
        self.fd = fd
        self._out = bytearray()

    def send(self, obj: Any) -> None:
        self._out += frame(obj)
        self.flush()

    def flush(self) -> None:
        while self._out:
            try:
                n = os.write(self.fd, self._out)
            except BlockingIOError:
                return
            del self._out[:n]

    def close(self) -> None:
        os.close(self.fd)
