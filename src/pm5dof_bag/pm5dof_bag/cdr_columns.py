"""A ros2msg schema's messages decoded as numpy columns, many messages at once, from the bytes of a chunk.

``ColumnDecoder(type_name, schema_text).decode(buf, start, length, wanted)``: the messages whose CDR bytes are
``buf[start:start + length]`` (numpy arrays of offsets and lengths), each field gathered from all of them at
once at offsets computed per message (a string's length moves what follows it); messages of one length whose
strings are alike are gathered once as a matrix and sliced. The layout is the codec's (``pm5dof_graph.codec``:
header, numbers, fixed arrays of doubles, strings), read from the bag's own schema. Columns have the types the
message-by-message reader gave (every integer kind as int64, floats as float64, a fixed array as an (n, N)
float64 array, a string as numpy's unicode type, ``header`` as its stamp in ns). The MCAP file around it:
``pm5dof_bag.columns``.
"""
from __future__ import annotations

import numpy as np

from pm5dof_graph import codec

UNIFORM_PREFIX = 64  # a message's first bytes gathered first (a header and its sample: what most readers ask for)
_INTEGERS = {"u8", "i8", "u16", "i16", "u32", "i32", "u64", "i64"}


def gather(buf: np.ndarray, at: np.ndarray, width: int) -> np.ndarray:
    """The ``width`` bytes at each offset ``at`` of ``buf``, a row each (a copy; rows of a window view, which numpy
    copies row by row, several times faster than an index per byte)."""
    if width > len(buf):
        raise ValueError(f"{width} bytes asked of a chunk of {len(buf)}")
    return np.ndarray((len(buf) - width + 1, width), dtype=np.uint8, buffer=buf, strides=(1, 1))[at]


def _u(buf: np.ndarray, at: np.ndarray, dtype: str) -> np.ndarray:
    """The little-endian numbers of ``dtype`` at byte offsets ``at`` of ``buf`` (any alignment)."""
    return gather(buf, at, np.dtype(dtype).itemsize).view(dtype).ravel()


