"""QoS by meaning (telemetry best effort; commands reliable; plan and decision latched)."""
from rclpy.duration import Duration
from rclpy.qos import (
                      DurabilityPolicy,
                      HistoryPolicy,
                      LivelinessPolicy,
                      QoSProfile,
                      ReliabilityPolicy,
)

# The plan publisher's liveliness: its subscribers learn within the lease that the replanner is
# gone (killed) or stopped. Across processes AUTOMATIC (asserted by DDS's own threads) does it.
# For a subscriber in the same process, AUTOMATIC was measured to lapse 1 s after each plan
# (Fast DDS renews it for remote readers only), so in one process the replanner offers
# MANUAL_BY_TOPIC and asserts it from a timer. Subscribers request AUTOMATIC, which both satisfy.
# (A timer-asserted lease across processes was measured to lapse spuriously under load: the
# Python executor then misses a 0.25 s tick by 0.75 s.)
LIVELINESS_LEASE_S = 1.0
LIVELINESS_ASSERT_S = 0.25  # the replanner's assertion period, a quarter of the lease

LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# The detector and the recorder must not miss IMU/state samples on localhost: reliable, deep.
STREAM = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)  # tf2_ros's broadcaster's
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# the replanner's intake of the latched fault events: a reader queue of one would let any other
# writer's event displace the detector's before it is taken (each is then checked, see intake.py);
# 20 000 holds a flood of 5000 a second for 4 s, so the detector's declaration waits behind the
# junk that came before it instead of being dropped (the detector repeats it besides)
FAULT_INTAKE = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# the plan topic: latched, and its publisher (the replanner) asserts liveliness
PLAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST,
                      liveliness=LivelinessPolicy.AUTOMATIC, liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
PLAN_QOS_HEARTBEAT = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST,
                                liveliness=LivelinessPolicy.MANUAL_BY_TOPIC, liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
