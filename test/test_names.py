"""Names and namespaces, QoS as recorded: namespace rules (against rclpy's own validator), where a
relative topic lands, recorded names mapped back, the launch's remappings, rosbag2's
``offered_qos_profiles`` and the Foxglove layout of a namespaced graph. No DDS."""

import json

import pytest
import yaml

from mav_replan_ros.cli.main import main
from mav_replan_ros.core.errors import InputError
from mav_replan_ros.ros.names import ROOT, check_namespace, remap_args, resolve, token

pytest.importorskip("rclpy")
pytest.importorskip("mav_replan_msgs")


@pytest.mark.parametrize(
    "given, full",
    [("veh1", "/veh1"), ("/veh1", "/veh1"), ("fleet/veh_2", "/fleet/veh_2"), ("", "/"), ("/", "/"), ("_a", "/_a")],
)
def test_a_namespace_is_made_absolute(given, full):
    from rclpy.validate_namespace import validate_namespace

    assert check_namespace(given) == full
    assert validate_namespace(full)  # rclpy agrees


@pytest.mark.parametrize(
    "given, why",
    [
        ("1veh", "starts with a digit"),
        ("veh-1", "other than letters"),
        ("veh 1", "other than letters"),
        ("veh1/", "must not end with '/'"),
        ("a//b", "empty token"),
        ("~veh", "other than letters"),
        ("veh/2nd", "starts with a digit"),
        ("v" * 201, "longer than"),
    ],
)
def test_a_bad_namespace_is_one_line(given, why):
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    with pytest.raises(InputError) as exc:
        check_namespace(given)
    assert why in str(exc.value) and "\n" not in str(exc.value)
    if len(given) < 200:  # rclpy refuses it too
        with pytest.raises(InvalidNamespaceException):
            validate_namespace("/" + given.lstrip("/"))


def test_launch_refuses_a_bad_namespace_with_one_line_before_starting(capsys):
    assert main(["launch", "--namespace", "2fast", "--scenario", "nofault"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mav-replan: error: namespace '2fast'") and "\n" not in err and "Traceback" not in err


def test_relative_topics_land_in_the_namespace_and_absolute_ones_stay():
    from mav_replan_ros.ros import topics as T

    assert resolve(T.STATE) == "/mav/state" and resolve(T.STATE, "/veh1") == "/veh1/mav/state"
    assert resolve(T.CLOCK, "/veh1") == "/clock" and resolve(T.DIAGNOSTICS, "/veh1") == "/diagnostics"
    assert resolve(T.TF, "/veh1") == "/tf"  # one tree for every vehicle: a namespace prefixes the body frame instead
    assert all(
        not t.startswith("/") for t in T.TOPICS if t not in (T.CLOCK, T.DIAGNOSTICS, T.TF)
    )  # every other topic is relative
    assert remap_args(ROOT) == [] and remap_args("/veh1") == ["-r", "__ns:=/veh1", "-r", "/clock:=/veh1/clock"]
    assert token("/fleet/veh1") == "fleet-veh1" and token(ROOT) == ""


def test_recorded_names_map_back_to_their_topics():
    from mav_replan_ros.ros import topics as T

    for ns in ("/", "/veh1", "/fleet/veh_2"):
        for t in T.TOPICS:
            recorded = resolve(t, ns)
            assert T.topic_of(recorded) == ((ns, t) if not t.startswith("/") else ("/", t)), recorded
    assert T.topic_of("/veh1/clock") == ("/veh1", T.CLOCK)  # a namespaced launch's clock
    assert T.key("/veh1/mav_replanner/transition_event") == "mav_replanner/transition_event"
    assert T.topic_of("/chatter") is None and T.topic_of("/veh-1/mav/state") is None


def test_subscribers_take_telemetry_best_effort_and_the_rest_as_offered():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from mav_replan_ros.ros import topics as T

    for t in (T.CLOCK, T.STATE, T.NAV_STATE, T.IMU):
        q = T.subscription_qos(t)
        assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.depth >= 2000
        assert (
            T.TOPICS[t][2].reliability == ReliabilityPolicy.RELIABLE
        )  # published reliable: a reliable subscriber of a user's matches too
    for t in (T.PLAN, T.DECISION):
        q = T.subscription_qos(t)
        assert (q.reliability, q.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)


def test_offered_qos_profiles_are_rosbag2s_yaml():
    from mav_replan_ros.ros import topics as T
    from mav_replan_ros.ros.qos import rosbag2_profiles

    (plan,) = yaml.safe_load(rosbag2_profiles([T.TOPICS[T.PLAN][2]]))
    assert list(plan) == [
        "history",
        "depth",
        "reliability",
        "durability",
        "deadline",
        "lifespan",
        "liveliness",
        "liveliness_lease_duration",
        "avoid_ros_namespace_conventions",
    ]
    # rmw's enums: KEEP_LAST 1; RELIABLE 1; TRANSIENT_LOCAL 1; AUTOMATIC 1
    assert (plan["history"], plan["depth"], plan["reliability"], plan["durability"], plan["liveliness"]) == (
        1,
        1,
        1,
        1,
        1,
    )
    assert plan["liveliness_lease_duration"] == {"sec": 1, "nsec": 0} and plan["deadline"] == {"sec": 0, "nsec": 0}
    (state,) = yaml.safe_load(rosbag2_profiles([T.TOPICS[T.STATE][2]]))
    assert (state["reliability"], state["durability"], state["depth"]) == (1, 2, 2000)  # VOLATILE 2


def test_the_layout_of_a_namespaced_graph_names_its_topics():
    from mav_replan_ros.ros.foxglove_live import layout_for

    root, ns = layout_for(ROOT), layout_for("/veh1")
    assert '"/mav/state' in root and '"/mav/' not in ns and '"/veh1/mav/state.altitude_m"' in ns
    assert '"/diagnostics"' in ns  # shared by every vehicle
    assert json.loads(ns)["configById"].keys() == json.loads(root)["configById"].keys()
