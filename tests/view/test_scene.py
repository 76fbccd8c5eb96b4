"""The 3D scene and the live view's pieces without processes: the markers against the model, the MarkerArray bytes
against rclpy's serializer, a frame's tracking error against the signal, the shipped Foxglove layout."""
import json

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from pm5dof_graph import codec
from pm5dof_graph.params import config_path
from pm5dof_graph.topics import TOPICS, resolve
from pm5dof_plant.model import Mechanism
from pm5dof_trajectory.signals import load_signal
from pm5dof_view import scene as scene_module
from pm5dof_view.bridge_node import parameter_name, split_parameter_name
from pm5dof_view.frames import Frames
from pm5dof_view.layout import layout_json
from pm5dof_view.messages import marker_array_bytes
from pm5dof_view.scene import CYLINDER, Scene, cylinder_ends, quaternion_z_to, rotate_z

MECHANISM = Mechanism.from_config()
TRAIL = 91  # frames of the path travelled: config/view.yaml's 3 s at 30 Hz, and one


def poses(count, seed=3):
    rng = np.random.default_rng(seed)
    low, high = np.array([-0.15, -0.15, -0.8, -0.34, -0.34]), np.array([0.15, 0.15, -0.5, 0.34, 0.34])
    return low + (high - low) * rng.random((count, 5))


def legs(markers, ns="legs"):
    return sorted((m for m in markers if m.ns == ns and m.type == CYLINDER), key=lambda m: m.id)


def test_the_leg_cylinders_run_between_the_models_attachment_points_and_are_as_long_as_the_legs():
    """Each leg cylinder's two ends are B_i and P_i of the model's inverse kinematics (eqs. A1, A2, 6), its length
    is L_i = |P_i - B_i| of ``leg_lengths``: the drawing has no geometry of its own."""
    scene = Scene(MECHANISM, TRAIL)
    for q in poses(25):
        base, platform, top, rotation = MECHANISM.attachment_points(q)
        drawn = legs(scene.frame(0.0, q))
        assert [m.id for m in drawn] == [1, 2, 3, 4, 5]
        lengths = np.array([m.scale[2] for m in drawn])
        assert np.allclose(lengths, MECHANISM.leg_lengths(q), rtol=0, atol=1e-12)
        for i, marker in enumerate(drawn):
            start, end = cylinder_ends(marker)
            assert np.allclose(start, base[i], atol=1e-12) and np.allclose(end, platform[i], atol=1e-12)
        assert np.allclose(np.linalg.norm(platform[:3] - q[:3], axis=1), MECHANISM.parameters.R2, atol=1e-12)
        assert np.allclose(top, q[:3] + rotation[:, 2] * MECHANISM.parameters.H, atol=1e-12)
        assert np.allclose(np.linalg.norm(platform - base, axis=1), MECHANISM.leg_lengths(q), atol=1e-12)


def test_a_cylinders_quaternion_turns_z_onto_its_axis():
    rng = np.random.default_rng(7)
    for direction in [*rng.normal(size=(50, 3)), (0, 0, 1.0), (0, 0, -1.0), (1e-9, 0, -1.0)]:
        quaternion = quaternion_z_to(direction)
        assert np.isclose(np.linalg.norm(quaternion), 1.0)
        unit = np.asarray(direction) / np.linalg.norm(direction)
        assert np.allclose(rotate_z(quaternion), unit, atol=1e-9)


def test_the_estimate_is_drawn_beside_truth_and_red_when_flagged():
    scene = Scene(MECHANISM, TRAIL)
    q = poses(1)[0]
    off = q + np.array([0.002, 0, 0, 0, 0])
    markers = scene.frame(0.0, q, off, True)
    ghost = next(m for m in markers if m.ns == "estimate" and m.type == scene_module.LINE_LIST)
    base, platform, _, _ = MECHANISM.attachment_points(off)
    assert np.allclose(np.array(ghost.points), np.stack([base, platform], axis=1).reshape(-1, 3))
    assert ghost.color == scene_module.COLOURS["estimate"]
    flagged = scene.frame(0.0, q, off, False)
    assert next(m for m in flagged if m.ns == "estimate").color == scene_module.COLOURS["invalid"]
    assert not [m for m in scene.frame(0.0, q, None) if m.ns == "estimate"]


