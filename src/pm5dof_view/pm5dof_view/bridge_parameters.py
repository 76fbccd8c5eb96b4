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
    Param("tls_cert", kind=str, default="",
          description="a PEM certificate file: serve wss:// (TLS) with tls_key (scripts/run.sh --view-tls-cert); "
                      "empty: ws://"),
    Param("tls_key", kind=str, default="",
          description="the certificate's private key, a PEM file in PKCS#8 (scripts/run.sh --view-tls-key)"),
)

CERTIFICATE = "-----BEGIN CERTIFICATE-----"
PKCS8_KEYS = ("-----BEGIN PRIVATE KEY-----",)  # what foxglove-sdk takes (PKCS#8, unencrypted)
OTHER_KEYS = ("-----BEGIN RSA PRIVATE KEY-----", "-----BEGIN EC PRIVATE KEY-----",
              "-----BEGIN ENCRYPTED PRIVATE KEY-----")


def tls_material(cert: str, key: str) -> tuple[bytes, bytes] | None:
    """The certificate and key the live view serves TLS with, read from their PEM files; None for neither (ws://).
    ValueError naming the file and what is wrong: one without the other, a file that is missing or not PEM, a
    key that is not PKCS#8 (with the command that converts it)."""
    if not cert and not key:
        return None
    if not cert or not key:
        given, missing = ("certificate", "key") if cert else ("key", "certificate")
        raise ValueError(f"the live view's TLS needs a certificate and its key: a {given} was given, no {missing} "
                         f"(--view-tls-cert FILE --view-tls-key FILE)")
    material = []
    for what, path in (("certificate", cert), ("key", key)):
        try:
            data = open(path, "rb").read()
        except IsADirectoryError:
            raise ValueError(f"TLS {what} {path}: a directory, not a PEM file") from None
        except OSError as exc:
            raise ValueError(f"TLS {what} {path}: cannot be read ({exc.strerror})") from None
        text = data.decode("ascii", errors="replace")
        if what == "certificate" and CERTIFICATE not in text:
            raise ValueError(f"TLS certificate {path}: not a PEM certificate (no '{CERTIFICATE}' line)")
        if what == "key" and not any(marker in text for marker in PKCS8_KEYS):
            if any(marker in text for marker in OTHER_KEYS):
                raise ValueError(f"TLS key {path}: not an unencrypted PKCS#8 key, which the view takes; convert it "
                                 f"with: openssl pkcs8 -topk8 -nocrypt -in {path} -out key.pem")
            raise ValueError(f"TLS key {path}: not a PEM private key (no '{PKCS8_KEYS[0]}' line)")
        material.append(data)
    return material[0], material[1]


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


def tls_problem(cert: str, key: str) -> str | None:
    """What is wrong with the live view's TLS files, or None (none given, or a certificate and its key): the
    files as ``tls_material`` reads them, then the pair as the server takes it (foxglove-sdk starts a server with
    them on a free loopback port and stops it: a key of another certificate, a certificate that does not parse)."""
    try:
        material = tls_material(cert, key)
    except ValueError as exc:
        return str(exc)
    if material is None:
        return None
    import foxglove

    try:
        foxglove.start_server(host="127.0.0.1", port=0, tls_cert=material[0], tls_key=material[1]).stop()
    except Exception as exc:  # noqa: BLE001 - the SDK's own error type
        reason = str(exc).removeprefix("FoxgloveError: ")
        return f"TLS certificate {cert} and key {key} cannot serve ({reason}): are they a certificate and its key?"
    return None
