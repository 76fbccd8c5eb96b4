"""CDR encoding and decoding of the graph's messages, without building ROS message objects.

The 1 kHz loop publishes pre-serialized bytes and subscribes raw (measured here: the cheapest
path in rclpy). This module writes exactly the bytes the ROS 2 CDR serializer writes (XCDR1 little-endian,
encapsulation ``00 01 00 00``, each primitive aligned to its size from the start of the payload), except that
padding bytes are zero (rclpy leaves them uninitialised), so equal messages give equal bytes, and the payload is
padded to a multiple of 4 bytes, as Fast DDS pads it when it sends a message between processes (delivered
within a process it is not): so a message is recorded with the same bytes whichever way it travelled.
``tests/graph/test_wire.py`` checks both directions against ``rclpy.serialization``.

A message's layout is a tuple of (field, kind), read from the generated message class
(``get_fields_and_field_types()``: no hand copy of a ``.msg``) or, for a bag, from its ``ros2msg`` schema text
(``layout_from_schema``). Kinds: ``header``, ``time``, ``string``, ``bool``, the integers ``u8`` ... ``i64``,
``f32``, ``f64``, fixed arrays of doubles ``f64xN`` and the sequences ``string[]`` and ``f64[]`` (JointState's). A
type with any other field (a nested message other than Header and Time, another sequence) has no layout here
(``UnsupportedType``). Values are a dict; ``header`` takes ``(stamp_ns, frame_id)``, ``time`` an integer of
nanoseconds, ``f64xN`` N numbers, ``f64[]`` any number of them (both decoded as numpy arrays), ``string[]`` a
sequence of strings (decoded as a tuple).
"""
from __future__ import annotations

import re
import struct
from functools import lru_cache

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"
_SCALARS = {  # kind: (struct code, size)
    "bool": ("?", 1), "u8": ("B", 1), "i8": ("b", 1), "u16": ("H", 2), "i16": ("h", 2), "u32": ("I", 4),
    "i32": ("i", 4), "u64": ("Q", 8), "i64": ("q", 8), "f32": ("f", 4), "f64": ("d", 8),
}
_TYPE_KINDS = {  # the primitive names of the generated classes and of .msg text
    "boolean": "bool", "bool": "bool", "octet": "u8", "byte": "u8", "char": "u8", "uint8": "u8", "int8": "i8",
    "uint16": "u16", "int16": "i16", "uint32": "u32", "int32": "i32", "uint64": "u64", "int64": "i64",
    "float": "f32", "float32": "f32", "double": "f64", "float64": "f64", "string": "string",
    "std_msgs/Header": "header", "std_msgs/msg/Header": "header", "Header": "header",
    "builtin_interfaces/Time": "time", "builtin_interfaces/msg/Time": "time", "time": "time",
    "sequence<string>": "string[]", "string[]": "string[]",
    "sequence<double>": "f64[]", "double[]": "f64[]", "float64[]": "f64[]",
}
SEQUENCES = ("string[]", "f64[]")  # the kinds whose size varies from message to message
_ARRAY = re.compile(r"^(double|float64)\[(\d+)\]$")


class UnsupportedType(ValueError):
    """A message type whose fields this codec does not handle (nested messages, sequences)."""


def kind_of(field_type: str) -> str:
    """The codec kind of one field's type string (generated-class or .msg spelling)."""
    if field_type in _TYPE_KINDS:
        return _TYPE_KINDS[field_type]
    match = _ARRAY.match(field_type)
    if match:
        return f"f64x{int(match.group(2))}"
    raise UnsupportedType(f"field type {field_type!r}")


def _array_length(kind: str) -> int:
    return int(kind[4:]) if kind.startswith("f64x") else 0


@lru_cache(maxsize=None)
def layout(type_name: str) -> tuple[tuple[str, str], ...]:
    """The (field, kind) layout of a ROS type, from its generated message class."""
    from .topics import message_class

    try:
        fields = message_class(type_name).get_fields_and_field_types()
    except (ImportError, AttributeError, ValueError) as exc:
        raise UnsupportedType(f"{type_name}: no generated message class ({exc})") from exc
    try:
        return tuple((name, kind_of(field_type)) for name, field_type in fields.items())
    except UnsupportedType as exc:
        raise UnsupportedType(f"{type_name}: {exc}") from None


def has_layout(type_name: str) -> bool:
    """Whether the codec lays out ``type_name`` (its generated class has only the kinds above)."""
    try:
        layout(type_name)
    except UnsupportedType:
        return False
    return True