def oracle(markers, stamp_ns, frame_id="base"):
    """The same MarkerArray built with rclpy's message classes (the serializer's input)."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    array = MarkerArray()
    seconds, nanoseconds = divmod(stamp_ns, 10**9)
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
        array.markers.append(marker)
    return array


@pytest.mark.parametrize("frame_id", ["base", "", "a_longer_frame"])
def test_the_marker_array_bytes_are_rclpys_message(frame_id):
    """The hand-written MarkerArray CDR decodes, by rclpy, to the message rclpy serializes from the same markers
    (its padding bytes are rclpy's uninitialised memory, so equal messages, not equal bytes), is as long (padded to
    4), and decodes by mcap_ros2 (what Foxglove-compatible tools read) to the same numbers."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    from visualization_msgs.msg import MarkerArray

    from pm5dof_bag.schemas import schema_text

    schema = Schema(id=1, name="visualization_msgs/msg/MarkerArray", encoding="ros2msg",
                    data=schema_text("visualization_msgs/msg/MarkerArray").encode())
    decode = DecoderFactory().decoder_for("cdr", schema)
    scene = Scene(MECHANISM, trail_frames=5)
    for k, q in enumerate(poses(6)):
        markers = scene.frame(k * 0.033, q, q + 0.001, k % 2 == 0, "pd" * k, ahead=poses(k + 1, seed=k))
        stamp = 33_000_000 * k + 1_000_000_000 * k
        ours = marker_array_bytes(markers, stamp, frame_id)
        theirs = serialize_message(oracle(markers, stamp, frame_id))
        assert deserialize_message(ours, MarkerArray) == deserialize_message(theirs, MarkerArray)
        assert len(ours) == len(theirs) + (-len(theirs)) % 4 and len(ours) % 4 == 0
        decoded = decode(ours)
        assert [m.ns for m in decoded.markers] == [m.ns for m in markers]
        for got, spec in zip(decoded.markers, markers, strict=True):
            assert (got.pose.position.x, got.pose.position.y, got.pose.position.z) == spec.position
            assert got.scale.z == spec.scale[2] and got.text == spec.text and got.header.frame_id == frame_id
            assert [(p.x, p.y, p.z) for p in got.points] == list(spec.points)
        assert codec.stamp_of(ours, codec.stamp_offset("visualization_msgs/msg/MarkerArray")) == stamp


def test_a_frames_tracking_error_is_the_reference_minus_truth_and_its_path_ahead_is_the_signal():
    """The frame of sample k: error = q_d(k T) - q with q_d the signal the trajectory node evaluates (so equal to
    the reference message of sample k), the path ahead the signal's o' over the next second, ending at the run's
    end."""
    signal = load_signal("control")
    frames = Frames(MECHANISM, signal, 0.001, ahead=1.0, path_points=11, trail_frames=TRAIL, duration=2.5)
    q = poses(1)[0]
    frame = frames.make(1234, 1_234_000_000, q, None, True, "feedforward")
    reference, _, _ = signal.evaluate(1234 * 0.001)
    assert np.array_equal(frame.error, reference - q)
    assert frame.position_error == pytest.approx(np.linalg.norm((reference - q)[:3]), abs=0)
    ahead = next(m for m in frame.markers if m.ns == "path_ahead")
    expected, _, _ = signal.evaluate_many(np.linspace(1.234, 2.234, 11))
    assert np.allclose(np.array(ahead.points), expected[:, :3], atol=0)
    late = frames.make(2400, 2_400_000_000, q)
    end = np.array(next(m for m in late.markers if m.ns == "path_ahead").points)[-1]
    assert np.allclose(end, signal.evaluate(2.5)[0][:3])
    label = next(m for m in frame.markers if m.ns == "label")
    assert label.text == "t = 1.234 s   feedforward"


def test_without_the_runs_duration_the_path_ahead_is_the_next_seconds():
    signal = load_signal("control")
    frames = Frames(MECHANISM, signal, 0.001, ahead=0.5, path_points=6, trail_frames=TRAIL)
    frame = frames.make(7000, 7_000_000_000, poses(1)[0])
    ahead = next(m for m in frame.markers if m.ns == "path_ahead")
    expected, _, _ = signal.evaluate_many(np.linspace(7.0, 7.5, 6))
    assert np.allclose(np.array(ahead.points), expected[:, :3], atol=0)


