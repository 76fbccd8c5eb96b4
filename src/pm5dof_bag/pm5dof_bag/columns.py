"""An MCAP file read a batch of chunks at a time, each topic's messages of the batch decoded as numpy columns.

The project's messages are fixed layouts (``pm5dof_graph.codec``): a header, numbers and fixed arrays of doubles,
a few strings. So the messages of one topic in a batch are decoded together (``cdr_columns.ColumnDecoder``):
their offsets in the chunks come from the chunks' MessageIndex records (the MCAP writers write one per channel
after each chunk). No Python object is made per message; memory is a batch's worth whatever the run's length.
The file is read and its chunks decompressed and checked on a thread of its own, a few chunks ahead.

A chunk whose index is missing or does not point at message records (a recorder killed between a chunk and its
index, a writer that writes none) is walked record by record, as is every stretch of a chunk the index does not
cover (the schema and channel records). A file without its summary (a recorder killed mid-run) is read up to its
last complete chunk; what stopped the reading is said in ``problems``. A message that does not fit its schema
(cut short, a string running past its end, a wrong encapsulation) is left out and counted there, not taken as the
end of the file. ``pm5dof_bag.reader``, built on this, reads every existing bag exactly as the message-by-message
reader did (``tests/bag/test_columns.py``).
"""
from __future__ import annotations

import queue
import struct
import threading
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from pm5dof_graph import codec

from .cdr_columns import ColumnDecoder, gather

MAGIC = b"\x89MCAP0\r\n"
FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07  # record opcodes
MESSAGE_DATA = 31  # a message record's data starts 31 bytes after its opcode (opcode, length, channel, sequence, times)
LOOSE_BATCH = 4096  # messages outside chunks (an unchunked file) decoded together, this many at a time
AHEAD = 12  # chunks the reading thread decompresses ahead of the decoding
BATCH_BYTES = 8 << 20  # chunks decoded together (about ten of the recorder's): fewer, larger blocks


class Damage(ValueError):
    """The byte stream cannot be read on from here; the message says what was found."""


class ChunkDamage(Exception):
    """A chunk (or a batch of loose messages) whose records do not parse, at ``position`` in the file."""

    def __init__(self, position: int, cause: Exception):
        super().__init__(str(cause))
        self.position, self.cause = position, cause


@dataclass
class Block:
    """One topic's messages of one chunk, in file order."""
    topic: str
    type_name: str
    stamps: np.ndarray          # publish times (ns; the message's own stamp)
    receive_times: np.ndarray   # log times (ns; when the recorder received it)
    fields: dict                # field -> column (only the fields asked for)
    raw: list | None = None     # each message's CDR bytes, when asked for

    def __len__(self) -> int:
        return len(self.stamps)


@dataclass
class Channel:
    topic: str
    type_name: str
    decoder: ColumnDecoder | str | None  # None: not CDR with a ros2msg schema (skipped); "raw": no column layout
    encoding: str
    schema_id: int


@dataclass
class ReadState:
    """What a pass over the file found besides the messages."""
    problems: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)      # topic -> messages read
    order: list = field(default_factory=list)       # topics in the order their first message was read
    types: dict = field(default_factory=dict)       # topic -> type name
    skipped: set = field(default_factory=set)       # topics that are not CDR with a ros2msg schema
    misfits: dict = field(default_factory=dict)     # topic -> messages left out for not fitting their schema

    @property
    def read(self) -> int:
        return sum(self.counts.values())


def _string_at(data, position: int) -> tuple[str, int]:
    (length,) = struct.unpack_from("<I", data, position)
    end = position + 4 + length
    if end > len(data):
        raise Damage("a string runs past its record")
    return bytes(data[position + 4:end]).decode("utf-8", errors="replace"), end


def parse_schema(body) -> tuple[int, str, str, bytes]:
    (schema_id,) = struct.unpack_from("<H", body, 0)
    name, position = _string_at(body, 2)
    encoding, position = _string_at(body, position)
    (length,) = struct.unpack_from("<I", body, position)
    return schema_id, name, encoding, bytes(body[position + 4:position + 4 + length])


def parse_channel(body) -> tuple[int, int, str, str]:
    channel_id, schema_id = struct.unpack_from("<HH", body, 0)
    topic, position = _string_at(body, 4)
    encoding, _ = _string_at(body, position)
    return channel_id, schema_id, topic, encoding