def schema_fields(schema: str) -> list[tuple[str, str]]:
    """(field, type) of the top-level type of a ``ros2msg`` schema text (a bag's own schema), in order; comments,
    blank lines and constants (``TYPE NAME=VALUE``) are skipped."""
    fields = []
    for line in schema.split("=" * 80)[0].splitlines():
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("=")):
            continue
        fields.append((parts[1], parts[0]))
    return fields


def layout_from_schema(schema: str) -> tuple[tuple[str, str], ...]:
    """The (field, kind) layout of a schema's top-level type (``schema_fields``). Raises UnsupportedType for a
    field this codec lacks."""
    fields = tuple((name, kind_of(field_type)) for name, field_type in schema_fields(schema))
    if not fields:
        raise UnsupportedType("the schema has no fields")
    return fields


def _pad(offset: int, alignment: int) -> int:
    return (-offset) % alignment


def _check_array(type_name: str, field: str, value, length: int) -> np.ndarray:
    array = np.asarray(value, dtype="<f8")
    if array.shape != (length,):
        raise ValueError(f"{type_name}.{field} needs {length} numbers, got shape {array.shape}")
    return array


def encode_with(layout_: tuple, values: dict, type_name: str = "message") -> bytes:
    """The CDR bytes of one message with ``layout_`` (field by field; any layout)."""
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

    for field, kind in layout_:
        value = values[field]
        if kind == "header":
            stamp_ns, frame_id = value
            put_time(stamp_ns)
            put_string(frame_id)
        elif kind == "time":
            put_time(value)
        elif kind == "string":
            put_string(value)
        elif kind.startswith("f64x"):
            put(_check_array(type_name, field, value, _array_length(kind)).tobytes(), 8)
        elif kind == "string[]":
            put(struct.pack("<I", len(value)), 4)
            for text in value:
                put_string(text)
        elif kind == "f64[]":
            array = np.asarray(value, dtype="<f8").ravel()
            put(struct.pack("<I", len(array)), 4)
            if len(array):
                put(array.tobytes(), 8)
        else:
            code, size = _SCALARS[kind]
            put(struct.pack("<" + code, value), size)
    out.extend(b"\x00" * _pad(len(out), 4))
    return bytes(out)


def decode_with(layout_: tuple, data: bytes, type_name: str = "message") -> dict:
    """The field values of one CDR-encoded message with ``layout_`` (field by field; any layout)."""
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

    for field, kind in layout_:
        if kind == "header":
            stamp = take_time()
            values[field] = (stamp, take_string())
        elif kind == "time":
            values[field] = take_time()
        elif kind == "string":
            values[field] = take_string()
        elif kind.startswith("f64x"):
            length = _array_length(kind)
            values[field] = np.frombuffer(take(8 * length, 8), dtype="<f8").copy()
        elif kind == "string[]":
            (count,) = struct.unpack("<I", take(4, 4))
            values[field] = tuple(take_string() for _ in range(count))
        elif kind == "f64[]":
            (count,) = struct.unpack("<I", take(4, 4))
            values[field] = np.frombuffer(take(8 * count, 8), dtype="<f8").copy() if count else np.zeros(0)
        else:
            code, size = _SCALARS[kind]
            (values[field],) = struct.unpack("<" + code, take(size, size))
    return values


STAMP_OFFSETS = {  # where a type's stamp is in its bytes, if not first (after the encapsulation)
    "visualization_msgs/msg/MarkerArray": 8,  # the first marker's header, after the sequence's length
}


def stamp_offset(type_name: str) -> int:
    """The byte offset of the stamp of a message of ``type_name`` (``stamp_of``)."""
    return STAMP_OFFSETS.get(type_name, 4)


def stamp_of(data: bytes, offset: int = 4) -> int:
    """The header stamp (ns) of any pm5dof message, or the time of a Clock, read straight from the bytes (at
    ``offset``: ``stamp_offset`` of its type; 0 for a message too short to hold one, an empty MarkerArray)."""
    if len(data) < offset + 8:
        return 0
    seconds, nanoseconds = struct.unpack_from("<iI", data, offset)
    return seconds * 1_000_000_000 + nanoseconds


# ----------------------------------------------------------------------------- fast paths
# After the header, the fields up to the first string have fixed offsets once the header's length is known: one
# precompiled struct reads or writes them all. The rest (strings and what follows them) goes field by field.
# Plans are cached per (layout, payload offset after the header).
_PLANS: dict = {}


@lru_cache(maxsize=None)
def _sequenced(layout_: tuple) -> bool:
    """Whether a layout has a sequence (no fixed offsets after it: the field-by-field path)."""
    return any(kind in SEQUENCES for _, kind in layout_)


