"""CDR encoding and decoding of the pm5dof messages, without building ROS message objects.

The 1 kHz loop publishes pre-serialized bytes and subscribes raw (docs/rclpy-rates: the cheapest path in
rclpy). This module writes exactly the bytes the ROS 2 CDR serializer writes (XCDR1 little-endian,
encapsulation ``00 01 00 00``, each primitive aligned to its size from the start of the payload), except that
padding bytes are zero (rclpy leaves them uninitialised), so equal messages give equal bytes, and the payload is
padded to a multiple of 4 bytes, as Fast DDS pads it when it sends a message between processes (delivered
within a process it is not): so a message is recorded with the same bytes whichever way it travelled.
``tests/test_wire.py`` checks both directions against ``rclpy.serialization``.

A message is described by a tuple of (field, kind) with kinds ``header``, ``u64``, ``u32``, ``f64``, ``f64x5``,
``bool``, ``string``, ``time``. Values are a dict; ``header`` takes ``(stamp_ns, frame_id)``.
"""
from __future__ import annotations

import struct

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"

SPECS = {
    "pm5dof_msgs/msg/TaskReference": (("header", "header"), ("sample", "u64"), ("q", "f64x5"), ("qd", "f64x5"),
                                      ("qdd", "f64x5")),
    "pm5dof_msgs/msg/TaskState": (("header", "header"), ("sample", "u64"), ("q", "f64x5"), ("qd", "f64x5"),
                                  ("gamma", "f64"), ("source", "string"), ("valid", "bool"), ("iterations", "u32")),
    "pm5dof_msgs/msg/LegState": (("header", "header"), ("sample", "u64"), ("length", "f64x5"), ("velocity", "f64x5")),
    "pm5dof_msgs/msg/LegForce": (("header", "header"), ("sample", "u64"), ("force", "f64x5"), ("controller", "string")),
    "pm5dof_msgs/msg/PlantInput": (("header", "header"), ("sample", "u64"), ("force", "f64x5"), ("friction", "f64x5"),
                                   ("disturbance", "f64x5"), ("command_rejected", "bool")),
    "pm5dof_msgs/msg/PlantDiagnostics": (("header", "header"), ("sample", "u64"), ("mode", "string"), ("samples", "u64"),
                                         ("late_commands", "u64"), ("missing_commands", "u64"),
                                         ("rejected_commands", "u64"), ("status", "string")),
    "rosgraph_msgs/msg/Clock": (("clock", "time"),),
    "std_msgs/msg/String": (("data", "string"),),
}

_SIZES = {"u64": 8, "u32": 4, "f64": 8, "f64x5": 8, "bool": 1}
_FORMATS = {"u64": "<Q", "u32": "<I", "f64": "<d", "bool": "<?"}


def _pad(offset: int, alignment: int) -> int:
    return (-offset) % alignment


def _encode_generic(type_name: str, values: dict) -> bytes:
    """The CDR bytes of one message of ``type_name`` with the given field values (field by field)."""
    out = bytearray(ENCAPSULATION)
    offset = 0  # relative to the payload start, as CDR alignment is

    def put(data: bytes, alignment: int):
        nonlocal offset
        padding = _pad(offset, alignment)
        out.extend(b"\x00" * padding)
        out.extend(data)
        offset += padding + len(data)

    def put_string(text: str):
        raw = text.encode("utf-8") + b"\x00"
        put(struct.pack("<I", len(raw)), 4)
        put(raw, 1)

    def put_time(stamp_ns: int):
        seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
        put(struct.pack("<iI", seconds, nanoseconds), 4)

    for field, kind in SPECS[type_name]:
        value = values[field]
        if kind == "header":
            stamp_ns, frame_id = value
            put_time(stamp_ns)
            put_string(frame_id)
        elif kind == "time":
            put_time(value)
        elif kind == "string":
            put_string(value)
        elif kind == "f64x5":
            array = np.asarray(value, dtype="<f8")
            if array.shape != (5,):
                raise ValueError(f"{type_name}.{field} needs 5 numbers, got shape {array.shape}")
            put(array.tobytes(), 8)
        else:
            put(struct.pack(_FORMATS[kind], value), _SIZES[kind])
    out.extend(b"\x00" * _pad(len(out), 4))
    return bytes(out)


def _decode_generic(type_name: str, data: bytes) -> dict:
    """The field values of one CDR-encoded message, field by field."""
    if data[:2] != b"\x00\x01":
        raise ValueError(f"{type_name}: not little-endian CDR (encapsulation {bytes(data[:4]).hex()})")
    view = memoryview(data)[4:]
    offset = 0
    values = {}

    def take(size: int, alignment: int) -> memoryview:
        nonlocal offset
        offset += _pad(offset, alignment)
        chunk = view[offset:offset + size]
        if len(chunk) != size:
            raise ValueError(f"{type_name}: message truncated at byte {offset + 4}")
        offset += size
        return chunk

    def take_string() -> str:
        (length,) = struct.unpack("<I", take(4, 4))
        raw = take(length, 1)
        return bytes(raw[:-1]).decode("utf-8")

    def take_time() -> int:
        seconds, nanoseconds = struct.unpack("<iI", take(8, 4))
        return seconds * 1_000_000_000 + nanoseconds

    for field, kind in SPECS[type_name]:
        if kind == "header":
            stamp = take_time()
            values[field] = (stamp, take_string())
        elif kind == "time":
            values[field] = take_time()
        elif kind == "string":
            values[field] = take_string()
        elif kind == "f64x5":
            values[field] = np.frombuffer(take(40, 8), dtype="<f8").copy()
        else:
            (values[field],) = struct.unpack(_FORMATS[kind], take(_SIZES[kind], _SIZES[kind]))
    return values