@pytest.mark.parametrize("trail_frames, kept", [(3, 3), (1, 2)])  # a line of two points at least
def test_the_path_travelled_keeps_the_last_frames_only(trail_frames, kept):
    scene = Scene(MECHANISM, trail_frames=trail_frames)
    for q in poses(5):
        markers = scene.frame(0.0, q)
    travelled = next(m for m in markers if m.ns == "path_travelled")
    assert np.allclose(np.array(travelled.points), poses(5)[-kept:, :3])


def test_the_shipped_layout_is_what_the_layout_module_writes_and_names_the_graphs_topics():
    """config/foxglove/pm5dof.json is ``python -m pm5dof_view.layout``'s output (Foxglove's own layout classes),
    and every topic path it names is a topic of the table (a renamed topic would leave a panel empty)."""
    shipped = config_path("foxglove/pm5dof.json").read_text()
    assert shipped == layout_json(), "regenerate it: python -m pm5dof_view.layout"
    text = json.dumps(json.loads(shipped))
    topics = {resolve(name) for name in TOPICS}
    named = {word.split(".")[0] for word in text.replace('"', " ").split() if word.startswith("/pm5dof/")}
    assert named and named <= topics, named - topics
    assert {resolve("scene"), resolve("tracking_error"), resolve("plant_input"), resolve("command"),
            resolve("diagnostics")} <= named
    assert '"panelType": "ThreeDee"' in shipped and '"panelType": "Parameters"' in shipped


def test_a_protocol_parameter_name_is_the_node_and_its_parameter():
    assert parameter_name("/pm5dof", "controller", "controller") == "/pm5dof/controller.controller"
    assert split_parameter_name("/pm5dof", "/pm5dof/controller.laws.pid.ki") == ("controller", "laws.pid.ki")
    assert split_parameter_name("/cell2/", "/cell2/controller.kp") == ("controller", "kp")
    assert split_parameter_name("/pm5dof", "/other/controller.kp") is None
    assert split_parameter_name("/pm5dof", "/pm5dof/controller") is None


def test_the_marker_types_are_visualization_msgs_own():
    from visualization_msgs.msg import Marker as RosMarker

    assert (scene_module.CYLINDER, scene_module.LINE_STRIP, scene_module.LINE_LIST, scene_module.SPHERE_LIST,
            scene_module.SPHERE, scene_module.TEXT) == (RosMarker.CYLINDER, RosMarker.LINE_STRIP, RosMarker.LINE_LIST,
                                                        RosMarker.SPHERE_LIST, RosMarker.SPHERE,
                                                        RosMarker.TEXT_VIEW_FACING)


