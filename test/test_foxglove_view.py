"""The flight in Foxglove (its geometry: test_scene_geometry.py): the shipped layout, the live
WebSocket server (no DDS), and, marked slow, a short fault scenario through the graph whose MCAP
holds the view's topics and every topic the layout names while a WebSocket client watches it
live."""

from __future__ import annotations

import json
import socket
import struct
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import wait_until

from mav_replan_ros.ros.names import resolve

LAYOUT = Path(__file__).resolve().parents[1] / "config" / "foxglove" / "mav_replan.json"
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30's server accepts (not foxglove.websocket.v1)


# --- messages and the layout ------------------------------------------------------------------


def layout_topics(layout: dict) -> set[str]:
    """Every topic the layout names: 3D topics, topicToRender, and the topic of each message path."""
    found = set()
    for cfg in layout["configById"].values():
        found |= set(cfg.get("topics", {}))
        if "topicToRender" in cfg:
            found.add(cfg["topicToRender"])
        for p in cfg.get("paths", []):
            v = p["value"]
            found.add(v[: min(i for i in (v.find("."), v.find("{"), v.find("["), len(v)) if i >= 0)])
    return found


def _mosaic_ids(node) -> list[str]:
    return [node] if isinstance(node, str) else _mosaic_ids(node["first"]) + _mosaic_ids(node["second"])


def test_the_layout_shows_the_view_the_plots_and_the_diagnostics():
    from mav_replan_ros.ros import topics as T

    layout = json.loads(LAYOUT.read_text())
    ids = layout["configById"]
    assert sorted(_mosaic_ids(layout["layout"])) == sorted(ids)  # every panel placed, none missing
    three_d = [c for k, c in ids.items() if k.startswith("3D!")]
    assert len(three_d) == 1 and three_d[0]["followTf"] == "mci"
    assert {resolve(T.PLANNED_PATH), resolve(T.FLOWN_PATH), resolve(T.SCENE)} <= set(three_d[0]["topics"])
    values = [p["value"] for c in ids.values() for p in c.get("paths", [])]
    for wanted in (
        "/mav/state.altitude_m",
        "/mav/state.velocity_mps.@norm",
        "/mav/state.mass_kg",
        "/mav/fault.estimated_eta",
        "/mav/decision.orbit_type",
    ):
        assert wanted in values, wanted
    assert any(k.startswith("DiagnosticSummary!") and c["topicToRender"] == T.DIAGNOSTICS for k, c in ids.items())
    at_root = {resolve(t) for t in T.TOPICS}  # the layout names the topics of a graph at the root
    assert layout_topics(layout) <= at_root, layout_topics(layout) - at_root


def missing_field(value: str) -> str | None:
    """The first field a layout message path names that its topic's message lacks (None: none):
    the path's modifiers (``.@norm``), filters (``{...}``) and indices (``[...]``) left out."""
    import re

    from mav_replan_ros.ros import topics as T

    topic, rest = re.match(r"([^.{\[]*)(.*)", value).groups()
    by_name = {resolve(t): t for t in T.TOPICS}
    m = T.TOPICS[by_name[topic]][1]()
    for name in (f for f in re.sub(r"\{[^}]*\}|\[[^\]]*\]", "", rest).split(".") if f and not f.startswith("@")):
        if not hasattr(m, "get_fields_and_field_types") or name not in m.get_fields_and_field_types():
            return name
        m = getattr(m, name)
    return None


def test_every_message_path_of_the_layout_names_fields_of_its_message():
    """A path to a field the message does not have (a renamed one) leaves its plot empty."""
    layout = json.loads(LAYOUT.read_text())
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert {v: missing_field(v) for v in paths} == dict.fromkeys(paths)
    assert missing_field("/mav/decision.target_altitude_km") == "target_altitude_km"
    assert missing_field("/mav/plan.predicted.altitude_km") == "altitude_km"


# --- the live server, without DDS -----------------------------------------------------------------


