"""Writing a run as a rosbag2 bag with MCAP storage: a folder with ``metadata.yaml`` and ``<name>_0.mcap``.

The MCAP file uses the ``ros2`` profile, ``ros2msg`` schemas and ``cdr`` message encoding, as rosbag2's MCAP
plugin writes it, so stock tools (``ros2 bag info``, rosbags, the mcap CLI, Foxglove) read it. Messages go into
small zstd chunks, so a recorder killed mid-run leaves all but the last chunk recoverable (``mcap recover``,
or ``pm5dof_bag.reader``, which reads a file without its summary). ``metadata.yaml`` (rosbag2 format version 9)
is written at the start, marked incomplete, and rewritten when the bag is closed.

Times: ``log_time`` is the wall-clock time the recorder received a message (ns since the epoch; it gives the
real-time factor and the latencies), ``publish_time`` the message's own stamp (sim time t_k).
"""
from __future__ import annotations

import os
from pathlib import Path

import yaml

from .schemas import schema_text, type_hash

ROS_DISTRO = "jazzy"
INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_yaml(reliability: str, durability: str, depth: int) -> list[dict]:
    return [{"history": "keep_last", "depth": depth, "reliability": reliability, "durability": durability,
             "deadline": INFINITE, "lifespan": INFINITE, "liveliness": "automatic",
             "liveliness_lease_duration": INFINITE, "avoid_ros_namespace_conventions": False}]


# The MCAP writers' own default (the C++ McapWriterOptions::chunkSize, which rosbag2's mcap storage and Foxglove's
# SDK use): 768 KiB. The writer keeps an index entry per chunk until it writes the summary at the end, so the
# chunk size sets how the recorder's memory grows with a run's length (64 KiB chunks: about 1 MB a minute at
# 1 kHz, docs/robustness.md); a recorder killed mid-run leaves its bag readable to the last complete chunk.
CHUNK_SIZE = 768 * 1024

def check_new_folder(folder: Path) -> None:
    """FileExistsError unless ``folder`` is free for a new bag: not there, or an empty folder."""
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise FileExistsError(f"{folder} exists and is not empty: choose a new output folder")


class BagWriter:
    """A rosbag2-layout MCAP bag being written. ``add_topic`` then ``write``; ``close`` finalises."""

    def __init__(self, folder: str | os.PathLike, chunk_size: int = CHUNK_SIZE):
        self.folder = Path(folder)
        check_new_folder(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.file_name = f"{self.folder.name}_0.mcap"
        self._stream = open(self.folder / self.file_name, "wb")
        from mcap.writer import CompressionType, Writer  # here: the nodes that only read CHUNK_SIZE start faster

        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="pm5dof recorder")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, dict] = {}  # topic -> {id, type, count, qos}
        self.first_time: int | None = None
        self.last_time: int | None = None
        self.custom_data: dict[str, str] = {}
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos: list[dict]) -> int:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=schema_text(type_name).encode())
        channel = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False),
                      "topic_type_hash": type_hash(type_name)})
        self.topics[topic] = {"id": channel, "type": type_name, "count": 0, "qos": qos}
        return channel

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int) -> None:
        entry = self.topics[topic]
        self._writer.add_message(channel_id=entry["id"], log_time=log_time, data=data, publish_time=publish_time,
                                 sequence=entry["count"])
        entry["count"] += 1
        if self.first_time is None or log_time < self.first_time:
            self.first_time = log_time
        if self.last_time is None or log_time > self.last_time:
            self.last_time = log_time

    def metadata(self, complete: bool) -> dict:
        start = self.first_time or 0
        duration = max(0, (self.last_time or 0) - start)
        count = sum(t["count"] for t in self.topics.values())
        custom = {**self.custom_data, "complete": "true" if complete else "false"}
        return {"rosbag2_bagfile_information": {
            "version": 9,
            "storage_identifier": "mcap",
            "relative_file_paths": [self.file_name],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": entry["type"], "serialization_format": "cdr",
                                    "offered_qos_profiles": entry["qos"],
                                    "type_description_hash": type_hash(entry["type"])},
                 "message_count": entry["count"]}
                for topic, entry in self.topics.items()],
            "compression_format": "",
            "compression_mode": "",
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": custom,
            "ros_distro": ROS_DISTRO,
        }}

    def write_metadata(self, complete: bool) -> None:
        temporary = self.folder / "metadata.yaml.tmp"
        temporary.write_text(yaml.safe_dump(self.metadata(complete), sort_keys=False))
        os.replace(temporary, self.folder / "metadata.yaml")

    def close(self, complete: bool = True) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:  # a failed finish (a full disk) still closes the file and marks the metadata
            try:
                self._stream.close()
            except OSError:
                pass
            self.write_metadata(complete)
