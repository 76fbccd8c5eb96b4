"""The machine in 3D: the markers of one display frame, computed from the model (no ROS).

Every point is the model's (``Mechanism.attachment_points``, the expressions the leg lengths come from, eqs. A1,
A2, 6), never separate geometry: the legs are cylinders from B_i to P_i, so each cylinder's length is the leg
length L_i of the pose it draws. One frame holds, in the base frame (``FRAME``; z up, the base plane z = 0, the
end-effector below it, docs/model.md):

- ``base``: the base plate (radius R1) and ``base_joints``, a sphere at each B_i;
- ``legs``: the SPR limb (leg 1, orange) and the four SPU legs (blue), truth's pose;
- ``platform``: the end-effector from o' to p' (radius R2), ``platform_joints`` at each P_i, ``tool``: the spindle
  below o' (o' is the point q positions, the bottom centre of the end-effector);
- ``estimate``: the estimator's pose as a ghost (its legs as lines, its platform; red when flagged invalid);
- ``path_ahead``: the reference's o' over the next seconds (the reference messages themselves, which the
  trajectory node publishes ahead of need);
- ``path_travelled``: truth's o' at the frames of the last ``trail`` seconds;
- ``label``: the time and the law in use.

A marker is a plain ``Marker`` here; ``pm5dof_view.messages`` makes ``visualization_msgs/MarkerArray`` of them.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

CYLINDER, LINE_STRIP, LINE_LIST, SPHERE_LIST, SPHERE, TEXT = 3, 4, 5, 7, 2, 9  # visualization_msgs/Marker types
LEG_DIAMETER = 0.035  # m
JOINT_DIAMETER = 0.045
TOOL_LENGTH, TOOL_DIAMETER = 0.08, 0.02
COLOURS = {  # r, g, b, a
    "base": (0.55, 0.57, 0.6, 0.55), "joint": (0.2, 0.2, 0.22, 1.0), "spr": (0.95, 0.55, 0.1, 1.0),
    "spu": (0.2, 0.45, 0.85, 1.0), "platform": (0.75, 0.75, 0.78, 1.0), "tool": (0.85, 0.15, 0.15, 1.0),
    "estimate": (0.1, 0.8, 0.3, 0.45), "invalid": (0.95, 0.1, 0.1, 0.6), "ahead": (0.95, 0.8, 0.1, 1.0),
    "travelled": (0.1, 0.75, 0.9, 1.0), "label": (1.0, 1.0, 1.0, 1.0),
}


@dataclass
class Marker:
    """One marker: what ``visualization_msgs/Marker`` holds that the scene uses (action ADD, no lifetime)."""

    ns: str
    id: int
    type: int
    scale: tuple  # its size, as each type reads it (a line's width in x, a text's height in z)
    color: tuple  # r, g, b, a
    position: tuple = (0.0, 0.0, 0.0)  # the identity pose: a marker of points draws them in the base frame
    orientation: tuple = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w
    points: list = field(default_factory=list)  # (x, y, z) each
    text: str = ""


def quaternion_z_to(direction) -> tuple:
    """The unit quaternion (x, y, z, w) turning the z axis onto ``direction`` (the shortest turn)."""
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    w = 1.0 + d[2]
    if w < 1e-12:  # pointing down -z: a half turn about x
        return (1.0, 0.0, 0.0, 0.0)
    q = np.array([-d[1], d[0], 0.0, w])  # cross(z, d), 1 + z.d
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def rotate_z(quaternion) -> np.ndarray:
    """The z axis turned by ``quaternion`` (x, y, z, w): the third column of its rotation matrix."""
    x, y, z, w = quaternion
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def cylinder(ns: str, id_: int, start, end, diameter: float, color) -> Marker:
    """A cylinder from ``start`` to ``end``: centred between them, its z axis along them, as long as they are
    apart (Marker CYLINDER: scale.z is its height)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    axis = end - start
    return Marker(ns, id_, CYLINDER, (diameter, diameter, float(np.linalg.norm(axis))), color,
                  position=tuple(float(v) for v in (start + end) / 2), orientation=quaternion_z_to(axis))


def cylinder_ends(marker: Marker) -> tuple[np.ndarray, np.ndarray]:
    """The two end points of a cylinder marker (the inverse of ``cylinder``)."""
    half = rotate_z(marker.orientation) * marker.scale[2] / 2
    centre = np.asarray(marker.position)
    return centre - half, centre + half