class WsClient:
    """A minimal Foxglove WebSocket client: the advertised channels, subscriptions (id = channel
    id), and the binary message frames (op 0x01: subscription id u32, log time u64, payload)."""

    def __init__(self, url: str, timeout: float = 5.0):
        from websockets.sync.client import connect

        self._conn = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout)
        self.ws = self._conn.__enter__()  # (websockets 17 wants the connection entered)
        self.channels: dict[str, dict] = {}
        self.received: dict[str, list[tuple[int, bytes]]] = {}
        self.server_info: dict | None = None

    def pump(self, until, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                frame = self.ws.recv(timeout=min(left, 0.5))
            except TimeoutError:
                continue
            if isinstance(frame, str):
                m = json.loads(frame)
                if m["op"] == "serverInfo":
                    self.server_info = m
                elif m["op"] == "advertise":
                    self.channels.update({c["topic"]: c for c in m["channels"]})
            elif frame[0] == 0x01:
                sub, t_ns = struct.unpack_from("<IQ", frame, 1)
                topic = next(t for t, c in self.channels.items() if c["id"] == sub)
                self.received.setdefault(topic, []).append((t_ns, bytes(frame[13:])))
        return True

    def subscribe(self, topics) -> None:
        subs = [{"id": self.channels[t]["id"], "channelId": self.channels[t]["id"]} for t in topics]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def close(self) -> None:
        self._conn.__exit__(None, None, None)


def test_live_server_advertises_and_sends_messages():
    pytest.importorskip("foxglove")
    pytest.importorskip("websockets")
    from mav_replan_ros.ros.foxglove_live import LiveServer

    s = LiveServer(0)
    try:
        s.add_topic("/latched", "std_msgs/msg/String", "string data\n", latched=True)
        s.add_topic("/stream", "std_msgs/msg/String", "string data\n")
        s.log("/latched", b"first", 5)  # before anyone listens
        c = WsClient(s.url)
        assert c.pump(lambda: {"/latched", "/stream"} <= set(c.channels), 5.0)
        assert c.server_info is not None and c.server_info["name"] == "mav_replan"
        ch = c.channels["/stream"]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", "std_msgs/msg/String", "ros2msg")
        c.subscribe(["/latched", "/stream"])
        wait_until(lambda: {"/latched", "/stream"} <= s.pending, 5.0, "the server to take both subscriptions")
        s.log("/stream", b"abc", 7)
        assert c.pump(lambda: "/stream" in c.received and "/latched" in c.received, 5.0)
        assert c.received["/stream"] == [(7, b"abc")]
        assert c.received["/latched"] == [(5, b"first")]  # the latched one, sent again to the late subscriber
        c.close()
    finally:
        s.stop()
    assert s.url.startswith("ws://127.0.0.1:")


def test_foxglove_flag_parses_and_fails_in_one_line_without_the_package(monkeypatch, capsys):
    from mav_replan_ros.cli.main import main
    from mav_replan_ros.cli.parser import build_parser
    from mav_replan_ros.ros import foxglove_live

    p = build_parser()
    assert p.parse_args(["launch"]).foxglove is None
    assert p.parse_args(["launch", "--foxglove"]).foxglove == 8765
    assert p.parse_args(["launch", "--foxglove", "0"]).foxglove == 0
    monkeypatch.setattr(foxglove_live, "available", lambda: False)
    assert main(["launch", "--scenario", "nofault", "--foxglove"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "foxglove-sdk" in err, err
    monkeypatch.setattr(foxglove_live, "available", lambda: True)
    assert main(["launch", "--scenario", "nofault", "--foxglove", "70000"]) == 2
    assert "0..65535" in capsys.readouterr().err


# --- through the graph (slow) ---------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """Case 2 to its decision, each node its own process, served live on a free port while a
    client in a thread of this process connects, lists the channels, subscribes and receives."""
    pytest.importorskip("rclpy")
    pytest.importorskip("mav_replan_msgs")
    pytest.importorskip("foxglove")
    pytest.importorskip("websockets")
    from graph_rig import fresh_domain

    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.launch.graph import run
    from mav_replan_ros.ros.launch.scenario import FaultSpec, GraphScenario

    port = _free_port()
    seen: dict = {"error": None, "channels": {}, "received": {}}
    stop = threading.Event()

    from websockets.exceptions import ConnectionClosed

    def watch():
        deadline = time.monotonic() + 90.0
        client = None
        while client is None and not stop.is_set() and time.monotonic() < deadline:
            try:
                client = WsClient(f"ws://127.0.0.1:{port}", timeout=2.0)
            except OSError:
                stop.wait(0.2)  # the server is not up yet: try again, unless the run is over
        if client is None:
            seen["error"] = "never connected"
            return
        try:
            client.pump(
                lambda: {resolve(t) for t in T.TOPICS} <= set(client.channels), 20.0
            )  # all advertised (in T.TOPICS order)
            seen["channels"] = dict(client.channels)
            wanted = [resolve(T.STATE), resolve(T.SCENE), resolve(T.PLANNED_PATH)]
            client.subscribe(wanted)
            client.pump(lambda: stop.is_set() or set(wanted) <= set(client.received), 60.0)
            seen["received"] = {k: len(v) for k, v in client.received.items()}
            seen["scene_bytes"] = client.received.get(resolve(T.SCENE), [(0, b"")])[0][1]
        except (ConnectionClosed, OSError, KeyError, StopIteration) as exc:  # e.g. the server went away early
            seen["error"] = f"{type(exc).__name__}: {exc}"
        finally:
            client.close()

    th = threading.Thread(target=watch, daemon=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_DOMAIN_ID", str(fresh_domain()))
        th.start()
        sc = GraphScenario(
            name="t-foxglove",
            fault=FaultSpec(36.78, 0.2412),
            real_time_factor=20.0,
            stop_after_decision=True,
            max_wall_s=150.0,
        )
        res = run(sc, out_dir=tmp_path_factory.mktemp("bags"), single_process=False, foxglove_port=port)
        stop.set()
        th.join(timeout=10.0)
    return res, seen


@pytest.mark.slow
def test_recording_holds_the_view_and_every_layout_topic(cfg, live_run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from mav_replan_ros.ros import topics as T

    res, _ = live_run
    assert res.decision is not None and res.decision["orbit_type"] == "B", res.decision
    counts: dict[str, int] = {}
    paths, scenes, transitions = [], [], set()
    with open(res.mcap, "rb") as f:
        for _, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            topic = T.key(channel.topic)
            counts[topic] = counts.get(topic, 0) + 1
            if topic in T.TRANSITION_EVENTS:
                transitions.add((channel.topic.split("/")[1], msg.goal_state.label))
            elif topic == T.PLANNED_PATH:
                paths.append(msg)
            elif topic == T.SCENE:
                scenes.append(msg)
    assert counts.get(T.FLOWN_PATH, 0) > 0 and scenes
    solved = [p for p in res.plans if p["status"] != "stretched"]  # a stretched plan in force is not drawn
    assert len(paths) >= 1 + len(solved)  # the nominal, then one per solved plan
    assert all(p.header.frame_id == "mci" and len(p.poses) >= 190 for p in paths)
    last = {k.ns: k for k in scenes[-1].markers}
    assert last["mars"].scale.x == pytest.approx(2 * cfg.mars.radius)
    assert last["decided_orbit"].action == 0 and last["decided_orbit_label"].text == "decided: B"  # 0: ADD
    fault = np.array([last["fault"].pose.position.x, last["fault"].pose.position.y, last["fault"].pose.position.z])
    assert 0.0 < np.linalg.norm(fault) - cfg.mars.radius < 100e3  # on the ascent, at the fault
    missing = {t for t in layout_topics(json.loads(LAYOUT.read_text())) if counts.get(T.key(t), 0) == 0}
    assert not missing, missing
    # managed nodes (ros/managed.py): each one's lifecycle transitions are in the recording, the
    # activation of those the recorder saw being activated after it
    assert all(counts.get(t, 0) > 0 for t in T.TRANSITION_EVENTS), {t: counts.get(t, 0) for t in T.TRANSITION_EVENTS}
    assert {(n, "active") for n in ("mav_fault_detector", "mav_replanner", "mav_simulator")} <= transitions, transitions


@pytest.mark.slow
def test_live_server_serves_the_graph_to_a_websocket_client(live_run):
    from mav_replan_ros.ros import topics as T

    _, seen = live_run
    assert seen["error"] is None, seen["error"]
    assert {resolve(t) for t in T.TOPICS} <= set(seen["channels"])  # every recorded topic is advertised
    assert seen["channels"][resolve(T.SCENE)]["schemaName"] == "visualization_msgs/msg/MarkerArray"
    assert all(seen["received"].get(resolve(t), 0) > 0 for t in (T.STATE, T.SCENE, T.PLANNED_PATH)), seen["received"]
    from rclpy.serialization import deserialize_message

    scene = deserialize_message(seen["scene_bytes"], T.TOPICS[T.SCENE][1])  # the CDR as recorded
    assert any(k.ns == "mars" for k in scene.markers)
