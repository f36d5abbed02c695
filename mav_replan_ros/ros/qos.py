"""QoS by meaning (telemetry best effort; commands reliable; plan and decision latched)."""
from rclpy.duration import Duration
from rclpy.qos import (
                      DurabilityPolicy,
                      HistoryPolicy,
                      LivelinessPolicy,
                      QoSProfile,
                      ReliabilityPolicy,
)

# The replanner asserts its plan publisher's liveliness from a timer (MANUAL_BY_TOPIC); its
# subscribers learn within the lease that it is gone (killed), stopped, or its executor stuck.
# (AUTOMATIC was measured to lapse 1 s after each plan for a subscriber in the same process:
# Fast DDS renews it for remote readers only.)
LIVELINESS_LEASE_S = 1.0
LIVELINESS_ASSERT_S = 0.25  # the replanner's assertion period, a quarter of the lease

LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# The detector and the recorder must not miss IMU/state samples on localhost: reliable, deep.
STREAM = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# the plan topic: latched, and its publisher (the replanner) asserts liveliness
PLAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST,
                      liveliness=LivelinessPolicy.MANUAL_BY_TOPIC, liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
