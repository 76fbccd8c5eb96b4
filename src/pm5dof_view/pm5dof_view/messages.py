"""The scene's markers as ``visualization_msgs/MarkerArray`` CDR (a nested type, which ``pm5dof_graph.codec``'s
layouts do not cover) and a frame's tracking error (``pm5dof_msgs/TrackingError``, by the codec)."""
from __future__ import annotations

import struct

from pm5dof_graph import codec
from pm5dof_graph.messages import FRAME  # the frame of every message of the graph

from .frames import Frame

TRACKING_ERROR = "pm5dof_msgs/msg/TrackingError"


_TIME = struct.Struct("<iI")
_MARKER_FIXED = struct.Struct("<iii")  # id, type, action
_POSE_SCALE = struct.Struct("<10d")  # position, orientation (x, y, z, w), scale
_COLOUR = struct.Struct("<4f")
_LIFETIME_LOCKED = struct.Struct("<iIB")  # lifetime (sec, nanosec), frame_locked


def marker_array_bytes(markers, stamp_ns: int, frame_id: str = FRAME) -> bytes:
    """The CDR bytes of a ``visualization_msgs/MarkerArray`` of ``markers`` (``scene.Marker``), each stamped
    ``stamp_ns`` in ``frame_id``, action ADD, no lifetime: the bytes rclpy's serializer writes for that message
    (padding zeroed, padded to 4 as Fast DDS sends it; ``tests/view/test_scene.py`` checks them against it),
    written field by field as ``pm5dof_graph.codec`` writes the flat types: a frame costs the scene node tens of
    microseconds instead of the milliseconds of building rclpy's message objects."""
    out = bytearray(codec.ENCAPSULATION)

    def align(size: int) -> None:
        out.extend(b"\x00" * ((-(len(out) - 4)) % size))

    def u32(value: int) -> None:
        align(4)
        out.extend(struct.pack("<I", value))

    def string(text: str) -> None:
        raw = text.encode("utf-8") + b"\x00"
        u32(len(raw))
        out.extend(raw)

    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    u32(len(markers))
    for marker in markers:
        align(4)
        out.extend(_TIME.pack(seconds, nanoseconds))
        string(frame_id)
        string(marker.ns)
        align(4)
        out.extend(_MARKER_FIXED.pack(marker.id, marker.type, 0))
        align(8)
        out.extend(_POSE_SCALE.pack(*marker.position, *marker.orientation, *marker.scale))
        out.extend(_COLOUR.pack(*marker.color))
        out.extend(_LIFETIME_LOCKED.pack(0, 0, 0))
        u32(len(marker.points))
        if marker.points:
            align(8)
            out.extend(struct.pack(f"<{3 * len(marker.points)}d", *(v for point in marker.points for v in point)))
        u32(0)  # colors
        string("")  # texture_resource
        align(4)
        out.extend(_TIME.pack(0, 0))  # texture: header, format, data
        string("")
        string("")
        u32(0)
        u32(0)  # uv_coordinates
        string(marker.text)
        string("")  # mesh_resource
        string("")  # mesh_file: filename, data
        u32(0)
        out.append(0)  # mesh_use_embedded_materials
    out.extend(b"\x00" * ((-len(out)) % 4))
    return bytes(out)


def scene_bytes(frame: Frame) -> bytes:
    """The CDR bytes of a frame's MarkerArray."""
    return marker_array_bytes(frame.markers, frame.stamp_ns)


def tracking_error_bytes(frame: Frame) -> bytes:
    """The CDR bytes of a frame's TrackingError (a frame with its reference)."""
    return codec.encode(TRACKING_ERROR, {"header": (frame.stamp_ns, FRAME), "sample": frame.sample,
                                         "error": frame.error, "position_error": frame.position_error,
                                         "controller": frame.controller})