class ColumnDecoder:
    """A ros2msg schema's messages, decoded as columns (``decode``); UnsupportedType for a type the codec does not
    lay out (the scene's MarkerArray: such a topic is kept as raw bytes)."""

    def __init__(self, type_name: str, schema_text: str):
        self.type_name = type_name
        self.layout = codec.layout_from_schema(schema_text)
        sequences = [name for name, kind in self.layout if kind in codec.SEQUENCES]
        if sequences:  # a sequence's size varies: no columns; the topic is decoded message by message
            raise codec.UnsupportedType(f"{type_name}: the sequence {sequences[0]} has no column layout")
        self.fields = [name for name, _ in self.layout]

    def decode(self, buf: np.ndarray, start: np.ndarray, length: np.ndarray, wanted) -> tuple[dict, np.ndarray]:
        """(columns of the ``wanted`` fields (None: all), the mask of the messages that fit the layout) of the
        messages whose CDR bytes are ``buf[start:start + length]``. Only the fitting messages' rows are returned.

        Messages of one length whose every string has one length too (most blocks: a topic's messages are alike)
        are gathered once as a matrix and sliced (``_uniform``); any others field by field (``_general``)."""
        if not len(length):
            return self._general(buf, start, length, wanted)
        if length.min() == length.max():
            size = int(length[0])
            columns = self._uniform(buf, start, size, wanted) if 4 <= size <= len(buf) else None
            if columns is not None:
                return columns, np.ones(len(start), dtype=bool)
            return self._general(buf, start, length, wanted)
        sizes, inverse = np.unique(length, return_inverse=True)
        parts, fits = [], np.zeros(len(start), dtype=bool)
        for group in range(len(sizes)):
            at = np.flatnonzero(inverse == group)
            columns, group_fits = self.decode(buf, start[at], length[at], wanted)
            fits[at[group_fits]] = True
            parts.append((at[group_fits], columns))
        order = np.argsort(np.concatenate([at for at, _ in parts]), kind="stable")
        names = parts[0][1].keys()
        merged = {name: np.concatenate([columns[name] for _, columns in parts])[order] for name in names}
        return merged, fits

    def _uniform(self, buf: np.ndarray, start: np.ndarray, size: int, wanted) -> dict | None:
        """The columns of messages of one length ``size`` at ``start`` when each field sits at one offset in all
        of them; None when not (a string whose length differs, a message that does not fit). Their bytes are
        gathered as a matrix, a message a row, only as far as the last field asked for."""
        count = len(start)
        have = min(size, UNIFORM_PREFIX)
        rows = gather(buf, start, have)
        if not ((rows[:, 0] == 0) & (rows[:, 1] == 1)).all():
            return None
        offset = 0
        columns = {}
        remaining = None if wanted is None else set(wanted) & set(self.fields)

        def take(width):
            nonlocal offset, rows, have
            end = 4 + offset + width
            if end > size:
                raise IndexError
            if end > have:
                have, rows = size, gather(buf, start, size)
            piece = rows[:, end - width:end]
            offset += width
            return piece

        def align(alignment):
            nonlocal offset
            offset += (-offset) % alignment

        def string(want):
            align(4)
            lengths = take(4).view("<u4").ravel()
            chars = int(lengths[0])
            if (lengths != chars).any():
                raise IndexError
            text = take(chars)[:, :max(chars - 1, 0)]
            if not want:
                return None
            if chars <= 1:
                return np.full(count, "", dtype="<U1")
            unique, inverse = np.unique(np.ascontiguousarray(text).view(f"V{chars - 1}").ravel(), return_inverse=True)
            decoded = np.array([item.tobytes().decode("utf-8") for item in unique])
            return decoded[inverse.ravel()]

        try:
            for name, kind in self.layout:
                if remaining is not None and not remaining:
                    break  # every field asked for is read
                want = wanted is None or name in wanted
                if remaining is not None:
                    remaining.discard(name)
                if kind in ("header", "time"):
                    align(4)
                    pairs = take(8)
                    if want:
                        seconds = pairs[:, :4].view("<i4").ravel().astype(np.int64)
                        columns[name] = seconds * 1_000_000_000 + pairs[:, 4:].view("<u4").ravel().astype(np.int64)
                    if kind == "header":
                        string(False)
                elif kind == "string":
                    value = string(want)
                    if want:
                        columns[name] = value
                elif kind.startswith("f64x"):
                    width = int(kind[4:])
                    align(8)
                    piece = take(8 * width)
                    if want:
                        columns[name] = piece.view("<f8").reshape(count, width).copy()
                else:
                    code, width = codec._SCALARS[kind]
                    align(width)
                    piece = take(width)
                    if want:
                        values = piece.view("<" + code).ravel()
                        columns[name] = (values.astype(np.int64) if kind in _INTEGERS else
                                         values.astype(bool) if kind == "bool" else values.astype(np.float64))
        except (IndexError, UnicodeDecodeError):
            return None
        return columns

    def _general(self, buf: np.ndarray, start: np.ndarray, length: np.ndarray, wanted) -> tuple[dict, np.ndarray]:
        """``decode`` field by field, each message at its own offsets."""
        n, last = len(start), len(buf) - 1
        fits = length >= 4
        head = np.minimum(start, last)
        fits &= (buf[head] == 0) & (buf[np.minimum(start + 1, last)] == 1)  # little-endian CDR
        payload, size = start + 4, length - 4
        offset = np.zeros(n, dtype=np.int64)
        columns = {}

        def at(position, width):
            return np.minimum(payload + position, len(buf) - width)  # in range; fits says whether it was real

        def need(count):
            nonlocal fits
            fits &= offset + count <= size

        def align(alignment):
            nonlocal offset
            offset += (-offset) % alignment

        def string_value(want: bool):
            nonlocal offset, fits
            align(4)
            need(4)
            chars = _u(buf, at(offset, 4), "<u4").astype(np.int64)
            offset += 4
            fits_chars = chars <= np.maximum(size - offset, 0)
            fits &= fits_chars
            chars = np.where(fits_chars, chars, 0)
            need(chars)
            value = self._strings(buf, payload + offset, chars, fits) if want else None
            offset += chars
            return value

        for name, kind in self.layout:
            want = wanted is None or name in wanted
            if kind in ("header", "time"):
                align(4)
                need(8)
                if want:
                    pairs = gather(buf, at(offset, 8), 8).view([("s", "<i4"), ("ns", "<u4")]).ravel()
                    columns[name] = pairs["s"].astype(np.int64) * 1_000_000_000 + pairs["ns"].astype(np.int64)
                offset += 8
                if kind == "header":
                    string_value(False)  # the frame id
            elif kind == "string":
                value = string_value(want)
                if want:
                    columns[name] = value
            elif kind.startswith("f64x"):
                count = int(kind[4:])
                align(8)
                need(8 * count)
                if want:
                    columns[name] = gather(buf, at(offset, 8 * count), 8 * count).view("<f8").reshape(n, count)
                offset += 8 * count
            else:
                code, width = codec._SCALARS[kind]
                align(width)
                need(width)
                if want:
                    values = _u(buf, at(offset, width), "<" + code)
                    columns[name] = (values.astype(np.int64) if kind in _INTEGERS else
                                     values.astype(bool) if kind == "bool" else values.astype(np.float64))
                offset += width
        if not fits.all():
            columns = {name: values[fits] for name, values in columns.items()}
        return columns, fits

    @staticmethod
    def _strings(buf: np.ndarray, at: np.ndarray, chars: np.ndarray, fits: np.ndarray) -> np.ndarray:
        """The strings of ``chars`` bytes at ``at`` (their NUL the last), as numpy's unicode type of the longest
        (what np.array of the decoded strings gives). A string that is not UTF-8 clears its row in ``fits``."""
        text = np.maximum(chars - 1, 0)
        values = np.full(len(at), "", dtype=object)
        for width in np.unique(text[fits]).tolist():
            rows = np.flatnonzero(fits & (text == width))
            if not width:
                continue
            raw = gather(buf, at[rows], width)
            unique, inverse = np.unique(raw.view(f"V{width}").ravel(), return_inverse=True)
            decoded = np.empty(len(unique), dtype=object)
            for i, item in enumerate(unique):
                try:
                    decoded[i] = item.tobytes().decode("utf-8")
                except UnicodeDecodeError:
                    decoded[i] = None
            values[rows] = decoded[inverse.ravel()]
        bad = np.equal(values, None)
        if bad.any():
            fits &= ~bad
            values[bad] = ""
        return values.astype(str) if len(values) else np.array([], dtype="<U1")
