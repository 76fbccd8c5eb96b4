"""A bag of the plain closed loop (``pm5dof_loop.simulation``): the messages the graph's nodes would publish for
the same samples, in the same topics, types and CDR encoding, written as the recorder writes them (rosbag2
layout, MCAP), so that ``pm5dof-analyze``, the plots and stock tools read a plain-loop run as they read a graph's.

Each message's log time is the wall time at which the loop produced it (the bag's real-time factor is the loop's
speed, its latencies the loop's own), its publish time the sample's t_k. The bag says ``layout: plain`` in its
metadata. The values are those of the graph in lockstep, which the plain loop reproduces bit for bit.
"""
from __future__ import annotations

import json
import os
import time

from pm5dof_graph import codec, messages, status, topics

from .writer import BagWriter, qos_yaml

DEPTH = {"diagnostics": 100}  # the recorder's QoS depths (pm5dof_graph.topics.qos_profiles), without rclpy
STREAM_DEPTH = 10000


class LoopRecorder:
    """``simulate(..., recorder=LoopRecorder(folder, run_info))`` records the loop; ``close`` ends the bag."""

    def __init__(self, folder: str | os.PathLike, run_info: dict, namespace: str = topics.DEFAULT_NAMESPACE):
        self.bag = BagWriter(folder)
        self.bag.custom_data.update({key: value if isinstance(value, str) else json.dumps(value)
                                     for key, value in {**run_info, "layout": "plain"}.items()})
        self.bag.custom_data.setdefault("namespace", namespace)
        self.topic = {}
        for name in topics.RECORDED:
            _, type_name = topics.TOPICS[name]
            self.topic[name] = topics.resolve(name, namespace)
            self.bag.add_topic(self.topic[name], type_name, qos_yaml("reliable", topics.durability(name),
                                                                     DEPTH.get(name, STREAM_DEPTH)))
        self.bag.write_metadata(complete=False)
        self.rejected = 0

    def write(self, name: str, stamp_ns: int, values: dict) -> None:
        data = codec.encode(topics.type_name(name), values)
        self.bag.write(self.topic[name], data, time.time_ns(), stamp_ns)

    def sample(self, k: int, period_ns: int, reference, lengths, rates, truth, estimate, command: dict,
               applied: dict) -> None:
        """The messages of sample k, as the graph's nodes build them (``pm5dof_graph.messages``). ``reference``:
        (q, qd, qdd); ``truth``: (q, qd, gamma); ``estimate``: None or a ``pm5dof_fk.estimators.Estimate``;
        ``command``: force and law; ``applied``: force, friction, disturbance and whether the command was
        refused."""
        stamp = k * period_ns
        self.write("reference", stamp, messages.reference(k, period_ns, *reference))
        self.write("leg_state", stamp, messages.leg_state(k, period_ns, lengths, rates))
        self.write("clock", stamp, messages.clock(k, period_ns))
        self.write("truth", stamp, messages.truth(k, period_ns, *truth))
        if estimate is not None:
            self.write("estimate", stamp, messages.estimate(k, period_ns, estimate))
        self.write("command", stamp, messages.command(k, period_ns, command["force"], command["controller"]))
        self.rejected += bool(applied["rejected"])
        self.write("plant_input", stamp, messages.plant_input(k, period_ns, applied["force"], applied["friction"],
                                                              applied["disturbance"], applied["rejected"]))
        self.write("joint_states", stamp, messages.joint_states(k, period_ns, lengths, rates, applied["force"]))
        if k % messages.DIAGNOSTICS_EVERY == 0:
            self.diagnostics(k, period_ns, status.RUNNING, "")

    def diagnostics(self, samples: int, period_ns: int, state: int, reason: str) -> None:
        self.write("diagnostics", samples * period_ns, messages.diagnostics(samples, period_ns, "lockstep", 0, 0,
                                                                            self.rejected, state, reason))

    def close(self, samples: int, period_ns: int, reason: str = "") -> None:
        """The plant's last report (finished, or stopped with ``reason``), then the bag closed."""
        state = status.STOPPED if reason else status.FINISHED
        self.diagnostics(samples, period_ns, state, reason)
        self.bag.custom_data["status"] = status.name(state)
        self.bag.custom_data["reason"] = reason
        self.bag.close(complete=not reason)
