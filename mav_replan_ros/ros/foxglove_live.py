"""The live view: a Foxglove WebSocket server (foxglove-sdk, optional) on localhost, fed with the
graph's messages as they are recorded (``ros/nodes/recorder.py``, ``foxglove_port``).

Each topic is one channel with the recorder's own schema (``ros2msg``, the full definition) and
the raw CDR bytes, stamped with the sim time the MCAP gets: the Foxglove app decodes them as it
decodes the recording, so ``config/foxglove/mav_replan.json`` serves both (under a namespace,
:func:`layout_for` moves its topics there; ``mav-replan launch --namespace`` writes it beside the
recording). A latched topic's
last message (Mars and the orbits, the plan, the decision) is sent again when a client subscribes
to it, as DDS gives it to a late subscriber; the resend rides on the next message logged, never
on the server's own thread.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from ..core.config.loader import default_config_dir
from ..core.errors import InputError
from .names import ROOT, resolve

HOST = "127.0.0.1"  # localhost only: the view is for this machine
DEFAULT_PORT = 8765  # Foxglove's usual WebSocket port
INSTALL_HINT = "pip install foxglove-sdk==0.30.3 (scripts/setup.sh installs it)"


def layout_for(ns: str, layout: Path | None = None) -> str:
    """The layout (``config/foxglove/mav_replan.json``) for a graph under namespace ``ns``: every
    ``/mav/...`` topic in it moved to ``/NS/mav/...`` (``/diagnostics`` stays shared)."""
    text = (layout or default_config_dir() / "foxglove" / "mav_replan.json").read_text()
    return text if ns == ROOT else text.replace('"/mav/', f'"{resolve("mav/", ns)}')


def available() -> bool:
    """True when the optional foxglove-sdk package can be imported."""
    return importlib.util.find_spec("foxglove") is not None


def check_port(port: int) -> int:
    """``port`` if the live server can use it (0: any free port); else InputError, one line."""
    if not available():
        raise InputError(f"--foxglove needs the foxglove-sdk package: {INSTALL_HINT}")
    if not 0 <= int(port) <= 65535:
        raise InputError(f"--foxglove port must be in 0..65535, got {port}")
    return int(port)


class LiveServer:
    """A Foxglove WebSocket server on ``HOST``:``port`` (0: any free port; see :attr:`port`)."""

    def __init__(self, port: int = DEFAULT_PORT, name: str = "mav_replan"):
        import foxglove

        self._fg = foxglove
        self.channels: dict = {}
        self.latched: dict[str, tuple[bytes, int] | None] = {}  # latched topic -> its last (data, log time)
        self.pending: set[str] = set()  # latched topics a client subscribed to since the last log
        server = foxglove.start_server(name=name, host=HOST, port=int(port), server_listener=_listener(self.pending))
        self._port = int(server.port)
        self.server: foxglove.WebSocketServer | None = server

    @property
    def port(self) -> int:
        """The port it listens on (the one chosen when asked for 0)."""
        return self._port

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    def add_topic(self, topic: str, schema_name: str, schema_text: str, latched: bool = False) -> None:
        """Advertise ``topic`` with its ROS 2 message definition (CDR messages)."""
        schema = self._fg.Schema(name=schema_name, encoding="ros2msg", data=schema_text.encode())
        self.channels[topic] = self._fg.Channel(topic, schema=schema, message_encoding="cdr")
        if latched:
            self.latched[topic] = None

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send one serialized message of an advertised topic to the connected clients."""
        while self.pending:
            again = self.pending.pop()
            last = self.latched.get(again)
            if last is not None and again != topic:
                self.channels[again].log(last[0], log_time=last[1])
        ch = self.channels.get(topic)
        if ch is not None:
            data = bytes(data)
            ch.log(data, log_time=int(log_time_ns))
            if topic in self.latched:
                self.latched[topic] = (data, int(log_time_ns))

    def stop(self) -> None:
        """Unadvertise every channel and stop the server (safe to call twice)."""
        for ch in self.channels.values():
            ch.close()
        self.channels = {}
        if self.server is not None:
            self.server.stop()
            self.server = None


def _listener(pending: set):
    """The server's callbacks (on its own thread): a subscription to a topic is noted, nothing more."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_subscribe(self, client, channel) -> None:
            pending.add(channel.topic)

    return Listener()
