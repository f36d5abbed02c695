"""QoS by meaning: telemetry subscribed best effort, commands reliable, plan and decision latched.

- Telemetry (``/clock``, the states, the IMU): the graph publishes it reliable (``STREAM``) and
  subscribes best effort (``TELEMETRY_IN``, deep). A best-effort subscription matches a
  best-effort publisher (a ``SensorDataQoS`` IMU driver) and a reliable one; a reliable
  subscription would not match the former. Measured in the graph test (``test_namespaces.py``:
  two vehicles at once on 2 loaded cores, each on its lockstep clock, about 270 samples per wall
  second each; the recorders are not in the pace): subscribed best effort to the graph's reliable
  publishers on localhost, the detector lost 0 of 6757 state and IMU samples, the two recorders
  0 of 6764 and 0 of 6803 (gaps in the states' sequence and states without their IMU sample).
- Commands and fault injection: reliable, volatile (``COMMAND``) or latched.
- The plan and the decision: reliable and transient-local, depth 1 (``LATCHED``, ``PLAN_QOS``),
  so a late subscriber gets the latest.

:func:`rosbag2_profiles` writes profiles as rosbag2 records a channel's ``offered_qos_profiles``.
"""

import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

# The plan publisher's liveliness: its subscribers learn within the lease that the replanner is
# gone (killed) or stopped. Across processes AUTOMATIC (asserted by DDS's own threads) does it.
# For a subscriber in the same process, AUTOMATIC was measured to lapse 1 s after each plan
# (Fast DDS renews it for remote readers only), so in one process the replanner offers
# MANUAL_BY_TOPIC and asserts it from a timer. Subscribers request AUTOMATIC, which both satisfy.
# (A timer-asserted lease across processes was measured to lapse spuriously under load: the
# Python executor then misses a 0.25 s tick by 0.75 s.)
LIVELINESS_LEASE_S = 1.0
LIVELINESS_ASSERT_S = 0.25  # the replanner's assertion period, a quarter of the lease

LATEST = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# the telemetry's publishers: reliable and deep, so a reliable subscriber of a user's misses nothing
STREAM = QoSProfile(
    depth=2000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# what the telemetry's subscribers ask for: best effort (matches any publisher), as deep as STREAM
TELEMETRY_IN = QoSProfile(
    depth=2000,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
COMMAND = QoSProfile(
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
# /diagnostics: reliable and 100 deep. The launcher records every status; with a queue of 10 it
# lost one of the replanner's (a node reports 20 times a wall second at rtf 20, and its executor
# falls half a second behind on 2 loaded cores)
DIAGNOSTICS_QOS = QoSProfile(
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)
TF_QOS = QoSProfile(
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
)  # tf2_ros's broadcaster's
LATCHED = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# the launch's record of the plans and decisions (its monitor): latched like the topics, and deep,
# so that none is displaced before it is taken (at the topics' depth of 1, behind a fault flood, an
# outsider's C displaces the fault's decision B, and the verdict would judge the flight against A)
RECORD_IN = QoSProfile(
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# the replanner's intake of the latched fault events: a reader queue of one would let any other
# writer's event displace the detector's before it is taken (each is then checked, see intake.py);
# a deep queue makes the detector's declaration wait behind a flood in arrival order (20 000 deep:
# a 4 s flood at 5000 a second took longer to drain than the fault's plan may wait). 100 keeps only
# the newest: the detector repeats its declaration every repeat_s, so a repeat lands in it
FAULT_INTAKE = QoSProfile(
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
)
# the plan topic: latched, and its publisher (the replanner) asserts liveliness
PLAN_QOS = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
)
PLAN_QOS_HEARTBEAT = QoSProfile(
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
    history=HistoryPolicy.KEEP_LAST,
    liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
    liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S),
)


def _duration(d: Duration) -> dict:
    ns = int(d.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def rosbag2_profiles(profiles) -> str:
    """``profiles`` (rclpy QoSProfiles) as rosbag2's ``offered_qos_profiles``: a YAML list of
    mappings with the policies as rmw's enum integers and durations as sec/nsec, the form
    rosbag2 reads from an MCAP file that carries no bag metadata of its own (a zero duration is
    rmw's "unspecified")."""
    rows = [
        {
            "history": int(p.history),
            "depth": int(p.depth),
            "reliability": int(p.reliability),
            "durability": int(p.durability),
            "deadline": _duration(p.deadline),
            "lifespan": _duration(p.lifespan),
            "liveliness": int(p.liveliness),
            "liveliness_lease_duration": _duration(p.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(p.avoid_ros_namespace_conventions),
        }
        for p in profiles
    ]
    return yaml.safe_dump(rows, sort_keys=False)
