"""The ROS graph contract of SPEC §6, in one place: topic names and types, the frame,
and the QoS to use on them. Every node, the recorder, the replayer and the tests take
them from here.

QoS: every publisher of these topics offers GRAPH_QOS (reliable, volatile, keep last
1000); node subscriptions use the same profile (reliable, so that lockstep loses no
command; deep, so that a slow callback does not drop samples). The recorder subscribes
with RECORDER_QOS (reliable, volatile, keep last 10000): a reliable subscription does not
match a best-effort publisher, so no publisher of a recorded topic may be best effort,
``/clock`` included. Keep-last with deep histories rather than keep-all: a reliable
keep-all writer blocks when a reader lags, which would stall the simulation; with 1000
samples on the writer and 10000 on the reader side, the recorder can fall behind by
seconds of the full §6 traffic before anything is lost.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

WORLD_FRAME = "world"

CLOCK = "/clock"
POLE_JOINT_STATES = "/pole/joint_states"
HOOP_POSE_TRUTH = "/hoop/pose_truth"
POLE_POSE_TRUTH = "/pole/pose_truth"
HOOP_CONTACT_STATE_TRUTH = "/hoop/contact_state_truth"
HOOP_POSE_ESTIMATE = "/hoop/pose_estimate"
HOOP_CONTACT_STATE = "/hoop/contact_state"
POLE_EFFORT_CMD = "/pole/effort_cmd"
ARM_EFFORT_CMD = "/arm/effort_cmd"
POLE_WRIST_WRENCH = "/pole/wrist_wrench"
HOOP_MARKERS = "/hoop/markers"
DIAGNOSTICS = "/diagnostics"

# Every topic of the graph and its type (SPEC §6; /pole/pose_truth beside it for the
# vision node and the logs).
TOPICS: dict[str, str] = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    POLE_JOINT_STATES: "sensor_msgs/msg/JointState",
    HOOP_POSE_TRUTH: "geometry_msgs/msg/PoseStamped",
    POLE_POSE_TRUTH: "geometry_msgs/msg/PoseStamped",
    HOOP_CONTACT_STATE_TRUTH: "sensor_msgs/msg/JointState",
    POLE_WRIST_WRENCH: "geometry_msgs/msg/WrenchStamped",
    HOOP_POSE_ESTIMATE: "geometry_msgs/msg/PoseWithCovarianceStamped",
    HOOP_CONTACT_STATE: "sensor_msgs/msg/JointState",
    POLE_EFFORT_CMD: "sensor_msgs/msg/JointState",
    ARM_EFFORT_CMD: "sensor_msgs/msg/JointState",
    HOOP_MARKERS: "visualization_msgs/msg/MarkerArray",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}

GRAPH_QOS = QoSProfile(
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
