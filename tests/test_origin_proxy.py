"""The Origin check in front of the Foxglove server (windtwin_ros.origin_proxy), without ROS:
a foxglove-sdk server with one channel behind the proxy, and raw RFC 6455 handshakes written
on a socket. A foreign browser Origin gets HTTP 403 and never reaches the server; no Origin
(a native client) upgrades and receives the server's channel advertisement."""

from __future__ import annotations

import base64
import json
import os
import socket
import time

import pytest

from ros_helpers import read_ws_frame

from windtwin.errors import InputError
from windtwin_ros.origin_proxy import OriginPolicy, OriginProxy, checked_origin, request_origin

foxglove = pytest.importorskip("foxglove")


def handshake(port: int, origin: str | None) -> tuple[bytes, socket.socket]:
    """Send a WebSocket opening handshake (RFC 6455 section 4.1); returns the response head."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"
                  + (f"Origin: {origin}\r\n" if origin is not None else "") + "\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            break
        head += chunk
    return head, sock


@pytest.fixture
def served():
    """A foxglove server with the channel /wt1/markers on a free port, the proxy on another."""
    context = foxglove.Context()
    server = foxglove.start_server(name="test", host="127.0.0.1", port=0, context=context)
    channel = foxglove.Channel("/wt1/markers", message_encoding="json",
                               schema=foxglove.Schema(name="x", encoding="jsonschema", data=b"{}"),
                               context=context)
    proxy = OriginProxy("127.0.0.1", 0, int(server.port), OriginPolicy(["https://viewer.example:8443"])).start()
    yield proxy
    proxy.stop()
    channel.close()
    server.stop()


def test_a_foreign_browser_origin_is_refused_with_403(served):
    head, sock = handshake(served.port, "http://evil.example")
    assert head.startswith(b"HTTP/1.1 403 Forbidden\r\n"), head
    sock.settimeout(5)
    body = b""
    while chunk := sock.recv(4096):  # the proxy closes after its answer
        body += chunk
    assert b"http://evil.example" in body
    sock.close()
    assert served.refused == 1


def test_no_origin_upgrades_and_data_flows(served):
    head, sock = handshake(served.port, None)
    assert head.startswith(b"HTTP/1.1 101"), head
    assert b"sec-websocket-protocol: foxglove.sdk.v1" in head.lower()
    ops, channels = [], {}
    deadline = time.monotonic() + 10
    while "advertise" not in ops and time.monotonic() < deadline:
        opcode, data = read_ws_frame(sock)
        if opcode == 1:
            message = json.loads(data)
            ops.append(message["op"])
            channels.update({c["topic"]: c for c in message.get("channels", [])})
    sock.close()
    assert ops[0] == "serverInfo" and "/wt1/markers" in channels
    assert served.refused == 0


@pytest.mark.parametrize("origin", ["http://localhost:8080", "https://127.0.0.1", "http://[::1]:3000",
                                    "https://app.foxglove.dev", "https://viewer.example:8443"])
def test_allowed_browser_origins_upgrade(served, origin):
    head, sock = handshake(served.port, origin)
    sock.close()
    assert head.startswith(b"HTTP/1.1 101"), (origin, head)


@pytest.mark.parametrize("origin", ["null", "http://localhost.evil.example", "https://app.foxglove.dev.evil.example",
                                    "http://127.0.0.1.nip.io", "https://viewer.example", "ftp://localhost"])
def test_policy_refuses_look_alikes(origin):
    assert not OriginPolicy(["https://viewer.example:8443"]).allows(origin)


def test_policy_defaults_and_origin_header_parsing():
    policy = OriginPolicy()
    assert policy.allows(None) and policy.allows("HTTP://LOCALHOST:1234") and policy.allows("https://app.foxglove.dev")
    head = b"GET / HTTP/1.1\r\nHost: x\r\norigin:  http://a.example \r\n\r\n"
    assert request_origin(head) == "http://a.example"
    assert request_origin(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n") is None
    assert checked_origin("HTTPS://Example.org:8443/") == "https://example.org:8443"
    with pytest.raises(InputError, match="--allow-origin"):
        checked_origin("example.org")


def test_a_busy_public_port_is_one_input_error(served):
    with pytest.raises(InputError, match="--host/--port"):
        OriginProxy("127.0.0.1", served.port, 1, OriginPolicy()).start()
