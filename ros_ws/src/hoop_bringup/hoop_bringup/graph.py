"""The ROS graph contract of SPEC §6: topic names and types, and the QoS to use on them.

QoS: every publisher of these topics offers PUBLISHER_QOS (reliable, volatile, keep last
1000). The recorder subscribes with RECORDER_QOS (reliable, volatile, keep last 10000):
a reliable subscription does not match a best-effort publisher, so no publisher of a
recorded topic may be best effort, ``/clock`` included. Keep-last with deep histories
rather than keep-all: a reliable keep-all writer blocks when a reader lags, which would
stall the simulation; with 1000 samples on the writer and 10000 on the reader side, the
recorder can fall behind by seconds of the full §6 traffic before anything is lost.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

TOPICS: dict[str, str] = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/pole/joint_states": "sensor_msgs/msg/JointState",
    "/hoop/pose_truth": "geometry_msgs/msg/PoseStamped",
    "/pole/pose_truth": "geometry_msgs/msg/PoseStamped",
    "/hoop/contact_state_truth": "sensor_msgs/msg/JointState",
    "/pole/wrist_wrench": "geometry_msgs/msg/WrenchStamped",
    "/hoop/pose_estimate": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/hoop/contact_state": "sensor_msgs/msg/JointState",
    "/pole/effort_cmd": "sensor_msgs/msg/JointState",
    "/arm/effort_cmd": "sensor_msgs/msg/JointState",
    "/hoop/markers": "visualization_msgs/msg/MarkerArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}

PUBLISHER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

RECORDER_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
