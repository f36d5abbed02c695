"""Every topic of the graph: name -> (type name, message class, the QoS its publisher offers).

Names are relative (``mav/state``): a node resolves them in its namespace, so the graph runs
under any ``__ns`` (``ros/names.py``); at the root they are ``/mav/...``. ``/clock`` and
``/diagnostics`` are absolute. What a subscriber asks for is :func:`subscription_qos`: telemetry
best effort (it matches best-effort and reliable publishers alike), the rest as offered.
A recorded name maps back to its topic with :func:`topic_of`."""

import functools

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import TransitionEvent
from mav_replan_msgs.msg import FaultEvent, FaultInjection, Lockstep, OrbitDecision, OrbitState, Plan, VehicleState
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from . import names
from .qos import COMMAND, DIAGNOSTICS_QOS, LATCHED, PLAN_QOS, STREAM, TELEMETRY_IN, TF_QOS

CLOCK = "/clock"  # absolute (use_sim_time reads it); a namespaced launch remaps it below its namespace
STATE = "mav/state"  # the vehicle as flown (truth): detector, recorder, monitor
NAV_STATE = "mav/nav_state"  # the same with the navigation error: what the replanner plans from
IMU = "mav/imu"
INJECT = "mav/inject_fault"
FAULT = "mav/fault"
PLAN = "mav/plan"
DECISION = "mav/decision"
ACHIEVED = "mav/achieved_orbit"
# absolute, as tf2 listeners read it: the body frame in the inertial one, once a simulator tick
# (conversions.INERTIAL_FRAME, BODY_FRAME; a namespace prefixes the body frame)
TF = "/tf"
ODOM = "mav/odom"  # nav_msgs/Odometry of the vehicle (truth), beside mav/state, for rviz and Foxglove
DIAGNOSTICS = "/diagnostics"  # absolute: what diagnostics aggregators read; a status names its node (diag_name)
# the 3D view (ros/nodes/scene.py), frame "mci" in metres: see config/foxglove/mav_replan.json
PLANNED_PATH = "mav/viz/planned_path"  # the plan in force, flown from its initial state: a new one per plan
FLOWN_PATH = "mav/viz/flown_path"  # the truth track so far, decimated
SCENE = "mav/viz/scene"  # Mars, the target orbit, the decided orbit, the fault point
# a lockstep graph's pacing (runtime/lockstep.py): the detector's and the replanner's word
LOCKSTEP_DETECTOR = "mav/lockstep/detector"
LOCKSTEP_REPLANNER = "mav/lockstep/replanner"
LOCKSTEP_SIMULATOR = "mav/lockstep/simulator"  # where each chunk the simulator flew ends
# each managed node's lifecycle transitions (ros/managed.py), as rclpy publishes them
MANAGED_NODES = (
    "mav_recorder",
    "mav_fault_detector",
    "mav_replanner",
    "mav_simulator",
)  # in the launch's activation order
TRANSITION_EVENTS = tuple(f"{n}/transition_event" for n in MANAGED_NODES)

TOPICS = {
    CLOCK: ("rosgraph_msgs/msg/Clock", Clock, STREAM),
    STATE: ("mav_replan_msgs/msg/VehicleState", VehicleState, STREAM),
    NAV_STATE: ("mav_replan_msgs/msg/VehicleState", VehicleState, STREAM),
    IMU: ("sensor_msgs/msg/Imu", Imu, STREAM),
    INJECT: ("mav_replan_msgs/msg/FaultInjection", FaultInjection, LATCHED),  # a late-matching simulator still gets it
    FAULT: (
        "mav_replan_msgs/msg/FaultEvent",
        FaultEvent,
        LATCHED,
    ),  # once per fault: late-matching subscribers get it too
    PLAN: ("mav_replan_msgs/msg/Plan", Plan, PLAN_QOS),
    DECISION: ("mav_replan_msgs/msg/OrbitDecision", OrbitDecision, LATCHED),
    ACHIEVED: ("mav_replan_msgs/msg/OrbitState", OrbitState, LATCHED),
    TF: ("tf2_msgs/msg/TFMessage", TFMessage, TF_QOS),
    ODOM: ("nav_msgs/msg/Odometry", Odometry, STREAM),
    DIAGNOSTICS: ("diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray, DIAGNOSTICS_QOS),
    PLANNED_PATH: ("nav_msgs/msg/Path", Path, LATCHED),
    FLOWN_PATH: ("nav_msgs/msg/Path", Path, LATCHED),
    SCENE: ("visualization_msgs/msg/MarkerArray", MarkerArray, LATCHED),
    LOCKSTEP_DETECTOR: ("mav_replan_msgs/msg/Lockstep", Lockstep, COMMAND),
    LOCKSTEP_REPLANNER: ("mav_replan_msgs/msg/Lockstep", Lockstep, COMMAND),
    LOCKSTEP_SIMULATOR: ("mav_replan_msgs/msg/Lockstep", Lockstep, COMMAND),
} | {t: ("lifecycle_msgs/msg/TransitionEvent", TransitionEvent, COMMAND) for t in TRANSITION_EVENTS}

# the streams a subscriber takes best effort: a best-effort subscription matches a SensorDataQoS
# publisher (a reliable one does not) and the graph's own reliable publishers too (qos.py)
TELEMETRY = (CLOCK, STATE, NAV_STATE, IMU)


def subscription_qos(topic: str):
    """The QoS a subscriber of ``topic`` asks for: telemetry best effort and deep, the rest (commands,
    latched plans and decisions) as the graph's publisher offers it."""
    return TELEMETRY_IN if topic in TELEMETRY else TOPICS[topic][2]


@functools.lru_cache(maxsize=1024)
def topic_of(recorded: str) -> tuple[str, str] | None:
    """(namespace, topic) of a fully qualified topic name as recorded (``/veh1/mav/state`` ->
    ``("/veh1", STATE)``; ``/veh1/clock``, the namespace's remapped clock, -> ``("/veh1", CLOCK)``);
    None for a topic not of the graph."""
    absolute = tuple(t for t in TOPICS if t.startswith("/"))
    return names.split(recorded, tuple(t for t in TOPICS if not t.startswith("/")), absolute)


def diag_name(node) -> str:
    """The name a node's diagnostic status carries: its fully qualified name without the leading
    '/' (``mav_replanner`` at the root, ``veh1/mav_replanner`` under ``/veh1``)."""
    return node.get_fully_qualified_name().lstrip("/")


def key(recorded: str) -> str | None:
    """The topic (a key of :data:`TOPICS`) a recorded name is, in whatever namespace; None for none."""
    found = topic_of(recorded)
    return None if found is None else found[1]
