"""The reader the workbench had before it read bags as columns: mcap's own NonSeekingReader, one message at a time,
each decoded by ``pm5dof_graph.codec``. Kept in the tests as the oracle the column reader and the streaming summary
are held to, bit for bit (``test_columns.py``)."""
from __future__ import annotations

import json

import numpy as np
from mcap.reader import NonSeekingReader

from pm5dof_bag.reader import BagError, LazyFields, Run, TopicData, _mcap_file, _object_array, decoder_for


def damage(exc: Exception) -> str:
    """What a parse failure says, in one line, whatever library raised it (struct, zstd, lz4, mcap)."""
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def count_problems(info: dict, topics: dict) -> list[str]:
    complete = str((info.get("custom_data") or {}).get("complete")) == "true"
    differ, named = [], set()
    for entry in info.get("topics_with_message_count") or []:
        try:
            topic, listed = entry["topic_metadata"]["name"], int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
        named.add(topic)
        held = len(topics[topic]) if topic in topics else 0
        if held < listed or (complete and held > listed):
            differ.append(f"{topic} {held} of {listed}")
    unlisted = sorted(topic for topic in topics if len(topics[topic]) and topic not in named)
    extra = [f"metadata.yaml does not list {len(unlisted)} topic(s) the file holds ({', '.join(unlisted)}): "
             f"damaged, cut, or written for another file"] if info.get("topics_with_message_count") and unlisted else []
    if not differ:
        return extra
    return [f"metadata.yaml's message counts disagree with the file on {len(differ)} topic(s) (held of listed: "
            f"{', '.join(differ)})", *extra]


def read_run(path, keep_raw: bool = False) -> Run:
    from pathlib import Path

    path = Path(path)
    mcap_path, metadata = _mcap_file(path)
    info = metadata.get("rosbag2_bagfile_information", {}) if isinstance(metadata, dict) else {}
    custom = dict(info.get("custom_data") or {})
    problems = []
    collected: dict[str, dict] = {}
    with open(mcap_path, "rb") as stream:
        if stream.read(8) != b"\x89MCAP0\r\n":
            raise BagError(f"{mcap_path}: not an MCAP file (bad magic bytes)")
        stream.seek(0)
        reader = NonSeekingReader(stream, validate_crcs=True)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic not in collected:
                    if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                        problems.append(f"{channel.topic}: skipped, not CDR with a ros2msg schema "
                                        f"({channel.message_encoding}, {schema.encoding if schema else 'no schema'})")
                        collected[channel.topic] = None
                        continue
                    collected[channel.topic] = {"type": schema.name, "decode": decoder_for(schema), "messages": [],
                                                "stamps": [], "receive": [], "raw": []}
                entry = collected[channel.topic]
                if entry is None:
                    continue
                if entry["decode"].fast:
                    entry["messages"].append(entry["decode"](message.data))
                else:
                    entry["messages"].append(bytes(message.data))  # decoded when asked for (LazyFields)
                entry["stamps"].append(message.publish_time)
                entry["receive"].append(message.log_time)
                if keep_raw:
                    entry["raw"].append(bytes(message.data))
        except Exception as exc:  # noqa: BLE001 - any failure to parse the byte stream is damage: keep what came before
            read = sum(len(entry["messages"]) for entry in collected.values() if entry)
            problems.append(f"{mcap_path.name} ends early or is damaged near byte {stream.tell()} of "
                            f"{mcap_path.stat().st_size} ({damage(exc)}); read the {read} messages before it")
    collected = {topic: entry for topic, entry in collected.items() if entry is not None}
    if not collected and problems:
        raise BagError(f"{mcap_path}: nothing readable: {problems[0]}")
    topics = {}
    for topic, entry in collected.items():
        if not entry["decode"].fast:
            topics[topic] = TopicData(topic, entry["type"], np.array(entry["stamps"], dtype=np.int64),
                                      np.array(entry["receive"], dtype=np.int64),
                                      LazyFields(entry["decode"], entry["messages"], entry["decode"].fields),
                                      entry["raw"])
            continue
        try:
            fields = {}
            for name in entry["decode"].fields:
                values = [m[name] for m in entry["messages"]]
                if name == "header" and entry["decode"].fast:
                    values = [v[0] for v in values]
                fields[name] = np.array(values) if entry["decode"].fast else _object_array(values)
        except ValueError as exc:  # messages of one topic that do not stack: its schema or data are damaged
            problems.append(f"{topic}: skipped, its messages do not fit its schema ({exc})")
            continue
        topics[topic] = TopicData(topic, entry["type"], np.array(entry["stamps"], dtype=np.int64),
                                  np.array(entry["receive"], dtype=np.int64), fields, entry["raw"])
    problems += count_problems(info, topics)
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
    for key in ("parameters", "run"):
        if isinstance(custom.get(key), str):
            try:
                custom[key] = json.loads(custom[key])
            except ValueError:
                pass
    return Run(path, topics, metadata, custom, partial=bool(problems), problems=problems)