def decompress(body) -> bytes:
    """A chunk record's records, decompressed and checked against the chunk's CRC."""
    _, _, uncompressed_size, crc = struct.unpack_from("<QQQI", body, 0)
    compression, position = _string_at(body, 28)
    (length,) = struct.unpack_from("<Q", body, position)
    records = body[position + 8:position + 8 + length]
    if len(records) != length:
        raise Damage("a chunk's records run past the chunk")
    if compression == "":
        data = bytes(records)
    elif compression == "zstd":
        import zstandard

        try:
            data = zstandard.ZstdDecompressor().decompress(records, max_output_size=uncompressed_size)
        except zstandard.ZstdError as exc:
            raise Damage(f"a chunk does not decompress ({exc})") from None
    elif compression == "lz4":
        import lz4.frame

        try:
            data = lz4.frame.decompress(records)
        except RuntimeError as exc:
            raise Damage(f"a chunk does not decompress ({exc})") from None
    else:
        raise Damage(f"a chunk compressed with {compression!r}, which this reader does not know")
    if len(data) != uncompressed_size:
        raise Damage(f"a chunk decompresses to {len(data)} bytes, not the {uncompressed_size} it declares")
    if crc and zlib.crc32(data) != crc:
        raise Damage("a chunk's CRC does not match its records")
    return data


