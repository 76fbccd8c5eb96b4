"""Reading a pm5dof bag back into numpy arrays.

``read_run(path)`` takes a bag folder (rosbag2 layout) or an ``.mcap`` file and returns a :class:`Run` with one
:class:`TopicData` per topic: the decoded fields stacked by message, the stamps, and the recorder's receive
times. Every topic is decoded by the bag's own ``ros2msg`` schema: by ``pm5dof_graph.codec`` where its fields
allow (the graph's types, and e.g. ``std_msgs/msg/String``), else by ``mcap_ros2``'s decoder (nested messages,
sequences: the fields then hold the decoded values as objects). The MCAP is read as a stream of records, so a file
without its summary (a recorder killed mid-run) is read up to its last complete chunk; the run is then marked
``partial`` with the reason.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pm5dof_graph import codec
from pm5dof_graph.topics import DEFAULT_NAMESPACE, resolve

from .columns import MAGIC, Damage, McapColumns


class BagError(ValueError):
    """The path is not a readable pm5dof bag; the message says why and what to do."""


@dataclass
class TopicData:
    topic: str
    type_name: str
    stamps: np.ndarray                 # header stamps (ns, sim time)
    receive_times: np.ndarray          # recorder log times (ns, wall clock)
    fields: Mapping[str, np.ndarray]   # field -> array stacked over messages (LazyFields: decoded when asked)
    raw: list[bytes] = field(default_factory=list, repr=False)

    def __len__(self) -> int:
        return len(self.stamps)


@dataclass
class Run:
    path: Path
    topics: dict[str, TopicData]
    metadata: dict
    custom_data: dict
    partial: bool = False
    problems: list[str] = field(default_factory=list)

    def __getitem__(self, topic: str) -> TopicData:
        if topic not in self.topics:
            raise KeyError(f"{self.path}: no messages on {topic} (topics: {', '.join(self.topics) or 'none'})")
        return self.topics[topic]

    @property
    def namespace(self) -> str:
        """The graph's namespace the run was recorded in (``/pm5dof`` unless ``--namespace`` said otherwise)."""
        return self.custom_data.get("namespace") or DEFAULT_NAMESPACE

    def topic(self, name: str) -> str:
        """The recorded topic of a table entry of ``pm5dof_graph.topics`` (``leg_state`` -> ``/pm5dof/leg_state``)."""
        return resolve(name, self.namespace)

    def by_name(self, name: str) -> TopicData:
        """``run[run.topic(name)]``."""
        return self[self.topic(name)]

    def has(self, name: str) -> bool:
        return self.topic(name) in self.topics


