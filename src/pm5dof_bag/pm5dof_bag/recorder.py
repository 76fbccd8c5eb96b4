"""The recorder node: every topic of the graph into a rosbag2-layout MCAP bag (pm5dof_bag.writer).

It reports ready once every topic has its publisher, so the plant's sample 0 is recorded. When the plant
reports the end of the run it waits until each per-sample topic has as many messages as the plant has
samples (up to ``finish_timeout``), then closes the bag. SIGINT/SIGTERM close it too, marked incomplete.
The run's description (scenario, parameters, git commit) is passed as JSON in ``run_info`` and stored in the
bag's metadata (``custom_data``).
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from pm5dof_graph import codec, exits, handshake, lines, spin, status, topics
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_graph.topics import PER_SAMPLE

from .writer import BagWriter, qos_yaml

# In realtime mode the FK and the controller answer only the newest sample: fewer messages, by design.
ANSWERS = ("estimate", "command")
# The scene node's topics: each frame is published on both, and the last frame is waited for on both
FRAME_TOPICS = ("scene", "tracking_error")
# After Ctrl-C: the bag is finalised once nothing has come for DRAIN_QUIET s, or DRAIN_LIMIT s on (within the
# supervisor's 10 s grace before it kills a node)
DRAIN_QUIET, DRAIN_LIMIT = 0.3, 8.0
# Room kept on the bag's disk for the recorder's last words: a disk that fills takes the bag's next chunk and the
# logs with it, and this file, given back at the first write error, lets the recorder say what happened in full,
# close the bag and exit with its code (without it the error line itself could not be written, under load)
RESERVE = ".space-reserve"
RESERVE_BYTES = 256 * 1024



class RecorderNode(GraphNode):
    def __init__(self, graph, name: str = "recorder"):
        super().__init__(graph, name)
        p = self.params
        if not p["output"]:
            raise ParameterError("recorder: parameter 'output' (the bag folder) is required")
        try:
            run_info = json.loads(p["run_info"])
            if not isinstance(run_info, dict):
                raise ValueError("not an object")
        except ValueError as exc:
            raise ParameterError(f"recorder: parameter 'run_info' must be a JSON object: {exc}") from exc
        self.bag = BagWriter(p["output"], chunk_size=p["chunk_size"])
        self.bag.custom_data.update({key: value if isinstance(value, str) else json.dumps(value)
                                     for key, value in run_info.items()})
        self.bag.custom_data.setdefault("namespace", self.get_namespace())
        self.recorded = {}  # table name -> the absolute topic the bag records it under
        running = graph.present(p)  # a topic of a node the run leaves out (--no-scene) is not in the bag at all
        for table_name in (name for name in self.row.subscribes if graph.published_by[name] in running):
            topic = self.resolved(table_name)
            self.recorded[table_name] = topic
            self.bag.add_topic(topic, topics.type_name(table_name), qos_yaml(
                "reliable", topics.durability(table_name), topics.qos_for(table_name).depth))
            self.reader(table_name, self.writer_for(table_name, topic))
        self.bag.write_metadata(complete=False)
        self.reserve = Path(p["output"]) / RESERVE
        try:
            with open(self.reserve, "wb") as handle:
                handle.write(b"\0" * RESERVE_BYTES)
        except OSError:
            self.release_reserve()  # a disk that cannot spare it: the pre-flight's estimate said it fits
        # the newest stamp of truth and of each of the scene node's topics: its last frame is waited for too
        self.truth_stamp, self.frame_stamps = None, {name: None for name in FRAME_TOPICS}
        self.gate = handshake.StartGate(self, p, timeout=p["start_timeout"])
        self.finish_timeout = p["finish_timeout"]
        self.expected = None
        self.heard = False  # the plant's first measurement: the recorder's own start line (an external plant's run)
        self.realtime = False
        self.finish_deadline = None
        self.status, self.reason = status.STARTING, ""
        self.draining, self.last_write = None, time.monotonic()  # after an interrupt: until when it may still write

    def writer_for(self, name, topic):
        offset = codec.stamp_offset(topics.type_name(name))

        def write(data: bytes) -> None:
            if self.bag.closed:  # finalised, or stopped by a write error: what still arrives is not recorded
                return
            started = self.probe.start()
            stamp = codec.stamp_of(data, offset)
            try:
                self.bag.write(topic, data, time.time_ns(), stamp)
            except OSError as exc:  # a full disk, a folder gone, a read-only file system
                self.write_failed(exc, stamp)
                return
            self.last_write = time.monotonic()
            self.probe.stop("write", name, -1, started)
            if name == "leg_state" and not self.heard:  # the run has started: said for a plant with no log here
                self.heard = True
                print(lines.started(self.get_name()), flush=True)
            if name in FRAME_TOPICS:
                newest = self.frame_stamps[name]
                self.frame_stamps[name] = stamp if newest is None else max(newest, stamp)
            elif name == "truth":
                self.truth_stamp = stamp if self.truth_stamp is None else max(self.truth_stamp, stamp)
            if name == "diagnostics":
                message = codec.decode(topics.type_name("diagnostics"), data)
                self.status, self.reason = message["status"], message["reason"]
                if status.ended(self.status) and self.expected is None:
                    self.expected = message["samples"]
                    self.realtime = message["mode"] == "realtime"
                    self.finish_deadline = time.monotonic() + self.finish_timeout
        return write

    def counts(self) -> dict[str, int]:
        return {name: self.bag.topics[self.recorded[name]]["count"] for name in PER_SAMPLE}

    def scene_drawn(self) -> bool:
        """True once the scene node's frame of the last truth sample is in, on each of its topics (the scene and
        the tracking error come on two topics, in either order), or when no scene node runs (a frame is drawn at
        a display rate, not per sample: its last frame, of the last sample, is the one waited for)."""
        if "scene" not in self.recorded or self.count_publishers(self.recorded["scene"]) == 0:
            return True
        return self.truth_stamp is not None and all(
            stamp is not None and stamp >= self.truth_stamp for stamp in self.frame_stamps.values())

    def poll(self) -> None:
        self.gate.poll()
        if self.expected is None or self.done:
            return
        counts = self.counts()
        if self.realtime:
            # the answers come in for a moment after the plant's end; then what is there is the record
            counts = {name: count for name, count in counts.items() if name not in ANSWERS}
            if time.monotonic() < self.finish_deadline - self.finish_timeout + 1.0:
                return
        complete = all(count >= self.expected for count in counts.values()) and self.scene_drawn()
        if complete or time.monotonic() > self.finish_deadline:
            # nothing lost silently: what the plant says it ran against what arrived, per topic, into the bag
            short = {self.recorded[name]: self.expected - count for name, count in counts.items()
                     if count < self.expected}
            note = ""
            if short:
                note = (f"missing messages of the {self.expected} samples the plant ran: "
                        + ", ".join(f"{topic} {missing}" for topic, missing in short.items()))
                self.bag.custom_data["missing_messages"] = json.dumps(short)
                print(f"recorder: after {self.finish_timeout:g} s still {note}", file=sys.stderr, flush=True)
            self.finalise(complete=not short and self.status == status.FINISHED, note=note)

    def write_failed(self, exc: OSError, stamp_ns: int) -> None:
        """Stop recording at the first write error: the traceback into this node's log, then one line saying
        what failed, where and what can be read, and exit 4 (the supervisor stops the run and shows that line)."""
        import traceback

        self.release_reserve()  # room for what follows
        try:
            traceback.print_exc(file=sys.stdout)  # the log keeps the detail; the terminal gets the line below
            sys.stdout.flush()
        except OSError:
            pass
        bag = self.bag.folder
        try:
            self.bag.close(complete=False)  # marks it closed even when it fails
        except OSError:
            pass  # the same disk: the file stays as it is, readable up to its last complete chunk
        spin.say(f"error: recorder: cannot write the bag ({exc.strerror or exc}) at t = {stamp_ns / 1e9:.3f} s; the "
                 f"part written is readable: {bag} (pm5dof-analyze reads it; a clean copy: python -m "
                 f"pm5dof_bag.recover {bag} <new folder>)", stderr=True)
        self.done = True
        self.exit_code = exits.DISK

    def release_reserve(self) -> None:
        try:
            os.unlink(self.reserve)
        except OSError:
            pass

    def finalise(self, complete: bool, note: str = "") -> None:
        self.bag.custom_data["status"] = status.name(self.status)
        self.bag.custom_data["reason"] = "; ".join(part for part in (self.reason, note) if part)
        self.bag.close(complete=complete)
        self.release_reserve()
        print(f"recorder: wrote {self.bag.folder} ({sum(self.counts().values())} per-sample messages, "
              f"{'complete' if complete else 'INCOMPLETE'})", flush=True)
        self.done = True
        self.exit_code = exits.DONE if complete else exits.FAILED

    def on_interrupt(self) -> None:
        """Ctrl-C: go on writing what has reached this node (it may lag the loop, which runs at a higher priority)
        until nothing more comes (``settled``), then finalise the bag marked incomplete."""
        if not status.ended(self.status):  # stopped before the plant's end reached it (or before its first report)
            self.status = status.INTERRUPTED
        self.draining = time.monotonic() + DRAIN_LIMIT

    def settled(self) -> bool:
        """After an interrupt: True once the bag is closed; it is closed when no message has come for DRAIN_QUIET
        seconds (the others have stopped and everything queued for this node is written) or after DRAIN_LIMIT."""
        if self.bag.closed or self.draining is None:
            return True
        now = time.monotonic()
        if now - self.last_write >= DRAIN_QUIET or now >= self.draining:
            self.finalise(complete=False, note="recorder interrupted")
        return self.bag.closed

    def close(self) -> None:
        if not self.bag.closed:
            self.finalise(complete=False)
        self.release_reserve()  # also when a finalise failed on a full disk