class McapColumns:
    """One pass over an MCAP file (``blocks``): every chunk's messages, topic by topic, as columns.

    ``wanted``: topic -> the fields to decode (None: every field); a topic not in it is not decoded (None: every
    topic, every field). ``raw``: also each message's bytes (for a copy of the bag). ``state`` holds what was
    found besides: damage, the topics skipped, the messages read per topic."""

    def __init__(self, path, wanted: dict | None = None, raw: bool = False):
        self.path = path
        self.wanted, self.raw = wanted, raw
        self.state = ReadState()
        self._schemas: dict[int, tuple[str, str, bytes]] = {}
        self._channels: dict[int, Channel] = {}

    # -- records ------------------------------------------------------------------------------------------------
    def _register(self, opcode: int, body) -> None:
        if opcode == SCHEMA:
            schema_id, name, encoding, data = parse_schema(body)
            self._schemas[schema_id] = (name, encoding, data)
        elif opcode == CHANNEL:
            channel_id, schema_id, topic, encoding = parse_channel(body)
            if channel_id in self._channels:
                return
            name, schema_encoding, data = self._schemas.get(schema_id, ("", "", b""))
            decoder = None
            if encoding == "cdr" and schema_encoding == "ros2msg":
                try:
                    decoder = ColumnDecoder(name, data.decode("utf-8", errors="replace"))
                except codec.UnsupportedType:
                    decoder = "raw"
            self._channels[channel_id] = Channel(topic, name, decoder,
                                                 f"{encoding}, {schema_encoding or 'no schema'}", schema_id)

    def blocks(self) -> Iterator[Block]:
        """Each topic's messages, a block per batch of chunks (``BATCH_BYTES`` of records decoded together), in
        file order; reading stops at damage (said in ``state.problems``) after what came before it. The file is
        read and its chunks decompressed on a thread of their own (``_records``: zstd and the CRC release the
        interpreter's lock), a few chunks ahead of the decoding here."""
        with open(self.path, "rb") as stream:
            size = stream.seek(0, 2)
            stream.seek(0)
            if stream.read(8) != MAGIC:
                raise Damage("not an MCAP file (bad magic bytes)")
            items: queue.Queue = queue.Queue(maxsize=AHEAD)
            stop = threading.Event()
            reader = threading.Thread(target=self._records, args=(stream, size, items, stop), daemon=True,
                                      name="pm5dof-mcap-reader")
            reader.start()
            batch: list = []  # (records, their MessageIndex bodies) decompressed, not yet decoded
            damage = None
            try:
                while True:
                    kind, *item = items.get()
                    if kind == "records":
                        batch.append(tuple(item))
                        if sum(len(entry[0]) for entry in batch) >= BATCH_BYTES:
                            try:
                                yield from self._batch(batch)
                            except ChunkDamage as exc:  # a chunk's records themselves
                                damage, batch = (exc.position, exc.cause), []
                                break
                            batch = []
                    elif kind == "register":
                        self._register(*item)
                    else:  # the end: the file's footer, or damage
                        damage = item[0]
                        break
                try:
                    yield from self._batch(batch)
                except ChunkDamage as exc:
                    damage = damage or (exc.position, exc.cause)
            finally:
                stop.set()
                while reader.is_alive():  # let it see the stop: it may wait for room in the queue
                    try:
                        items.get_nowait()
                    except queue.Empty:
                        reader.join(0.01)
            if damage:
                position, exc = damage
                self.state.problems.append(
                    f"{getattr(self.path, 'name', self.path)} ends early or is damaged near byte {position} of "
                    f"{size} ({type(exc).__name__}: {exc}); read the {self.state.read} messages before it")

    @staticmethod
    def _records(stream, size: int, items: queue.Queue, stop: threading.Event) -> None:
        """The reading thread: the file's records in order, each chunk decompressed and checked, as
        ("records", data, its MessageIndex bodies), ("register", opcode, body) for a schema or channel outside
        the chunks, and last ("end", None) at the footer or ("end", (position, error)) at damage."""
        def put(item) -> bool:
            while not stop.is_set():
                try:
                    items.put(item, timeout=0.05)
                    return True
                except queue.Full:
                    continue
            return False

        chunk, chunk_at, indexes, loose = None, 0, [], []
        try:
            while not stop.is_set():
                start = stream.tell()
                head = stream.read(9)
                if len(head) < 9:
                    raise Damage("the file ends without its footer" if not head else "a record is cut short")
                opcode, length = struct.unpack("<BQ", head)
                if length > size - start - 9:
                    raise Damage(f"a record of {length} bytes runs past the end of the file")
                body = stream.read(length)
                if opcode == MESSAGE_INDEX and chunk is not None:
                    indexes.append(body)
                    continue
                if chunk is not None:
                    if not put(("records", decompress(chunk), indexes, chunk_at)):
                        return
                    chunk, indexes = None, []
                if opcode == MESSAGE:
                    loose.append(head + body)
                    if len(loose) >= LOOSE_BATCH:
                        put(("records", b"".join(loose), [], start))
                        loose = []
                    continue
                if loose:
                    put(("records", b"".join(loose), [], start))
                    loose = []
                if opcode == CHUNK:
                    chunk, chunk_at = body, start
                elif opcode in (SCHEMA, CHANNEL):
                    put(("register", opcode, body))
                elif opcode == FOOTER:
                    if stream.read(8) != MAGIC:
                        raise Damage("the footer is not followed by the closing magic bytes")
                    put(("end", None))
                    return
        except (Damage, struct.error, ValueError) as exc:
            damage = (stream.tell(), exc)
            if chunk is not None:  # a whole chunk before the damage is read (its index may be cut)
                try:
                    put(("records", decompress(chunk), indexes, chunk_at))
                except (Damage, struct.error, ValueError):
                    pass
            if loose:
                put(("records", b"".join(loose), [], damage[0]))
            put(("end", damage))
        except BaseException as exc:  # noqa: BLE001 - anything else (an OSError) ends the reading, said
            put(("end", (stream.tell(), exc)))

    def _batch(self, batch: list) -> Iterator[Block]:
        """The blocks of a batch of chunks; where one of them is damaged, those before it alone, chunk by chunk,
        and the damage raised."""
        if not batch:
            return
        try:
            blocks = list(self._chunk_records(b"".join(entry[0] for entry in batch), self._based(batch)))
        except (Damage, struct.error, ValueError) as exc:
            if len(batch) == 1:
                raise ChunkDamage(batch[0][2], exc) from exc
            for entry in batch:
                yield from self._batch([entry])
            return
        yield from blocks

    @staticmethod
    def _based(batch: list) -> list:
        """Each MessageIndex body of a batch with the offset of its chunk's records in the batch."""
        based, base = [], 0
        for records, indexes, _ in batch:
            based += [(base, body) for body in indexes]
            base += len(records)
        return based

    def _chunk_records(self, data: bytes, indexes: list) -> Iterator[Block]:
        buf = np.frombuffer(data, dtype=np.uint8)
        offsets, channel_ids, ends = self._indexed(buf, indexes)
        walked = self._walk_gaps(data, offsets, ends)
        if len(walked):
            walked = np.array(walked, dtype=np.int64)
            offsets = np.concatenate([offsets, walked[:, 0]])
            channel_ids = np.concatenate([channel_ids, walked[:, 1]])
            order = np.argsort(offsets, kind="stable")
            offsets, channel_ids = offsets[order], channel_ids[order]
        if not len(offsets):
            return
        present, first = np.unique(channel_ids, return_index=True)
        for channel_id in present[np.argsort(first)]:  # in the order of their first message
            rows = offsets[channel_ids == channel_id] if len(present) > 1 else offsets
            block = self._block(int(channel_id), buf, data, rows)
            if block is not None:
                yield block

    def _indexed(self, buf: np.ndarray, indexes: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(offsets, channel ids, ends) of the message records the chunk's MessageIndex records name, in file
        order, checked: each points at a message record of its channel that ends inside the chunk, none
        overlapping (else none: the chunk is walked)."""
        none = (np.zeros(0, np.int64),) * 3
        parts, channels = [], []
        for base, body in indexes:
            if len(body) < 6:
                return none
            channel_id, length = struct.unpack_from("<HI", body, 0)
            if length % 16 or 6 + length > len(body):
                return none
            parts.append(np.frombuffer(body, dtype="<u8", count=length // 8, offset=6)[1::2].astype(np.int64) + base)
            channels.append(np.full(len(parts[-1]), channel_id, dtype=np.int64))
        if not parts:
            return none
        offsets, channel_ids = np.concatenate(parts), np.concatenate(channels)
        if not len(offsets):
            return none
        order = np.argsort(offsets, kind="stable")
        offsets, channel_ids = offsets[order], channel_ids[order]
        if offsets[0] < 0 or offsets[-1] + MESSAGE_DATA > len(buf):
            return none
        head = gather(buf, offsets, 11)
        ends = offsets + 9 + head[:, 1:9].view("<u8").ravel().astype(np.int64)
        if ((head[:, 0] != MESSAGE).any() or (head[:, 9:11].view("<u2").ravel() != channel_ids).any()
                or ends[-1] > len(buf) or (offsets[1:] < ends[:-1]).any() or (ends - offsets < MESSAGE_DATA).any()):
            return none
        return offsets, channel_ids, ends

    def _walk_gaps(self, data: bytes, offsets: np.ndarray, ends: np.ndarray) -> list:
        """Every stretch of the chunk between the indexed messages, walked record by record: schemas and channels
        registered, the (offset, channel) of message records found there returned (all of them, for a chunk
        without an index)."""
        if len(offsets):
            starts, stops = np.concatenate([[0], ends]), np.concatenate([offsets, [len(data)]])
        else:
            starts, stops = np.array([0]), np.array([len(data)])
        found = []
        for gap in np.flatnonzero(stops > starts):
            position, stop = int(starts[gap]), int(stops[gap])
            while position < stop:
                if position + 9 > stop:
                    raise Damage("a chunk ends inside a record")
                opcode, length = struct.unpack_from("<BQ", data, position)
                end = position + 9 + length
                if end > stop:
                    raise Damage("a record runs past its chunk")
                if opcode == MESSAGE:
                    if length < MESSAGE_DATA - 9:
                        raise Damage("a message record too short for its header")
                    found.append((position, struct.unpack_from("<H", data, position + 9)[0]))
                elif opcode in (SCHEMA, CHANNEL):
                    self._register(opcode, memoryview(data)[position + 9:end])
                position = end
        return found

    def _block(self, channel_id: int, buf: np.ndarray, data: bytes, rows: np.ndarray) -> Block | None:
        channel = self._channels.get(channel_id)
        state = self.state
        if channel is None:
            raise Damage(f"a message on channel {channel_id}, which no channel record defines")
        topic = channel.topic
        if channel.decoder is None:
            if topic not in state.skipped:
                state.skipped.add(topic)
                state.problems.append(f"{topic}: skipped, not CDR with a ros2msg schema ({channel.encoding})")
            return None
        wanted = None if self.wanted is None else self.wanted.get(topic, False)
        if wanted is False:  # not decoded, but counted (the metadata's message counts are checked against it)
            self._count(channel, len(rows))
            return None
        head = gather(buf, rows, MESSAGE_DATA)
        lengths = head[:, 1:9].view("<u8").ravel().astype(np.int64) - (MESSAGE_DATA - 9)
        receive = head[:, 15:23].view("<u8").ravel().astype(np.int64)
        stamps = head[:, 23:31].view("<u8").ravel().astype(np.int64)
        start = rows + MESSAGE_DATA
        if channel.decoder == "raw":
            fields, fits = {}, np.ones(len(rows), dtype=bool)
        else:
            fields, fits = channel.decoder.decode(buf, start, lengths, wanted)
        raw = None
        if self.raw or channel.decoder == "raw":
            raw = [data[s:s + n] for s, n in zip(start[fits].tolist(), lengths[fits].tolist(), strict=True)]
        if not fits.all():
            state.misfits[topic] = state.misfits.get(topic, 0) + int((~fits).sum())
            stamps, receive = stamps[fits], receive[fits]
        if not len(stamps):
            return None
        self._count(channel, len(stamps))
        return Block(topic, channel.type_name, stamps, receive, fields, raw)

    def _count(self, channel: Channel, messages: int) -> None:
        state = self.state
        if channel.topic not in state.counts:
            state.order.append(channel.topic)
            state.counts[channel.topic] = 0
            state.types[channel.topic] = channel.type_name
        state.counts[channel.topic] += messages

    def schema_of(self, topic: str):
        """The schema record of ``topic`` (``name``, ``encoding``, ``data``, ``id``; for mcap_ros2's decoder)."""
        from types import SimpleNamespace

        for channel in self._channels.values():
            if channel.topic == topic:
                name, encoding, data = self._schemas[channel.schema_id]
                return SimpleNamespace(id=channel.schema_id, name=name, encoding=encoding, data=data)
        raise KeyError(topic)

    def is_raw(self, topic: str) -> bool:
        """Whether ``topic``'s type has no column layout (its messages come as raw bytes only)."""
        return any(c.topic == topic and c.decoder == "raw" for c in self._channels.values())
