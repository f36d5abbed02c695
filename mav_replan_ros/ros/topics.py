"""Every topic of the graph: name -> (type name, message class, QoS)."""
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import TransitionEvent
from mav_replan_msgs.msg import (
    FaultEvent,
    FaultInjection,
    OrbitDecision,
    OrbitState,
    Plan,
    VehicleState,
)
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from .qos import COMMAND, LATCHED, PLAN_QOS, STREAM, TF_QOS

CLOCK = "/clock"
STATE = "/mav/state"  # the vehicle as flown (truth): detector, recorder, monitor
NAV_STATE = "/mav/nav_state"  # the same with the navigation error: what the replanner plans from
IMU = "/mav/imu"
INJECT = "/mav/inject_fault"
FAULT = "/mav/fault"
PLAN = "/mav/plan"
DECISION = "/mav/decision"
ACHIEVED = "/mav/achieved_orbit"
TF = "/tf"  # the vehicle's body frame in the inertial one, once a simulator tick (conversions.INERTIAL_FRAME, BODY_FRAME)
ODOM = "/mav/odom"  # nav_msgs/Odometry of the vehicle (truth), beside /mav/state, for rviz and Foxglove
DIAGNOSTICS = "/diagnostics"
# the 3D view (ros/nodes/scene.py), frame "mci" in metres: see config/foxglove/mav_replan.json
PLANNED_PATH = "/mav/viz/planned_path"  # the plan in force, flown from its initial state: a new one per plan
FLOWN_PATH = "/mav/viz/flown_path"  # the truth track so far, decimated
SCENE = "/mav/viz/scene"  # Mars, the target orbit, the decided orbit, the fault point
# each managed node's lifecycle transitions (ros/managed.py), as rclpy publishes them
MANAGED_NODES = ("mav_recorder", "mav_fault_detector", "mav_replanner", "mav_simulator")  # in the launch's activation order
TRANSITION_EVENTS = tuple(f"/{n}/transition_event" for n in MANAGED_NODES)

TOPICS = {
    CLOCK: ("rosgraph_msgs/msg/Clock", Clock, STREAM),
    STATE: ("mav_replan_msgs/msg/VehicleState", VehicleState, STREAM),
    NAV_STATE: ("mav_replan_msgs/msg/VehicleState", VehicleState, STREAM),
    IMU: ("sensor_msgs/msg/Imu", Imu, STREAM),
    INJECT: ("mav_replan_msgs/msg/FaultInjection", FaultInjection, LATCHED),  # a late-matching simulator still gets it
    FAULT: ("mav_replan_msgs/msg/FaultEvent", FaultEvent, LATCHED),  # once per fault: late-matching subscribers get it too
    PLAN: ("mav_replan_msgs/msg/Plan", Plan, PLAN_QOS),
    DECISION: ("mav_replan_msgs/msg/OrbitDecision", OrbitDecision, LATCHED),
    ACHIEVED: ("mav_replan_msgs/msg/OrbitState", OrbitState, LATCHED),
    TF: ("tf2_msgs/msg/TFMessage", TFMessage, TF_QOS),
    ODOM: ("nav_msgs/msg/Odometry", Odometry, STREAM),
    DIAGNOSTICS: ("diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray, COMMAND),
    PLANNED_PATH: ("nav_msgs/msg/Path", Path, LATCHED),
    FLOWN_PATH: ("nav_msgs/msg/Path", Path, LATCHED),
    SCENE: ("visualization_msgs/msg/MarkerArray", MarkerArray, LATCHED),
} | {t: ("lifecycle_msgs/msg/TransitionEvent", TransitionEvent, COMMAND) for t in TRANSITION_EVENTS}
