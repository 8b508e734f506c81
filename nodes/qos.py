"""QoS of the graph's own state topics (gait_state, com_state), publishers and subscribers alike.

Reliable, keep-last 20, and *transient local*: DDS matches endpoints asymmetrically, so a node that starts
(or is respawned) a moment after its source has already published would otherwise lose those first samples
for good; with transient-local durability a late reader gets the last few. Sensor inputs use the standard
sensor-data QoS; ``fall_risk`` has its own (reliable, with a deadline) in the stability node. ``/tf_static``
is read with tf2_ros' static-listener QoS (``TF_STATIC_QOS``). The com_estimator's acknowledgements of the
camera messages it consumed (``~/consumed``) are reliable and transient local like the state topics
(``ACK_QOS``), deeper: a replay that matches a moment late still gets every one it waits for.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

# tf2_ros' StaticListenerQoS (transient local, reliable, keep last 100), which a TransformListener uses: a late
# subscriber still gets every publisher's latched message.
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)

# the com_estimator's ~/consumed: a lockstep replay has at most a few camera messages per topic unacknowledged
ACK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
