"""The hand-written CDR codec against rclpy's serializer, and the bag against stock readers."""
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from pm5dof_graph import codec
from pm5dof_graph.topics import READY, TOPICS, message_class

TYPES = sorted({type_name for _, type_name in TOPICS.values()
                if codec.has_layout(type_name)} | {READY[1]})  # not the scene's MarkerArray: tests/view


def sample_values(type_name, rng, frame_id="base"):
    values = {}
    sequence_length = int(rng.integers(1, 7))
    for field, kind in codec.layout(type_name):
        values[field] = {"header": (int(rng.integers(0, 10**12)), frame_id), "time": int(rng.integers(0, 10**12)),
                         "u64": int(rng.integers(0, 2**40)), "u32": int(rng.integers(0, 2**31)),
                         "u8": int(rng.integers(0, 256)),
                         "f64": float(rng.normal()), "f64x5": rng.normal(size=5), "bool": bool(rng.integers(0, 2)),
                         "string": "ab" * int(rng.integers(0, 4)),
                         # sequences of 1 to 6: rclpy's serializer leaves buffer slack after an empty double sequence
                         # (its bytes are longer; both read alike), which the length check below would not allow
                         "string[]": tuple(f"leg{i}" * int(rng.integers(1, 3)) for i in range(sequence_length)),
                         "f64[]": rng.normal(size=sequence_length)}[kind]
    return values


def to_message(type_name, values):
    message = message_class(type_name)()
    for field, kind in codec.layout(type_name):
        value = values[field]
        if kind == "header":
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(value[0], 1_000_000_000)
            message.header.frame_id = value[1]
        elif kind == "time":
            message.clock.sec, message.clock.nanosec = divmod(value, 1_000_000_000)
        else:
            setattr(message, field, list(value) if kind == "string[]" else value)
    return message


@pytest.mark.parametrize("type_name", TYPES)
@pytest.mark.parametrize("frame_id", ["", "base", "a_longer_frame"])
def test_codec_agrees_with_rclpy(type_name, frame_id):
    rng = np.random.default_rng(abs(hash((type_name, frame_id))) % 2**32)
    for _ in range(20):
        values = sample_values(type_name, rng, frame_id)
        ours = codec.encode(type_name, values)
        message = to_message(type_name, values)
        assert deserialize_message(ours, message_class(type_name)) == message
        theirs = serialize_message(message)
        assert len(ours) == len(theirs) + (-len(theirs)) % 4
        assert ours[len(theirs):] == b"\x00" * (len(ours) - len(theirs))
        assert len(ours) % 4 == 0
        decoded = codec.decode(type_name, theirs)
        for field, kind in codec.layout(type_name):
            if kind in ("f64x5", "f64[]"):
                assert np.array_equal(decoded[field], values[field])
            else:
                assert decoded[field] == values[field], field
        assert codec.encode(type_name, values) == ours  # deterministic, padding zeroed


def test_truncated_message_is_reported():
    data = codec.encode("pm5dof_msgs/msg/LegState", {"header": (5, "base"), "sample": 1, "length": np.ones(5),
                                                    "velocity": np.zeros(5)})
    with pytest.raises(ValueError, match="truncated"):
        codec.decode("pm5dof_msgs/msg/LegState", data[:-8])
    assert codec.stamp_of(data) == 5
