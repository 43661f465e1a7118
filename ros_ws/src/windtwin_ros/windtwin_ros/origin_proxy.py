"""A TCP proxy in front of the Foxglove WebSocket server that refuses foreign browser Origins.

A web page in the user's browser may open a WebSocket to any address, the machine's loopback
included; the browser then sends the page's origin in the `Origin` header of the opening
handshake, and checking it is the server's job (RFC 6455 section 10.2, "Origin
Considerations"; the same holds for a DNS-rebinding page, whose Origin is the attacker's host).
`foxglove.start_server` (foxglove-sdk 0.30.3) has no such check, so the bridge runs it on an
internal loopback port and puts this proxy on the public one: it reads the HTTP request head
of each connection, answers `403 Forbidden` and closes when the Origin is not allowed, and
otherwise passes the head and then every byte both ways unchanged.

Allowed: no Origin header (native clients: the Foxglove desktop app, scripts, `websocat`),
`http(s)://localhost`, `http(s)://127.0.0.1` and `http(s)://[::1]` on any port (a page served
from this machine), `https://app.foxglove.dev` (Foxglove in a browser), and the origins given
with `--allow-origin`. Origins are compared in their serialized form (RFC 6454 section 6.1:
scheme "://" host [":" port], lower case); `null` (a sandboxed or file: page) is refused.

The proxy runs an asyncio loop in a thread of its own, so the bridge's rclpy loop is untouched.
"""

from __future__ import annotations

import asyncio
import re
import threading

from windtwin.errors import InputError

FOXGLOVE_WEB_APP = "https://app.foxglove.dev"
_LOOPBACK_ORIGIN = re.compile(r"^https?://(localhost|127\.0\.0\.1|\[::1\])(:\d{1,5})?$")
_ORIGIN = re.compile(r"^[a-z][a-z0-9+.-]*://[^/\s?#]+$")
MAX_HEAD_BYTES = 16 * 1024  # a WebSocket upgrade request is a few hundred bytes
HEAD_TIMEOUT_S = 10.0
_CHUNK = 64 * 1024


def checked_origin(origin: str) -> str:
    """An `--allow-origin` value in serialized form (lower case), or one InputError."""
    text = str(origin).strip().rstrip("/").lower()
    if not _ORIGIN.match(text):
        raise InputError("--allow-origin", origin, "an origin scheme://host[:port], e.g. https://example.org:8443")
    return text


class OriginPolicy:
    """Which handshakes pass: see the module docstring."""

    def __init__(self, extra: tuple[str, ...] | list[str] = ()):
        self.extra = frozenset(checked_origin(o) for o in extra) | {FOXGLOVE_WEB_APP}

    def allows(self, origin: str | None) -> bool:
        if origin is None:
            return True
        text = origin.strip().lower()
        return bool(_LOOPBACK_ORIGIN.match(text)) or text in self.extra


def request_origin(head: bytes) -> str | None:
    """The Origin header of an HTTP request head (None without one)."""
    for line in head.split(b"\r\n")[1:]:
        name, sep, value = line.partition(b":")
        if sep and name.strip().lower() == b"origin":
            return value.strip().decode("latin-1")
    return None


def forbidden(origin: str) -> bytes:
    body = f"Origin not allowed: {origin[:200]}\n".encode("latin-1", "replace")
    return (b"HTTP/1.1 403 Forbidden\r\nContent-Type: text/plain\r\nContent-Length: "
            + str(len(body)).encode() + b"\r\nConnection: close\r\n\r\n" + body)


async def _pipe(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    try:
        while data := await reader.read(_CHUNK):
            writer.write(data)
            await writer.drain()
    except (ConnectionError, asyncio.CancelledError):
        pass
    finally:
        writer.close()


class OriginProxy:
    """`start()` binds host:port (0: a free port, then `port` says which) and forwards accepted
    connections to 127.0.0.1:`backend_port`; `refused` counts the 403 answers."""

    def __init__(self, host: str, port: int, backend_port: int, policy: OriginPolicy):
        self.host, self.requested_port, self.backend_port = host, port, backend_port
        self.policy = policy
        self.refused = 0
        self.port = 0
        self._loop = asyncio.new_event_loop()
        self._server = None
        self._thread = threading.Thread(target=self._loop.run_forever, name="origin-proxy", daemon=True)

    def start(self) -> "OriginProxy":
        self._thread.start()
        future = asyncio.run_coroutine_threadsafe(
            asyncio.start_server(self._serve, self.host, self.requested_port, limit=MAX_HEAD_BYTES), self._loop)
        try:
            self._server = future.result(timeout=10)
        except OSError as exc:
            self.stop()
            raise InputError("--host/--port", f"{self.host}:{self.requested_port}",
                             f"a free local address ({exc.strerror or exc})") from None
        self.port = int(self._server.sockets[0].getsockname()[1])
        return self

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, asyncio.TimeoutError, ConnectionError):
            writer.close()
            return
        origin = request_origin(head)
        if not self.policy.allows(origin):
            self.refused += 1
            writer.write(forbidden(origin))
            try:
                await writer.drain()
            except ConnectionError:
                pass
            writer.close()
            return
        try:
            backend_reader, backend_writer = await asyncio.open_connection("127.0.0.1", self.backend_port)
        except OSError:
            writer.close()
            return
        backend_writer.write(head)
        await asyncio.gather(_pipe(reader, backend_writer), _pipe(backend_reader, writer))

    def stop(self) -> None:
        async def shutdown():
            if self._server is not None:
                self._server.close()
            for task in asyncio.all_tasks():
                if task is not asyncio.current_task():
                    task.cancel()

        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(shutdown(), self._loop).result(timeout=5)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=5)
        if not self._loop.is_running():
            self._loop.close()
