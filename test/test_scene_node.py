"""The scene node's fault point (ros/nodes/scene.py): only the run's detector's declarations are
drawn, and the detector's repeats of one (50 a second of wall time) redraw nothing."""

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")


from mav_replan_ros.ros import topics as T
from mav_replan_ros.ros.provenance import key_file, new_key, sign

DETECTOR = "/mav_fault_detector"


def _event(onset_s: float, eta: float):
    m = T.TOPICS[T.FAULT][1]()
    m.detection_time_s, m.estimated_fault_time_s, m.estimated_eta, m.stage, m.sequence = 37.0, onset_s, eta, 1, 1
    return m


def test_an_unsigned_event_is_refused_and_a_repeat_redraws_nothing(ctx, monkeypatch):
    from mav_replan_ros.ros.nodes.scene import SceneNode

    key = new_key()
    with key_file(key) as path:
        node = SceneNode(context=ctx, key_file=str(path))
    drawn = []
    monkeypatch.setattr(node, "_publish_scene", lambda: drawn.append(node.fault))
    try:
        node.on_fault(_event(35.0, 0.9))  # an outsider's, unsigned
        assert node.fault is None and node.counters["faults_refused"] == 1 and drawn == []
        genuine = sign(_event(36.78, 0.2412), key.encode(), DETECTOR)
        node.on_fault(genuine)
        node.on_fault(sign(_event(36.78, 0.2412), key.encode(), DETECTOR))  # its repeat
        assert drawn == [(36.78, 0.2412)] and node.fault_onset == 36.78
        node.on_fault(sign(_event(36.78, 0.26), key.encode(), DETECTOR))  # a re-declaration moves it
        assert drawn == [(36.78, 0.2412), (36.78, 0.26)] and node.fault_onset == 36.78
    finally:
        node.destroy_node()
