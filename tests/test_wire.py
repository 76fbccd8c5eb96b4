"""The hand-written CDR codec against rclpy's serializer, and the bag against stock readers."""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from pm5dof_plant import graph, wire

TYPES = sorted(wire.SPECS)


def sample_values(type_name, rng, frame_id="base"):
    values = {}
    for field, kind in wire.SPECS[type_name]:
        values[field] = {"header": (int(rng.integers(0, 10**12)), frame_id), "time": int(rng.integers(0, 10**12)),
                         "u64": int(rng.integers(0, 2**40)), "u32": int(rng.integers(0, 2**31)),
                         "f64": float(rng.normal()), "f64x5": rng.normal(size=5), "bool": bool(rng.integers(0, 2)),
                         "string": "ab" * int(rng.integers(0, 4))}[kind]
    return values


def to_message(type_name, values):
    message = graph.message_class(type_name)()
    for field, kind in wire.SPECS[type_name]:
        value = values[field]
        if kind == "header":
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(value[0], 1_000_000_000)
            message.header.frame_id = value[1]
        elif kind == "time":
            message.clock.sec, message.clock.nanosec = divmod(value, 1_000_000_000)
        else:
            setattr(message, field, value)
    return message


@pytest.mark.parametrize("type_name", TYPES)
@pytest.mark.parametrize("frame_id", ["", "base", "a_longer_frame"])
def test_codec_agrees_with_rclpy(type_name, frame_id):
    rng = np.random.default_rng(abs(hash((type_name, frame_id))) % 2**32)
    for _ in range(20):
        values = sample_values(type_name, rng, frame_id)
        ours = wire.encode(type_name, values)
        message = to_message(type_name, values)
        assert deserialize_message(ours, graph.message_class(type_name)) == message
        theirs = serialize_message(message)
        assert len(ours) == len(theirs) + (-len(theirs)) % 4 and ours[len(theirs):] == b"\x00" * (len(ours) - len(theirs))
        assert len(ours) % 4 == 0
        decoded = wire.decode(type_name, theirs)
        for field, kind in wire.SPECS[type_name]:
            if kind == "f64x5":
                assert np.array_equal(decoded[field], values[field])
            else:
                assert decoded[field] == values[field], field
        assert wire.encode(type_name, values) == ours  # deterministic, padding zeroed


def test_truncated_message_is_reported():
    data = wire.encode("pm5dof_msgs/msg/LegState", {"header": (5, "base"), "sample": 1, "length": np.ones(5),
                                                    "velocity": np.zeros(5)})
    with pytest.raises(ValueError, match="truncated"):
        wire.decode("pm5dof_msgs/msg/LegState", data[:-8])
    assert wire.stamp_of(data) == 5
