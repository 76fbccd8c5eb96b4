"""The bridge node's parameters (pm5dof_view.bridge_node), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import Param

PARAMETERS = (
    Param("host", kind=str, default="127.0.0.1",
          description="address the Foxglove WebSocket server binds to (127.0.0.1: this machine only)"),
    Param("port", kind=int, default=8765, minimum=1, maximum=65535, description="its port"),
    Param("stream_rate", default=50.0, minimum=1.0, maximum=1000.0,
          description="Hz of wall time: each per-sample topic is sent at most this often (its newest message); "
                      "the scene, the tracking error and diagnostics are sent whole, at their own rate"),
    Param("message_backlog", kind=int, default=1024, minimum=16, maximum=1_000_000,
          description="messages queued per client: a client that lags loses the oldest, the run never waits"),
    Param("linger", default=1.0, minimum=0.0, maximum=60.0,
          description="seconds it keeps serving after the run's end"),
    Param("allow_set", kind=bool, default=False,
          description="let clients set the controller's parameters on an address other than this machine's own "
                      "(scripts/run.sh --view-allow-set); on 127.0.0.1 they may always"),
)


def settable(host: str, allow_set: bool) -> bool:
    """Whether the live view's clients may set parameters: always on a loopback address (only this machine's
    users reach it), elsewhere (any client that reaches the port) only when ``allow_set``."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback or allow_set
    except ValueError:  # a name: not known to be this machine's alone
        return allow_set