def test_every_marker_of_a_frame_is_its_part_of_the_machine_at_the_machines_scale():
    """Each marker a user sees in a frame, against the model and against the others: the base plate under the
    base joints at B_i, the legs B_i to P_i (the SPR limb apart in colour), the platform o' to p' with its joints
    at P_i on its rim, the tool under o' along the platform's axis, the estimate's ghost around truth's platform,
    the paths, the label over the base; thinner parts than the platform, lines thinner than the legs, colours
    that are colours and tell the parts apart. Nothing else, nothing twice."""
    from pm5dof_view.scene import LINE_LIST, LINE_STRIP, SPHERE_LIST, TEXT

    scene = Scene(MECHANISM, trail_frames=4)
    q, ahead = poses(1)[0], poses(3, seed=5)
    estimate = q + np.array([0.003, 0.0, 0.0, 0.0, 0.0])
    markers = scene.frame(1.5, q, estimate, True, "pd", ahead)
    by = {(m.ns, m.id): m for m in markers}
    assert len(by) == len(markers) and sorted(by) == sorted(
        [("base", 0), ("base_joints", 0), *(("legs", i) for i in range(1, 6)), ("platform", 0),
         ("platform_joints", 0), ("tool", 0), ("estimate", 0), ("estimate", 1), ("path_ahead", 0),
         ("path_travelled", 0), ("label", 0)])
    kinds = {"base": CYLINDER, "base_joints": SPHERE_LIST, "legs": CYLINDER, "platform": CYLINDER,
             "platform_joints": SPHERE_LIST, "tool": CYLINDER, "path_ahead": LINE_STRIP, "path_travelled": LINE_STRIP,
             "label": TEXT}
    for (ns, id_), marker in by.items():
        assert marker.type == kinds.get(ns, LINE_LIST if id_ == 1 else CYLINDER), (ns, id_)
        if marker.points:  # drawn in the base frame: the marker's own pose is the identity
            assert marker.position == (0.0, 0.0, 0.0) and marker.orientation == (0.0, 0.0, 0.0, 1.0), ns
    flagged = scene.frame(1.5, q, estimate, False, "pd", ahead)
    for marker in [*markers, *flagged]:
        assert all(0.0 <= channel <= 1.0 for channel in marker.color) and marker.color[3] > 0, (marker.ns,
                                                                                                marker.color)
    assert {m.color for m in flagged if m.ns == "estimate"}.isdisjoint(m.color for m in markers if m.ns != "label")
    p = MECHANISM.parameters
    base, platform, top, rotation = MECHANISM.attachment_points(q)
    plate_start, plate_end = cylinder_ends(by["base", 0])
    assert np.allclose(plate_start, 0) and 0 < plate_end[2] <= 0.05 and np.allclose(plate_end[:2], 0)
    assert 2 * p.R1 < by["base", 0].scale[0] == by["base", 0].scale[1] < 3 * p.R1  # B_i on the plate
    assert np.allclose(by["base_joints", 0].points, base) and np.allclose(by["platform_joints", 0].points, platform)
    start, end = cylinder_ends(by["platform", 0])
    assert np.allclose(start, q[:3]) and np.allclose(end, top)
    assert by["platform", 0].scale[0] == by["platform", 0].scale[1] == 2 * p.R2  # P_i on its rim
    tool_start, tool_end = cylinder_ends(by["tool", 0])
    assert np.allclose(tool_end, q[:3]) and np.allclose(tool_end - tool_start, rotation[:, 2] * by["tool", 0].scale[2])
    assert 0 < by["tool", 0].scale[2] < p.H
    leg_width = by["legs", 1].scale[0]
    joint_width = by["base_joints", 0].scale[0]
    assert {m.scale[0] for ns_id, m in by.items() if ns_id[0] == "legs"} == {leg_width}
    assert 0 < leg_width < joint_width < 2 * p.R2 and 0 < by["platform_joints", 0].scale[0] < joint_width
    assert 0 < by["tool", 0].scale[0] < 2 * p.R2
    colours = {i: by["legs", i].color for i in range(1, 6)}
    assert colours[1] == scene_module.COLOURS["spr"] and {colours[i] for i in range(2, 6)} == {
        scene_module.COLOURS["spu"]} and colours[1] != colours[2]  # the SPR limb (leg 1) apart
    assert len({by[part].color for part in (("base", 0), ("platform", 0), ("tool", 0), ("legs", 1), ("legs", 2),
                                             ("path_ahead", 0), ("path_travelled", 0))}) == 7
    ghost_start, ghost_end = cylinder_ends(by["estimate", 0])
    estimated = MECHANISM.attachment_points(estimate)
    assert np.allclose(ghost_start, estimate[:3]) and np.allclose(ghost_end, estimated[2])
    assert 2 * p.R2 < by["estimate", 0].scale[0] < 2 * p.R2 + 0.05  # around truth's platform, so both show
    for line in (by["estimate", 1], by["path_ahead", 0], by["path_travelled", 0]):
        assert 0 < line.scale[0] < leg_width, line.ns
    assert np.allclose(by["path_ahead", 0].points, ahead[:, :3])
    assert np.allclose(by["path_travelled", 0].points, [q[:3]])
    label = by["label", 0]
    assert label.text == "t = 1.500 s   pd" and 0 < label.scale[2] < p.R1
    assert np.linalg.norm(label.position[:2]) < p.R1 and 0 < label.position[2] < p.R1  # over the base


def test_a_frames_tracking_error_message_is_rclpys_and_holds_the_frame():
    """The TrackingError bytes deserialise with rclpy into the frame's sample, stamp, error, position error and
    law, in the scene's frame."""
    from pm5dof_msgs.msg import TrackingError
    from pm5dof_view.messages import FRAME, tracking_error_bytes

    frames = Frames(MECHANISM, load_signal("control"), 0.001, ahead=1.0, path_points=5, trail_frames=TRAIL)
    frame = frames.make(4321, 4_321_000_007, poses(1)[0], None, True, "computed_torque")
    message = deserialize_message(tracking_error_bytes(frame), TrackingError)
    assert (message.header.stamp.sec, message.header.stamp.nanosec, message.header.frame_id) == (4, 321_000_007, FRAME)
    assert message.sample == 4321 and message.controller == "computed_torque"
    assert np.array_equal(np.array(message.error), frame.error) and message.position_error == frame.position_error
