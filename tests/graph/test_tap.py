"""The tap (pm5dof_graph.tap): a node's subscriptions taken at its own rate, over real DDS in this process."""
import time

import numpy as np
import pytest

from graph_helpers import free_domain
from pm5dof_graph import codec, messages, topics


@pytest.mark.ros
def test_a_tap_keeps_the_newest_of_each_topic_oldest_first_and_lets_go_of_one():
    """Eight leg states published before any take: a reader of depth 5 returns the last five, oldest first, then
    nothing; one of depth 1 the newest alone; each taken as the bytes published; the tap's node serves and
    publishes nothing. A topic let go of is no longer
    read (its writer sees one reader fewer) and the other goes on; closed, it reads none."""
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from pm5dof_graph.tap import Tap, best_effort

    profile = best_effort(7)
    assert (profile.history, profile.depth, profile.reliability, profile.durability) == (
        HistoryPolicy.KEEP_LAST, 7, ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    rclpy.init(domain_id=int(free_domain()))  # the tap's node is on the default context, as in the nodes
    try:
        tap = Tap("probe")
        assert tap.node.get_name() == "probe_tap" and tap.node.get_namespace() == topics.DEFAULT_NAMESPACE
        source = rclpy.create_node("source", namespace=topics.DEFAULT_NAMESPACE)
        writers = {name: source.create_publisher(topics.message_class(topics.type_name(name)),
                                                 topics.topic_name(name), topics.qos_for(name))
                   for name in ("leg_state", "clock")}
        tap.subscribe("leg_state", best_effort(5))
        tap.subscribe("clock", best_effort(1))
        deadline = time.monotonic() + 30
        while any(writer.get_subscription_count() < 1 for writer in writers.values()):
            assert time.monotonic() < deadline, "the tap's readers were never matched"
            time.sleep(0.05)
        sent = {"leg_state": [], "clock": []}
        for k in range(8):
            for name, values in (("leg_state", messages.leg_state(k, 1_000_000, np.full(5, 0.8 + k), np.zeros(5))),
                                 ("clock", messages.clock(k, 1_000_000))):
                data = codec.encode(topics.type_name(name), values)
                writers[name].publish(data)
                sent[name].append(data)
        time.sleep(1.0)  # delivered in this process within milliseconds
        # a reader only: no parameter or type-description services, no /rosout (a second node costs nothing more)
        assert tap.node.get_service_names_and_types_by_node("probe_tap", topics.DEFAULT_NAMESPACE) == []
        published = tap.node.get_publisher_names_and_types_by_node("probe_tap", topics.DEFAULT_NAMESPACE)
        assert [topic for topic, _ in published] == ["/parameter_events"]  # what every rclpy node has
        assert tap.take("leg_state") == sent["leg_state"][3:]
        assert tap.take("clock") == sent["clock"][7:]
        assert tap.take("leg_state") == [] and tap.take("clock") == []
        tap.unsubscribe("leg_state")
        assert set(tap.subscriptions) == {"clock"}
        deadline = time.monotonic() + 30
        while writers["leg_state"].get_subscription_count() != 0:
            assert time.monotonic() < deadline, "the tap still reads leg_state"
            time.sleep(0.05)
        writers["clock"].publish(sent["clock"][0])
        time.sleep(0.5)
        assert tap.take("clock") == [sent["clock"][0]]
        tap.close()  # its node goes, and with it the last reader
        deadline = time.monotonic() + 30
        while writers["clock"].get_subscription_count() != 0:
            assert time.monotonic() < deadline, "the tap's node still reads the clock"
            time.sleep(0.05)
        source.destroy_node()
    finally:
        rclpy.shutdown()
