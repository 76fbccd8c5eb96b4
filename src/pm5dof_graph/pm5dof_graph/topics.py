"""The one topic table of the graph, its QoS profiles and the message classes.

Topic names are relative: each node resolves them in its namespace (``/pm5dof`` by default, ``scripts/run.sh
--namespace /cell2`` for a second graph in the same ROS domain), so ``leg_state`` is ``/pm5dof/leg_state``.
``/clock`` is absolute, as ROS's use of simulated time needs.
"""
from __future__ import annotations

from functools import lru_cache

DEFAULT_NAMESPACE = "/pm5dof"
COORDINATES = ("x", "y", "z", "alpha", "beta")  # the task coordinates q, in the order of every message

TOPICS = {
    # name: (topic relative to the node namespace, ROS type)
    "reference": ("reference", "pm5dof_msgs/msg/TaskReference"),
    "leg_state": ("leg_state", "pm5dof_msgs/msg/LegState"),
    "estimate": ("estimate", "pm5dof_msgs/msg/TaskState"),
    "truth": ("truth", "pm5dof_msgs/msg/TaskState"),
    "command": ("command", "pm5dof_msgs/msg/LegForce"),
    "plant_input": ("plant_input", "pm5dof_msgs/msg/PlantInput"),
    "diagnostics": ("diagnostics", "pm5dof_msgs/msg/PlantDiagnostics"),
    "clock": ("/clock", "rosgraph_msgs/msg/Clock"),
    "scene": ("scene", "visualization_msgs/msg/MarkerArray"),  # the machine in 3D, at the display rate
    "tracking_error": ("tracking_error", "pm5dof_msgs/msg/TrackingError"),  # at the display rate
    # the legs as every ROS tool knows them (ros2_control's joint state broadcaster): leg1..leg5, position the
    # measured length, velocity the measured rate, effort the force applied over the sample
    "joint_states": ("joint_states", "sensor_msgs/msg/JointState"),
    # a run that takes jobs (--signal hold): each job's events, its program with them (pm5dof_trajectory.jobs)
    "jobs": ("jobs", "pm5dof_msgs/msg/JobEvent"),
}
JOB_ACTION = ("job", "pm5dof_msgs/action/Job")  # the trajectory node's action server, in the run's namespace
READY = ("ready", "std_msgs/msg/String")  # the start handshake (pm5dof_graph.handshake)
RECORDED = tuple(TOPICS)  # the recorder writes every topic of the graph
PER_SAMPLE = ("reference", "leg_state", "estimate", "truth", "command", "plant_input", "clock",
              "joint_states")  # one per sample
LATCHED = frozenset({"diagnostics"})  # transient local: a late joiner gets the last reports (every other: volatile)


def durability(name: str) -> str:
    """The durability of a table entry's QoS, as rosbag2 writes it (``transient_local`` or ``volatile``)."""
    return "transient_local" if name in LATCHED else "volatile"



def topic_name(name: str) -> str:
    """The topic of a table entry as a node declares it (relative, or absolute for ``/clock``)."""
    return TOPICS[name][0]


def type_name(name: str) -> str:
    return TOPICS[name][1]


def resolve(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """The absolute topic of a table entry in ``namespace`` (as a bag records it)."""
    topic = topic_name(name)
    if topic.startswith("/"):
        return topic
    return namespace.rstrip("/") + "/" + topic


def check_namespace(namespace: str) -> str | None:
    """None if ``namespace`` is a valid absolute ROS namespace, else what is wrong with it."""
    if not namespace.startswith("/"):
        return f"namespace {namespace!r} must start with '/' (e.g. /cell2)"
    parts = namespace.strip("/").split("/") if namespace != "/" else []
    for part in parts:
        if not part or not (part[0].isalpha() or part[0] == "_") or not all(c.isalnum() or c == "_" for c in part):
            return (f"namespace {namespace!r}: each part must start with a letter or '_' and hold only letters, "
                    "digits and '_'")
    return None


@lru_cache(maxsize=None)
def message_class(type_name: str):
    """The Python class of a ROS type name like ``pm5dof_msgs/msg/LegState``."""
    package, _, name = type_name.split("/")
    module = __import__(f"{package}.msg", fromlist=[name])
    return getattr(module, name)


@lru_cache(maxsize=None)
def qos_profiles():
    """(stream, newest, latched) QoS profiles (rclpy imported here, not at module import)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    # Streams: reliable, and deep enough that a reader lagging by seconds loses nothing (the recorder; the FK
    # node while a law that does not wait for it lets the plant run ahead). Measured: best effort on the loop
    # was no faster here and would need a resend path.
    stream = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
    # Realtime mode: the loop's readers keep only the newest sample (a late one is worth nothing).
    newest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
    # Latched: the last messages reach late joiners (the handshake, diagnostics).
    latched = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return stream, newest, latched


def qos_for(name: str):
    """The QoS a table entry is published and read with: latched for ``LATCHED``, a reliable stream otherwise."""
    stream, _, latched = qos_profiles()
    return latched if name in LATCHED else stream


def stream_qos():
    return qos_profiles()[0]


def newest_qos():
    return qos_profiles()[1]


def latched_qos():
    return qos_profiles()[2]