def stamp_of(data: bytes) -> int:
    """The header stamp (ns) of any pm5dof message, or the time of a Clock, read straight from the bytes."""
    seconds, nanoseconds = struct.unpack_from("<iI", data, 4)
    return seconds * 1_000_000_000 + nanoseconds


# ----------------------------------------------------------------------------- fast paths
# After the header (or from the start), the fields up to the first string have fixed offsets once the
# header's length is known: one precompiled struct reads or writes them all. The rest (strings and what
# follows them) goes field by field. Plans are cached per (type, payload offset after the header).
_CODES = {"u64": "Q", "u32": "I", "f64": "d", "bool": "?"}
_PLANS: dict = {}


def _plan(type_name: str, offset: int):
    key = (type_name, offset)
    plan = _PLANS.get(key)
    if plan is not None:
        return plan
    spec = SPECS[type_name]
    start = 1 if spec[0][1] == "header" else 0
    fmt, fields, position, index = "<", [], offset, start
    while index < len(spec) and spec[index][1] not in ("string", "header", "time"):
        name, kind = spec[index]
        size = _SIZES[kind]
        padding = _pad(position, size)
        fmt += "x" * padding
        position += padding
        if kind == "f64x5":
            fmt += "5d"
            position += 40
        else:
            fmt += _CODES[kind]
            position += size
        fields.append((name, kind))
        index += 1
    plan = (struct.Struct(fmt), tuple(fields), spec[index:], position)
    _PLANS[key] = plan
    return plan


def _tail_encode(out: bytearray, offset: int, tail, values) -> None:
    for field, kind in tail:
        value = values[field]
        if kind == "string":
            raw = value.encode("utf-8") + b"\x00"
            padding = _pad(offset, 4)
            out += b"\x00" * padding + struct.pack("<I", len(raw)) + raw
            offset += padding + 4 + len(raw)
        elif kind == "f64x5":
            padding = _pad(offset, 8)
            out += b"\x00" * padding + np.asarray(value, dtype="<f8").tobytes()
            offset += padding + 40
        else:
            size = _SIZES[kind]
            padding = _pad(offset, size)
            out += b"\x00" * padding + struct.pack(_FORMATS[kind], value)
            offset += padding + size


def encode(type_name: str, values: dict) -> bytes:
    """The CDR bytes of one message of ``type_name`` with the given field values."""
    spec = SPECS[type_name]
    if spec[0][1] != "header":
        return _encode_generic(type_name, values)
    stamp_ns, frame_id = values["header"]
    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    frame = frame_id.encode("utf-8") + b"\x00"
    out = bytearray(ENCAPSULATION)
    out += struct.pack("<iII", seconds, nanoseconds, len(frame)) + frame
    offset = 12 + len(frame)
    packer, fields, tail, end = _plan(type_name, offset)
    args = []
    for name, kind in fields:
        value = values[name]
        if kind == "f64x5":
            value = value.tolist() if isinstance(value, np.ndarray) else list(value)
            if len(value) != 5:
                raise ValueError(f"{type_name}.{name} needs 5 numbers, got {len(value)}")
            args.extend(value)
        else:
            args.append(value)
    out += packer.pack(*args)
    if tail:
        _tail_encode(out, end, tail, values)
    out += b"\x00" * _pad(len(out), 4)
    return bytes(out)


def decode(type_name: str, data: bytes) -> dict:
    """The field values of one CDR-encoded message (``header`` as ``(stamp_ns, frame_id)``)."""
    spec = SPECS[type_name]
    if spec[0][1] != "header" or len(data) < 16 or data[:2] != b"\x00\x01":
        return _decode_generic(type_name, data)
    seconds, nanoseconds, length = struct.unpack_from("<iII", data, 4)
    offset = 12 + length
    unpacker, fields, tail, end = _plan(type_name, offset)
    if len(data) < 4 + end:
        return _decode_generic(type_name, data)  # reports where it is truncated
    values = {"header": (seconds * 1_000_000_000 + nanoseconds, bytes(data[16:16 + length - 1]).decode("utf-8"))}
    flat = unpacker.unpack_from(data, 4 + offset)
    position = 0
    for name, kind in fields:
        if kind == "f64x5":
            values[name] = np.array(flat[position:position + 5])
            position += 5
        else:
            values[name] = flat[position]
            position += 1
    if tail:
        _tail_decode(type_name, data, end, tail, values)
    return values


def _tail_decode(type_name: str, data: bytes, offset: int, tail, values: dict) -> None:
    view = memoryview(data)[4:]
    for field, kind in tail:
        if kind == "string":
            offset += _pad(offset, 4)
            if offset + 4 > len(view):
                raise ValueError(f"{type_name}: message truncated at byte {offset + 4}")
            (length,) = struct.unpack_from("<I", view, offset)
            raw = view[offset + 4:offset + 4 + length]
            if len(raw) != length:
                raise ValueError(f"{type_name}: message truncated at byte {offset + 8}")
            values[field] = bytes(raw[:-1]).decode("utf-8")
            offset += 4 + length
        else:
            size = 40 if kind == "f64x5" else _SIZES[kind]
            offset += _pad(offset, 8 if kind == "f64x5" else size)
            if offset + size > len(view):
                raise ValueError(f"{type_name}: message truncated at byte {offset + 4}")
            if kind == "f64x5":
                values[field] = np.frombuffer(view[offset:offset + 40], dtype="<f8").copy()
            else:
                (values[field],) = struct.unpack_from(_FORMATS[kind], view, offset)
            offset += size