def _metadata(path: Path) -> dict:
    if not path.exists():
        return {}
    from pm5dof_graph.text_files import read_yaml

    alone = "read the .mcap file alone by naming it"
    try:
        metadata = read_yaml(path, "a bag's metadata.yaml", BagError)
    except BagError as exc:
        raise BagError(f"{exc}; {alone}") from None
    if metadata is None:
        return {}
    info = metadata.get("rosbag2_bagfile_information") if isinstance(metadata, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: not a rosbag2 metadata.yaml (no rosbag2_bagfile_information mapping); {alone}")
    for key, kind, what in (("custom_data", dict, "a mapping"), ("topics_with_message_count", list, "a list"),
                            ("files", list, "a list")):
        if info.get(key) is not None and not isinstance(info[key], kind):
            raise BagError(f"{path}: rosbag2_bagfile_information.{key} is not {what} "
                           f"({type(info[key]).__name__} {str(info[key])[:40]!r}); {alone}")
    return metadata


def _mcap_file(path: Path) -> tuple[Path, dict]:
    if path.is_file():
        return path, _metadata(path.parent / "metadata.yaml")
    if not path.is_dir():
        raise BagError(f"{path}: no such bag (give a bag folder with metadata.yaml, or an .mcap file)")
    metadata = _metadata(path / "metadata.yaml")
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: no .mcap file in this folder (is it a pm5dof bag?)")
    return files[0], metadata


class _Decoder:
    """Bytes -> dict of field values by a schema: the codec where it can, mcap_ros2's decoder otherwise."""

    def __init__(self, schema):
        text = schema.data.decode("utf-8", errors="replace")
        try:
            self.layout = codec.layout_from_schema(text)
            self.fields, self.fast = [name for name, _ in self.layout], True
        except codec.UnsupportedType:
            from mcap_ros2.decoder import DecoderFactory

            self.layout, self.fast = None, False
            self._decode = DecoderFactory().decoder_for("cdr", schema)
            self.fields = [name for name, _ in codec.schema_fields(text)]
        self.type_name = schema.name

    def __call__(self, data: bytes) -> dict:
        if self.fast:
            return codec.decode(self.type_name, data, self.layout)
        message = self._decode(data)
        return {name: getattr(message, name, None) for name in self.fields}


def decoder_for(schema) -> _Decoder:
    return _Decoder(schema)


def _stacked(decode: _Decoder, raw: list) -> dict:
    """The fields of messages the codec decodes one by one (a layout with a sequence), stacked as the columns of
    any other topic are: a header as its stamps, a sequence as a row per message (ValueError when they differ in
    length)."""
    messages = [decode(data) for data in raw]
    columns = {}
    for name in decode.fields:
        values = [message[name] for message in messages]
        columns[name] = np.array([value[0] for value in values] if name == "header" else values)
    return columns


class LazyFields(Mapping):
    """The fields of a topic decoded by mcap_ros2 (a nested type: the scene's MarkerArray), decoded when first
    asked for: reading a bag for its metrics does not pay for its 3D scene."""

    def __init__(self, decode, raw: list, names: list):
        self._decode, self._raw, self._names, self._fields = decode, raw, names, None

    def _decoded(self) -> dict:
        if self._fields is None:
            messages = [self._decode(data) for data in self._raw]
            self._fields = {name: _object_array([m[name] for m in messages]) for name in self._names}
        return self._fields

    def __getitem__(self, name):
        return self._decoded()[name]

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def _object_array(values: list) -> np.ndarray:
    array = np.empty(len(values), dtype=object)
    array[:] = values
    return array




def count_problems(info: dict, counts: dict) -> list[str]:
    """Where metadata.yaml's message counts disagree with the file: fewer held than listed (a file cut after its
    metadata was written, or metadata that lies), or more held than a bag marked complete lists; and the topics the
    file holds that a metadata.yaml listing topics leaves out (a metadata.yaml cut mid-way, or written for
    another file)."""
    complete = str((info.get("custom_data") or {}).get("complete")) == "true"
    differ, listed_topics = [], set()
    for entry in info.get("topics_with_message_count") or []:
        try:
            topic, listed = entry["topic_metadata"]["name"], int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
        listed_topics.add(topic)
        held = counts.get(topic, 0)
        if held < listed or (complete and held > listed):
            differ.append(f"{topic} {held} of {listed}")
    problems = []
    if differ:
        problems.append(f"metadata.yaml's message counts disagree with the file on {len(differ)} topic(s) (held of "
                        f"listed: {', '.join(differ)})")
    unlisted = sorted(topic for topic, held in counts.items() if held and topic not in listed_topics)
    if info.get("topics_with_message_count") and unlisted:
        problems.append(f"metadata.yaml does not list {len(unlisted)} topic(s) the file holds ({', '.join(unlisted)}): "
                        f"damaged, cut, or written for another file")
    return problems


def open_bag(path) -> tuple[Path, dict, dict]:
    """(the .mcap file, metadata.yaml's bag information, its custom data) of a bag folder or an .mcap file; BagError
    for a path that is neither, or a file that is not MCAP."""
    path = Path(path)
    mcap_path, metadata = _mcap_file(path)
    with open(mcap_path, "rb") as stream:
        if stream.read(8) != MAGIC:
            raise BagError(f"{mcap_path}: not an MCAP file (bad magic bytes)")
    info = metadata.get("rosbag2_bagfile_information", {}) if isinstance(metadata, dict) else {}
    return mcap_path, metadata, info


def bag_info(path) -> Run:
    """A bag's metadata as a :class:`Run` without its messages (its ``custom_data``: the scenario, the laws, the
    parameters the run had), read without the MCAP file's contents."""
    path = Path(path)
    _, metadata, info = open_bag(path)
    return Run(path, {}, metadata, parsed_custom(info))


def end_problems(info: dict, metadata: dict, counts: dict) -> list[str]:
    """What a bag's metadata says of it after its messages are read: message counts that disagree with what was
    read (``counts``: topic -> messages), messages the recorder missed, a bag marked incomplete, no metadata."""
    custom = info.get("custom_data") or {}
    problems = count_problems(info, counts)
    if custom.get("missing_messages"):
        try:
            missing = json.loads(custom["missing_messages"])
            problems.append("the recorder did not receive every message the plant ran: missing "
                            + ", ".join(f"{count} on {topic}" for topic, count in missing.items()))
        except (ValueError, AttributeError):
            problems.append(f"the recorder did not receive every message ({custom['missing_messages']})")
    if custom.get("complete") == "false":
        problems.append("the bag's metadata marks it incomplete (status: " + custom.get("status", "unknown") + ")")
    if not metadata:
        problems.append("no metadata.yaml beside the MCAP file, or an empty one")
    return problems


def parsed_custom(info: dict) -> dict:
    """metadata.yaml's custom data, its JSON values (``parameters``, ``run``) parsed."""
    custom = dict(info.get("custom_data") or {})
    for key in ("parameters", "run"):
        if isinstance(custom.get(key), str):
            try:
                custom[key] = json.loads(custom[key])
            except ValueError:
                pass
    return custom


def misfit_problems(state) -> list[str]:
    return [f"{topic}: {count} message(s) do not fit its schema and were left out"
            for topic, count in state.misfits.items()]


def read_run(path, keep_raw: bool = False, fields: dict | None = None) -> Run:
    """The run in a bag folder or .mcap file, every topic as numpy columns (``fields``: topic name of the table ->
    the fields to decode, the other topics left out; None: everything), read chunk by chunk
    (``pm5dof_bag.columns``)."""
    path = Path(path)
    mcap_path, metadata, info = open_bag(path)
    namespace = (info.get("custom_data") or {}).get("namespace") or DEFAULT_NAMESPACE
    wanted = None if fields is None else {resolve(name, namespace): (None if names is None else set(names))
                                          for name, names in fields.items()}
    reader = McapColumns(mcap_path, wanted, raw=keep_raw)
    parts: dict[str, list] = {}
    try:
        for block in reader.blocks():
            parts.setdefault(block.topic, []).append(block)
    except Damage as exc:
        raise BagError(f"{mcap_path}: {exc}") from None
    state = reader.state
    problems = list(state.problems) + misfit_problems(state)
    if not parts and problems:
        raise BagError(f"{mcap_path}: nothing readable: {problems[0]}")
    topics = {}
    for topic in state.order:
        if topic not in parts:
            continue
        blocks = parts.pop(topic)
        stamps = np.concatenate([b.stamps for b in blocks])
        receive = np.concatenate([b.receive_times for b in blocks])
        raw = [data for b in blocks for data in (b.raw or [])]
        if reader.is_raw(topic):
            decode = decoder_for(reader.schema_of(topic))
            if decode.fast:  # the codec's layout, with a sequence (joint_states): no columns, decoded one by one
                try:
                    columns = _stacked(decode, raw)
                except ValueError as exc:  # sequences of different lengths do not stack
                    problems.append(f"{topic}: skipped, its messages do not fit its schema ({exc})")
                    continue
            else:
                columns = LazyFields(decode, raw, decode.fields)
            raw = raw if keep_raw else []
        else:
            columns = {name: np.concatenate([b.fields[name] for b in blocks]) for name in blocks[0].fields}
        topics[topic] = TopicData(topic, state.types[topic], stamps, receive, columns, raw)
    problems += end_problems(info, metadata, state.counts)
    return Run(path, topics, metadata, parsed_custom(info), partial=bool(problems), problems=problems)
