"""QoS by meaning (telemetry best effort; commands reliable; plan and decision latched)."""
from rclpy.duration import Duration
from rclpy.qos import (
                      DurabilityPolicy,
                      HistoryPolicy,
                      LivelinessPolicy,
                      QoSProfile,
                      ReliabilityPolicy,
)

# A publisher of latched plans asserts liveliness automatically; its subscribers learn within the
# lease that it is gone (killed) or hung (stopped): the loss of the replanner becomes visible.
LIVELINESS_LEASE_S = 1.0

LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
# The detector and the recorder must not miss IMU/state samples on localhost: reliable, deep.
STREAM = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
COMMAND = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
# the plan topic: latched, and its publisher (the replanner) asserts liveliness
PLAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST,
                      liveliness=LivelinessPolicy.AUTOMATIC, liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