def _points(array) -> list:
    return [tuple(float(v) for v in row) for row in np.asarray(array, dtype=float).reshape(-1, 3)]


class Scene:
    """The display frames of one run: the mechanism and the path travelled so far (the frames' own: a scene
    rebuilt from a bag equals the live one at the same frames). ``trail_frames``: how many frames it keeps."""

    def __init__(self, mechanism, trail_frames: int):
        self.mechanism = mechanism
        self.travelled: deque = deque(maxlen=max(2, trail_frames))
        self.base = self._base()

    def _base(self) -> list[Marker]:
        base, _, _, _ = self.mechanism.attachment_points(np.array([0.0, 0.0, -0.65, 0.0, 0.0]))  # B_i: any pose
        plate = cylinder("base", 0, (0, 0, 0.0), (0, 0, 0.02), 2.3 * self.mechanism.parameters.R1, COLOURS["base"])
        joints = Marker("base_joints", 0, SPHERE_LIST, scale=(JOINT_DIAMETER,) * 3, color=COLOURS["joint"],
                        points=_points(base))
        return [plate, joints]

    def machine(self, q, ns_legs: str = "legs", ns_platform: str = "platform") -> list[Marker]:
        """The legs, the platform, its joints and the tool at pose ``q``."""
        base, platform, top, rotation = self.mechanism.attachment_points(q)
        origin = np.asarray(q, dtype=float)[:3]
        markers = [cylinder(ns_legs, i + 1, base[i], platform[i], LEG_DIAMETER,
                            COLOURS["spr"] if i == 0 else COLOURS["spu"]) for i in range(5)]
        markers.append(cylinder(ns_platform, 0, origin, top, 2 * self.mechanism.parameters.R2, COLOURS["platform"]))
        markers.append(Marker("platform_joints", 0, SPHERE_LIST, scale=(0.6 * JOINT_DIAMETER,) * 3,
                              color=COLOURS["joint"], points=_points(platform)))
        markers.append(cylinder("tool", 0, origin - rotation[:, 2] * TOOL_LENGTH, origin, TOOL_DIAMETER,
                                COLOURS["tool"]))
        return markers

    def ghost(self, q, valid: bool) -> list[Marker]:
        """The estimate's pose: its legs as lines from B_i to its P_i and its platform, translucent."""
        base, platform, top, _ = self.mechanism.attachment_points(q)
        colour = COLOURS["estimate"] if valid else COLOURS["invalid"]
        legs = Marker("estimate", 1, LINE_LIST, scale=(0.012, 0, 0), color=colour,
                      points=_points(np.stack([base, platform], axis=1)))
        origin = np.asarray(q, dtype=float)[:3]
        return [legs, cylinder("estimate", 0, origin, top, 2 * self.mechanism.parameters.R2 + 0.01, colour)]

    def frame(self, t: float, truth_q, estimate_q=None, estimate_valid: bool = True, law: str = "",
              ahead=()) -> list[Marker]:
        """Every marker of the frame at time ``t`` (s) with truth at ``truth_q``, the estimate at ``estimate_q``
        (or none yet) and the reference poses ``ahead`` (the path ahead, from now on); the path travelled grows by
        truth's o'."""
        truth_q = np.asarray(truth_q, dtype=float)
        self.travelled.append(tuple(float(v) for v in truth_q[:3]))
        markers = [*self.base, *self.machine(truth_q)]
        if estimate_q is not None and np.all(np.isfinite(estimate_q)):
            markers += self.ghost(np.asarray(estimate_q, dtype=float), estimate_valid)
        if len(ahead):
            markers.append(Marker("path_ahead", 0, LINE_STRIP, scale=(0.004, 0, 0), color=COLOURS["ahead"],
                                  points=_points(np.asarray(ahead, dtype=float)[:, :3])))
        markers.append(Marker("path_travelled", 0, LINE_STRIP, scale=(0.004, 0, 0), color=COLOURS["travelled"],
                              points=list(self.travelled)))
        markers.append(Marker("label", 0, TEXT, position=(0.0, 0.0, 0.12), scale=(0, 0, 0.05),
                              color=COLOURS["label"], text=f"t = {t:.3f} s   {law}".rstrip()))
        return markers
