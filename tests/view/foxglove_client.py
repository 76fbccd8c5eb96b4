"""A client of the Foxglove WebSocket protocol, written against its published specification
(github.com/foxglove/ws-protocol, docs/spec.md: JSON text messages with an ``op``; binary messages with an opcode
byte, 0x01 Message Data: uint32 subscription id, uint64 timestamp, payload, little-endian), for the tests: it
checks what the bridge serves without Foxglove's own code."""
from __future__ import annotations

import json
import struct
import time

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"  # the spec's current name (it was foxglove.websocket.v1)
MESSAGE_DATA = 0x01


def stalled_client(url: str, timeout: float = 30.0):
    """A client that subscribes to every advertised channel and then never reads: no keepalive, and once one
    message is queued its socket is not read, so the server's sends fill the TCP window. Returns the connection
    (close it to end)."""
    socket = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, legacy=True, ping_interval=None, max_queue=1)
    while True:
        message = json.loads(socket.recv(timeout=timeout))
        if message.get("op") == "advertise":
            break
    socket.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": i + 1, "channelId": channel["id"]} for i, channel in enumerate(message["channels"])]}))
    return socket


class FoxgloveClient:
    def __init__(self, url: str, timeout: float = 30.0, ssl=None):
        """``ssl``: the ``ssl.SSLContext`` of a wss:// server (the certificate it trusts)."""
        options = {"ssl": ssl} if ssl is not None else {}
        self.socket = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None, legacy=True,
                              **options)
        self.server_info, self.channels, self.statuses = None, {}, []
        self.subscriptions = {}  # subscription id -> channel
        self.parameter_answers = {}
        self.messages = []  # (topic, timestamp, payload)
        self.newest = {}  # topic -> the newest timestamp received

    def close(self) -> None:
        self.socket.close()

    def receive(self, timeout: float) -> bool:
        """Handle one message from the server; False if none came within ``timeout``."""
        try:
            message = self.socket.recv(timeout=timeout)
        except TimeoutError:
            return False
        if isinstance(message, bytes):
            if message[0] == MESSAGE_DATA:
                subscription, timestamp = struct.unpack_from("<IQ", message, 1)
                channel = self.subscriptions[subscription]
                self.messages.append((channel["topic"], timestamp, message[13:]))
                self.newest[channel["topic"]] = max(timestamp, self.newest.get(channel["topic"], 0))
            return True
        text = json.loads(message)
        op = text.get("op")
        if op == "serverInfo":
            self.server_info = text
        elif op == "advertise":
            for channel in text["channels"]:
                self.channels[channel["topic"]] = channel
        elif op == "unadvertise":
            for channel_id in text["channelIds"]:
                self.channels = {t: c for t, c in self.channels.items() if c["id"] != channel_id}
        elif op == "parameterValues":
            self.parameter_answers[text.get("id")] = text["parameters"]
        elif op == "status":
            self.statuses.append(text)
        return True

    def until(self, condition, timeout: float = 30.0):
        """Receive until ``condition()`` is true (its value) or ``timeout`` passes (AssertionError)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = condition()
            if value:
                return value
            if self.receive(timeout=0.2):
                while self.receive(timeout=0):  # all that is waiting, then the condition again
                    pass
        raise AssertionError(f"not within {timeout:g} s: {condition}")

    def send(self, message: dict) -> None:
        self.socket.send(json.dumps(message))

    def subscribe(self, topics) -> None:
        subscriptions = []
        for topic in topics:
            channel = self.channels[topic]
            subscription = len(self.subscriptions) + 1
            self.subscriptions[subscription] = channel
            subscriptions.append({"id": subscription, "channelId": channel["id"]})
        self.send({"op": "subscribe", "subscriptions": subscriptions})

    def get_parameters(self, names, request_id: str, timeout: float = 15.0) -> list:
        self.send({"op": "getParameters", "parameterNames": list(names), "id": request_id})
        return self.until(lambda: self.parameter_answers.get(request_id), timeout)

    def set_parameters(self, parameters: dict, request_id: str, timeout: float = 15.0) -> list:
        self.send({"op": "setParameters", "id": request_id,
                   "parameters": [{"name": name, "value": value} for name, value in parameters.items()]})
        return self.until(lambda: self.parameter_answers.get(request_id), timeout)
