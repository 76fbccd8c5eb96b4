"""A bag of the plain closed loop (``pm5dof_control.simulation``): the messages the graph's nodes would publish for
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

import numpy as np

from pm5dof_graph import codec, status, topics

from .writer import BagWriter, qos_yaml

DEPTH = {"diagnostics": 100}  # the recorder's QoS depths (pm5dof_graph.topics.qos_profiles), without rclpy
STREAM_DEPTH = 10000
DIAGNOSTICS_EVERY = 100  # samples, as the plant node reports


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
            durability = "transient_local" if name == "diagnostics" else "volatile"
            self.bag.add_topic(self.topic[name], type_name, qos_yaml("reliable", durability,
                                                                     DEPTH.get(name, STREAM_DEPTH)))
        self.bag.write_metadata(complete=False)
        self.rejected = 0

    def write(self, name: str, stamp_ns: int, values: dict) -> None:
        data = codec.encode(topics.type_name(name), values)
        self.bag.write(self.topic[name], data, time.time_ns(), stamp_ns)

    def sample(self, k: int, period_ns: int, reference, lengths, rates, truth, estimate, command: dict,
               applied: dict) -> None:
        """The messages of sample k. ``reference``: (q, qd, qdd); ``truth``: (q, qd, gamma); ``estimate``: None
        or (q, qd, gamma, source, valid, iterations); ``command``: force and law; ``applied``: force, friction,
        disturbance and whether the command was refused."""
        stamp = k * period_ns
        header = (stamp, "base")
        q_d, qd_d, qdd_d = reference
        self.write("reference", stamp, dict(header=header, sample=k, q=q_d, qd=qd_d, qdd=qdd_d))
        self.write("leg_state", stamp, dict(header=header, sample=k, length=lengths, velocity=rates))
        self.write("clock", stamp, dict(clock=stamp))
        q, qd, gamma = truth
        self.write("truth", stamp, dict(header=header, sample=k, q=q, qd=qd, gamma=gamma, source="truth",
                                        valid=True, iterations=0))
        if estimate is not None:
            q_hat, qd_hat, gamma_hat, source, valid, iterations = estimate
            self.write("estimate", stamp, dict(header=header, sample=k, q=q_hat, qd=qd_hat, gamma=gamma_hat,
                                               source=source, valid=bool(valid), iterations=int(iterations)))
        self.write("command", stamp, dict(header=header, sample=k, force=np.asarray(command["force"], dtype=float),
                                          controller=command["controller"]))
        self.rejected += bool(applied["rejected"])
        self.write("plant_input", stamp, dict(header=header, sample=k, force=applied["force"],
                                              friction=applied["friction"], disturbance=applied["disturbance"],
                                              command_rejected=bool(applied["rejected"])))
        if k % DIAGNOSTICS_EVERY == 0:
            self.diagnostics(k, period_ns, status.RUNNING, "")

    def diagnostics(self, samples: int, period_ns: int, state: int, reason: str) -> None:
        self.write("diagnostics", samples * period_ns, dict(
            header=(samples * period_ns, "base"), sample=samples, mode="lockstep", samples=samples, late_commands=0,
            missing_commands=0, rejected_commands=self.rejected, status=state, reason=reason))

    def close(self, samples: int, period_ns: int, reason: str = "") -> None:
        """The plant's last report (finished, or stopped with ``reason``), then the bag closed."""
        state = status.STOPPED if reason else status.FINISHED
        self.diagnostics(samples, period_ns, state, reason)
        self.bag.custom_data["status"] = status.name(state)
        self.bag.custom_data["reason"] = reason
        self.bag.close(complete=not reason)
