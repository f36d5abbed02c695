"""A node process's stderr, passed on to the launcher's and its last lines kept, so that a node that
fails is named with what it last said (a traceback's last line) and not only its exit status."""

from __future__ import annotations

import collections
import subprocess
import sys
import threading

KEEP_LINES = 40  # of a node's stderr, for the last words of a failure
LOG_PREFIXES = ("[INFO]", "[WARN]", "[DEBUG]")  # rclpy log lines: not last words


class StderrTail:
    """Pumps ``stream`` (a child's stderr, bytes) to this process's stderr line by line, on a daemon
    thread, and keeps the last ``KEEP_LINES`` lines."""

    def __init__(self, stream, keep: int = KEEP_LINES):
        self.lines: collections.deque[str] = collections.deque(maxlen=keep)
        self.thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self.thread.start()

    def _pump(self, stream) -> None:
        for raw in iter(stream.readline, b""):
            line = raw.decode(errors="replace")
            self.lines.append(line.rstrip())
            try:
                sys.stderr.write(line)
                sys.stderr.flush()
            except (OSError, ValueError):  # this process's stderr is closed: the lines are still kept
                pass
        stream.close()

    def drain(self, wait_s: float = 1.0) -> None:
        """Wait (at most ``wait_s``) until the child's stderr is closed and all of it passed on."""
        self.thread.join(timeout=wait_s)

    def last_words(self, wait_s: float = 1.0) -> str:
        """The last line the child wrote that is not an rclpy INFO/WARN/DEBUG log line ("" if none),
        once its stderr is closed (at most ``wait_s`` of waiting)."""
        self.drain(wait_s)
        for line in reversed(self.lines):
            if line.strip() and not line.lstrip().startswith(LOG_PREFIXES):
                return line.strip()
        return ""


def with_stderr_tail(argv: list[str], env: dict) -> subprocess.Popen:
    """``argv`` started as a child whose stderr passes through a :class:`StderrTail`
    (``process.stderr_tail``)."""
    p = subprocess.Popen(argv, env=env, stderr=subprocess.PIPE)
    p.stderr_tail = StderrTail(p.stderr)  # type: ignore[attr-defined]
    return p


def drain(p: subprocess.Popen) -> None:
    """A reaped process's stderr passed on in full (processes started elsewhere: nothing to do)."""
    tail = getattr(p, "stderr_tail", None)
    if tail is not None:
        tail.drain()


def last_words(p: subprocess.Popen) -> str:
    """`` (its last words: ...)`` of a process started by :func:`with_stderr_tail`, else ""."""
    tail = getattr(p, "stderr_tail", None)
    said = tail.last_words() if tail is not None else ""
    return f" (its last words: {said})" if said else ""
