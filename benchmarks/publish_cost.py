#!/usr/bin/env python3
"""Cost of one rclpy publish of a pre-serialized message as the number of subscriber processes grows.

    python benchmarks/publish_cost.py [--messages 3000] [--readers 1 2 3]
Starts N subscriber processes (raw, reliable, EventsExecutor, as the graph's nodes), then publishes every
0.5 ms and times each publish() call. Prints the median and 90th percentile per reader count.
"""
import argparse
import os
import subprocess
import sys
import time


def node_options():
    from rclpy.parameter import Parameter

    return dict(enable_rosout=False, start_parameter_services=False,
                parameter_overrides=[Parameter("start_type_description_service", value=False)])


def sink(count: int) -> None:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from std_msgs.msg import String

    from pm5dof_graph.topics import stream_qos

    rclpy.init()
    executor = EventsExecutor()
    node = Node(f"sink_{os.getpid()}", **node_options())
    executor.add_node(node)
    received = [0]
    node.create_subscription(String, "/publish_cost", lambda _: received.__setitem__(0, received[0] + 1),
                             stream_qos(), raw=True)
    deadline = time.monotonic() + 120
    while received[0] < count and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)


def source(count: int, readers: int) -> tuple[float, float]:
    import numpy as np
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from pm5dof_graph.topics import stream_qos

    rclpy.init()
    executor = EventsExecutor()
    node = Node("publish_cost_source", **node_options())
    executor.add_node(node)
    publisher = node.create_publisher(String, "/publish_cost", stream_qos())
    data = serialize_message(String(data="x" * 150))  # about the size of a LegState
    while publisher.get_subscription_count() < readers:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(1.0)
    times = []
    for _ in range(count):
        start = time.perf_counter_ns()
        publisher.publish(data)
        times.append(time.perf_counter_ns() - start)
        time.sleep(0.0005)
    rclpy.shutdown()
    return float(np.median(times)) / 1e3, float(np.percentile(times, 90)) / 1e3


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--messages", type=int, default=3000)
    parser.add_argument("--readers", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--sink", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sink:
        sink(args.sink)
        return
    print("| subscriber processes | publish() median (us) | 90th percentile (us) |")
    print("|---:|---:|---:|")
    from pm5dof_graph.domains import reserve_domain

    domain, _held = reserve_domain(use_environment=False)  # a domain no run or test on this machine holds
    for readers in args.readers:
        environment = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
        os.environ["ROS_DOMAIN_ID"] = environment["ROS_DOMAIN_ID"]
        sinks = [subprocess.Popen([sys.executable, __file__, "--sink", str(args.messages)], env=environment)
                 for _ in range(readers)]
        here = os.path.dirname(os.path.abspath(__file__))
        result = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {here!r}); "
                                 f"import publish_cost as p; print(*p.source({args.messages}, {readers}))"],
                                capture_output=True, text=True, env=environment)
        for process in sinks:
            process.wait(timeout=120)
        median, p90 = result.stdout.split()[-2:]
        print(f"| {readers} | {float(median):.0f} | {float(p90):.0f} |")


if __name__ == "__main__":
    main()
