"""Does rclpy and Fast DDS's message path grow a process's memory? (issue 35: the plant's resident memory grows.)

    python benchmarks/dds_memory.py [--seconds 120] [--executor events|single]

Two processes, as the plant and the recorder: one publishes the plant's five per-sample streams (raw CDR of a
LegState, the graph's stream QoS: reliable, keep last 10,000) at about 1 kHz, the other takes them raw. Each prints
its resident memory (VmRSS) every 10 s, and at the end the growth per minute after the first 10 s. With the
graph's EventsExecutor (the default) or the single-threaded one.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def resident_mb() -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def run(role: str, seconds: float, executor_kind: str) -> None:
    import numpy as np
    import rclpy
    from rclpy.node import Node

    from pm5dof_graph import codec, messages, topics

    rclpy.init()
    node = Node(f"dds_memory_{role}")
    if executor_kind == "events":
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor()
    else:
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor()
    executor.add_node(node)
    kind = topics.type_name("leg_state")
    names = [f"/dds_memory/stream{i}" for i in range(5)]
    message_class = topics.message_class(kind)
    received = [0]
    if role == "publisher":
        publishers = [node.create_publisher(message_class, name, topics.stream_qos()) for name in names]
        time.sleep(2.0)  # the subscriber matches
    else:
        for name in names:
            node.create_subscription(message_class, name, lambda _: received.__setitem__(0, received[0] + 1),
                                     topics.stream_qos(), raw=True)
    began, next_report, k, memory = time.monotonic(), 0.0, 0, []
    while time.monotonic() - began < (seconds if role == "publisher" else seconds + 4.0):
        if role == "publisher":
            data = codec.encode(kind, messages.leg_state(k, 1_000_000, np.ones(5), np.ones(5)))
            for publisher in publishers:
                publisher.publish(data)
            k += 1
            executor.spin_once(timeout_sec=0)
            time.sleep(0.0008)
        else:
            executor.spin_once(timeout_sec=0.1)
        elapsed = time.monotonic() - began
        if elapsed >= next_report:
            memory.append((elapsed, resident_mb()))
            count = k * 5 if role == "publisher" else received[0]
            print(f"{role}: t = {elapsed:5.1f} s, {count} messages, VmRSS {memory[-1][1]:.1f} MB", flush=True)
            next_report += 10.0
    later = [(t, m) for t, m in memory if t >= 10.0]
    if len(later) >= 2:
        slope = np.polyfit([t for t, _ in later], [m for _, m in later], 1)[0] * 60
        print(f"{role}: growth after 10 s {slope:+.3f} MB/min ({executor_kind} executor)", flush=True)
    node.destroy_node()
    rclpy.shutdown()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--executor", choices=("events", "single"), default="events")
    parser.add_argument("--role", choices=("publisher", "subscriber"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        run(args.role, args.seconds, args.executor)
        return 0
    from pm5dof_graph.domains import reserve_domain

    domain, _lock = reserve_domain()
    environment = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    command = [sys.executable, __file__, "--seconds", str(args.seconds), "--executor", args.executor, "--role"]
    subscriber = subprocess.Popen([*command, "subscriber"], env=environment)
    time.sleep(1.0)
    publisher = subprocess.run([*command, "publisher"], env=environment)
    subscriber.wait(timeout=60)
    return publisher.returncode or subscriber.returncode


if __name__ == "__main__":
    sys.exit(main())
