"""Names in a namespace: a vehicle's graph under ``/NS``, and where its topics land.

Every topic of the graph is relative (``mav/state``), so a node honours ``__ns``: at the root it
publishes ``/mav/state``, under ``/veh1`` ``/veh1/mav/state``. ``/clock`` and ``/diagnostics``
are absolute (what ``use_sim_time`` nodes and diagnostics aggregators read). A namespaced launch
is a world of its own, so its ``/clock`` is remapped to ``/NS/clock`` (:func:`remap_args`): two
vehicles' simulators on one ``/clock`` would make each other's time jump.

Pure Python (no rclpy): the rules are ROS 2's (``rmw_validate_namespace``): absolute, tokens of
letters, digits and underscores that do not start with a digit, no empty token, at most
:data:`NAMESPACE_MAX` characters.
"""

from __future__ import annotations

import re

from ..core.errors import InputError

ROOT = "/"
NAMESPACE_MAX = 200  # characters (rmw allows a few more; names inside it must still fit 255)
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_namespace(ns: str) -> str:
    """``ns`` as an absolute ROS namespace ("veh1" -> "/veh1"; "" or "/" -> "/"); InputError,
    one line, for a name ROS would refuse."""
    text = str(ns).strip()
    if text in ("", ROOT):
        return ROOT
    full = text if text.startswith("/") else "/" + text
    if len(full) > NAMESPACE_MAX:
        raise InputError(f"namespace {text!r}: longer than {NAMESPACE_MAX} characters")
    if full.endswith("/"):
        raise InputError(f"namespace {text!r}: must not end with '/'")
    for token in full[1:].split("/"):
        if not token:
            raise InputError(f"namespace {text!r}: an empty token ('//')")
        if not _TOKEN.fullmatch(token):
            why = "starts with a digit" if token[0].isdigit() else "has a character other than letters, digits and '_'"
            raise InputError(f"namespace {text!r}: token {token!r} {why} (ROS name rules)")
    return full


def resolve(name: str, ns: str = ROOT) -> str:
    """The fully qualified name of ``name`` in namespace ``ns``: an absolute name as it is, a
    relative one below ``ns``."""
    if name.startswith("/"):
        return name
    return ("" if ns == ROOT else ns.rstrip("/")) + "/" + name


def token(ns: str) -> str:
    """The namespace as a file-name part ("/fleet/veh1" -> "fleet-veh1"; root: "")."""
    return ns.strip("/").replace("/", "-")


def remap_args(ns: str, clock: str = "/clock") -> list[str]:
    """The ``--ros-args`` remappings that put a node under ``ns`` with the namespace's own clock
    (none at the root)."""
    if ns == ROOT:
        return []
    return ["-r", f"__ns:={ns}", "-r", f"{clock}:={resolve(clock.lstrip('/'), ns)}"]


def split(
    recorded: str, relative: list[str] | tuple[str, ...], absolute: list[str] | tuple[str, ...] = ()
) -> tuple[str, str] | None:
    """(namespace, name) of a recorded fully qualified topic: ``name`` one of ``relative`` found
    under some namespace, or one of ``absolute`` as it is, or (under a namespace) remapped below
    it; None for a topic of neither."""
    if recorded in absolute:
        return ROOT, recorded
    for name in sorted(tuple(relative) + tuple(a.lstrip("/") for a in absolute), key=len, reverse=True):
        if recorded == "/" + name:
            return ROOT, ("/" + name if "/" + name in absolute else name)
        if recorded.endswith("/" + name):
            head = recorded[: -len(name) - 1]
            if head.startswith("/") and all(_TOKEN.fullmatch(t) for t in head[1:].split("/")):
                return head, ("/" + name if "/" + name in absolute else name)
    return None
