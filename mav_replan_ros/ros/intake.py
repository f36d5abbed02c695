"""What a node takes of a signed message type: signed with the run's key, from a sender it
expects, fresh by the message's own flight-time stamp, and not an exact replay.

There is no high-water mark an outsider could raise: a message is judged by its stamp against the
receiver's own flight time (:meth:`Intake.refusal`: not more than ``window_s`` behind it or ahead
of it), and within that window an exact replay is refused by its tag. So a message an outsider
makes, signed or not, with whatever sequence or id, can lock out no later genuine message: the
genuine sender's next message has a stamp and a tag of its own. A sender's later message
supersedes its earlier ones where the receiver uses it (the newest plan, decision, state).

Refusals are counted per reason (``counts``); the node reports them, without a line per message
(:class:`Throttle`), so that a flood costs counters and not a log line or a diagnostic each.
"""

from __future__ import annotations

import math
from collections import Counter, deque

from .provenance import authentic


class Intake:
    """The acceptance of one message type by one node.

    key: the run's key (b"": nothing is accepted, fails closed); senders: the fully qualified
    names accepted in ``publisher`` (empty: any signed with the key), ``role`` what they are;
    window_s: the freshness window [s of flight time]."""

    def __init__(self, key: bytes, senders: tuple[str, ...] = (), window_s: float = 30.0, role: str = "the sender"):
        self.key, self.senders, self.window_s, self.role = key, tuple(senders), float(window_s), role
        self._tags: set[str] = set()
        self._order: deque[tuple[float, str]] = deque()  # (stamp, tag) of the accepted, in arrival order
        self.counts: Counter[str] = Counter()  # refusals by kind: unsigned, forged, sender, stale, ahead, replay
        self.accepted = 0

    @property
    def refused(self) -> int:
        return sum(self.counts.values())

    def refusal(self, msg, stamp_s: float, now_s: float) -> tuple[str, str] | None:
        """(kind, why) ``msg`` stamped ``stamp_s`` is not taken at ``now_s``, or None."""
        if not self.key:
            return "forged", "no run key to check it against (fails closed)"
        if not msg.auth:
            return "unsigned", "not signed with this run's key (unsigned)"
        if not (math.isfinite(stamp_s) and stamp_s >= now_s - self.window_s):
            return "stale", f"stamped {stamp_s:.3f} s, more than {self.window_s:g} s before now ({now_s:.3f} s)"
        if stamp_s > now_s + self.window_s:
            return "ahead", f"stamped {stamp_s:.3f} s, more than {self.window_s:g} s ahead of now ({now_s:.3f} s)"
        if msg.auth in self._tags:
            return "replay", "an exact replay of a message already taken"
        if not authentic(msg, self.key):
            return "forged", "not signed with this run's key"
        if self.senders and msg.publisher not in self.senders:
            return (
                "sender",
                f"published by {msg.publisher!r}, not by {self.role} {' or '.join(map(repr, self.senders))}",
            )
        return None

    def take(self, msg, stamp_s: float, now_s: float) -> tuple[str, str] | None:
        """Accept ``msg`` (and remember its tag), or count it and say why not: (kind, why)."""
        why = self.refusal(msg, stamp_s, now_s)
        if why is not None:
            self.counts[why[0]] += 1
            return why
        self.accepted += 1
        self._tags.add(msg.auth)
        self._order.append((stamp_s, msg.auth))
        while self._order and (self._order[0][0] < now_s - self.window_s or len(self._order) > 100_000):
            self._tags.discard(self._order.popleft()[1])
        return None


class Throttle:
    """At most one report per ``period_s`` (of whatever clock the caller passes); the number of
    events since the last report goes with it."""

    def __init__(self, period_s: float):
        self.period_s, self._last, self.pending = float(period_s), -math.inf, 0

    def due(self, now: float) -> int:
        """0 while quiet; else the events this report covers (this one included)."""
        self.pending += 1
        if now - self._last < self.period_s:
            return 0
        self._last, n, self.pending = now, self.pending, 0
        return n
