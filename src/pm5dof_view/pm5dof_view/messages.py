"""The scene's markers as ``visualization_msgs/MarkerArray`` (rclpy's message classes and serializer: a nested
type, which ``pm5dof_graph.codec`` does not write) and a frame's tracking error (``pm5dof_msgs/TrackingError``)."""
from __future__ import annotations

from pm5dof_graph import codec
from pm5dof_graph.messages import FRAME  # the frame of every message of the graph

from .frames import Frame

TRACKING_ERROR = "pm5dof_msgs/msg/TrackingError"


def marker_array(markers, stamp_ns: int, frame_id: str = FRAME):
    """A MarkerArray message of ``markers`` (``scene.Marker``), each stamped ``stamp_ns`` in ``frame_id``."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    array = MarkerArray()
    for spec in markers:
        marker = Marker()
        marker.header.stamp.sec, marker.header.stamp.nanosec = seconds, nanoseconds
        marker.header.frame_id = frame_id
        marker.ns, marker.id, marker.type, marker.action = spec.ns, spec.id, spec.type, Marker.ADD
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = spec.position
        (marker.pose.orientation.x, marker.pose.orientation.y, marker.pose.orientation.z,
         marker.pose.orientation.w) = spec.orientation
        marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in spec.scale)
        marker.color = ColorRGBA(r=spec.color[0], g=spec.color[1], b=spec.color[2], a=spec.color[3])
        marker.points = [Point(x=p[0], y=p[1], z=p[2]) for p in spec.points]
        marker.text = spec.text
        marker.frame_locked = False
        array.markers.append(marker)
    return array


def scene_bytes(frame: Frame) -> bytes:
    """The CDR bytes of a frame's MarkerArray."""
    from rclpy.serialization import serialize_message

    return serialize_message(marker_array(frame.markers, frame.stamp_ns))


def tracking_error_bytes(frame: Frame) -> bytes:
    """The CDR bytes of a frame's TrackingError (a frame with its reference)."""
    return codec.encode(TRACKING_ERROR, {"header": (frame.stamp_ns, FRAME), "sample": frame.sample,
                                         "error": frame.error, "position_error": frame.position_error,
                                         "controller": frame.controller})