def _plan(layout_: tuple, offset: int):
    key = (layout_, offset)
    plan = _PLANS.get(key)
    if plan is not None:
        return plan
    fmt, fields, position, index = "<", [], offset, 1
    while index < len(layout_) and layout_[index][1] not in ("string", "header", "time"):
        name, kind = layout_[index]
        length = _array_length(kind)
        code, size = ("d", 8) if length else _SCALARS[kind]
        padding = _pad(position, size)
        fmt += "x" * padding
        position += padding
        fmt += f"{length}d" if length else code
        position += 8 * length if length else size
        fields.append((name, length))
        index += 1
    plan = (struct.Struct(fmt), tuple(fields), layout_[index:], position)
    _PLANS[key] = plan
    return plan


def _tail_encode(out: bytearray, offset: int, tail, values, type_name: str) -> None:
    for field, kind in tail:
        value = values[field]
        if kind == "string":
            raw = value.encode("utf-8") + b"\x00"
            padding = _pad(offset, 4)
            out += b"\x00" * padding + struct.pack("<I", len(raw)) + raw
            offset += padding + 4 + len(raw)
        elif kind.startswith("f64x"):
            length = _array_length(kind)
            padding = _pad(offset, 8)
            out += b"\x00" * padding + _check_array(type_name, field, value, length).tobytes()
            offset += padding + 8 * length
        elif kind in ("header", "time"):
            raise UnsupportedType(f"{type_name}: a {kind} after the first field")  # none of the graph's types
        else:
            code, size = _SCALARS[kind]
            padding = _pad(offset, size)
            out += b"\x00" * padding + struct.pack("<" + code, value)
            offset += padding + size


def encode(type_name: str, values: dict) -> bytes:
    """The CDR bytes of one message of ``type_name`` with the given field values."""
    layout_ = layout(type_name)
    if layout_[0][1] != "header" or _sequenced(layout_):
        return encode_with(layout_, values, type_name)
    stamp_ns, frame_id = values["header"]
    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    frame = frame_id.encode("utf-8") + b"\x00"
    out = bytearray(ENCAPSULATION)
    out += struct.pack("<iII", seconds, nanoseconds, len(frame)) + frame
    offset = 12 + len(frame)
    packer, fields, tail, end = _plan(layout_, offset)
    args = []
    for name, length in fields:
        value = values[name]
        if length:
            value = value.tolist() if isinstance(value, np.ndarray) else list(value)
            if len(value) != length:
                raise ValueError(f"{type_name}.{name} needs {length} numbers, got {len(value)}")
            args.extend(value)
        else:
            args.append(value)
    out += packer.pack(*args)
    if tail:
        _tail_encode(out, end, tail, values, type_name)
    out += b"\x00" * _pad(len(out), 4)
    return bytes(out)


def decode(type_name: str, data: bytes, layout_: tuple | None = None) -> dict:
    """The field values of one CDR-encoded message (``header`` as ``(stamp_ns, frame_id)``); ``layout_`` if
    given (a bag's own schema), else the generated class's."""
    layout_ = layout_ or layout(type_name)
    if layout_[0][1] != "header" or len(data) < 16 or data[:2] != b"\x00\x01" or _sequenced(layout_):
        return decode_with(layout_, data, type_name)
    seconds, nanoseconds, length = struct.unpack_from("<iII", data, 4)
    offset = 12 + length
    unpacker, fields, tail, end = _plan(layout_, offset)
    if len(data) < 4 + end:
        return decode_with(layout_, data, type_name)  # reports where it is truncated
    values = {"header": (seconds * 1_000_000_000 + nanoseconds, bytes(data[16:16 + length - 1]).decode("utf-8"))}
    flat = unpacker.unpack_from(data, 4 + offset)
    position = 0
    for name, count in fields:
        if count:
            values[name] = np.array(flat[position:position + count])
            position += count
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
        elif kind in ("header", "time"):
            raise UnsupportedType(f"{type_name}: a {kind} after the first field")
        else:
            count = _array_length(kind)
            size = 8 * count if count else _SCALARS[kind][1]
            offset += _pad(offset, 8 if count else size)
            if offset + size > len(view):
                raise ValueError(f"{type_name}: message truncated at byte {offset + 4}")
            if count:
                values[field] = np.frombuffer(view[offset:offset + size], dtype="<f8").copy()
            else:
                (values[field],) = struct.unpack_from("<" + _SCALARS[kind][0], view, offset)
            offset += size
