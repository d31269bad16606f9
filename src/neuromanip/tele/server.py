"""The slave server (seed 002, section 8: "over TCP/IP connection, such as Internet or Local
Area Network"): runs the SMA hand, its controller and the camera in real time, takes
reference angles from operators and publishes measured angles, images and status.

One asyncio event loop does everything: a publisher task advances the simulation to the
wall clock and broadcasts a ``state`` message every ``1/publish_hz`` s (serialised once;
only each client's ``ack_seq`` differs), and one reader task per connection checks every
incoming frame (``protocol``). Writes never wait on a client: a client whose unsent data
exceeds ``max_send_buffer_bytes`` misses state messages until it catches up, and one past
``4 ×`` that is disconnected, so a stalled or hostile client cannot slow the others.

Security: the server listens on loopback by default; any other address needs a token,
which every client must then present in its ``hello`` (compared in constant time), and TLS
(``ServerConfig.tls_cert``/``tls_key``), so that the token and the commands are encrypted
and a client can check whom it talks to (``client.ClientTLSConfig``: a CA file or a pinned
fingerprint). Nothing a client sends is evaluated or unpickled: frames are length-checked
before they are read, parsed as strict JSON and checked field by field.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
import math
import ssl
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from neuromanip.errors import UserError
from neuromanip.tele import protocol as P
from neuromanip.tele.config import MIN_TOKEN_CHARS as MIN_TOKEN_CHARS
from neuromanip.tele.config import ServerConfig as ServerConfig
from neuromanip.tele.config import SlaveConfig
from neuromanip.tele.config import check_bind as check_bind
from neuromanip.tele.config import is_loopback as is_loopback
from neuromanip.tele.slave import CameraFeed, SlaveHand, open_camera

log = logging.getLogger(__name__)

SIM_SLICE_S = 0.002  # simulated time between two chances for the readers to run (s)


def server_tls_context(config: ServerConfig) -> ssl.SSLContext | None:
    """The server's TLS context (TLS 1.2 or newer) from ``tls_cert``/``tls_key``; None
    without a certificate; ``UserError`` naming the options if they cannot be loaded."""
    if config.tls_cert is None:
        return None
    context = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    context.minimum_version = ssl.TLSVersion.TLSv1_2
    try:
        context.load_cert_chain(config.tls_cert, config.tls_key)
    except (OSError, ssl.SSLError) as exc:
        files = f"--tls-cert {config.tls_cert!r}"
        if config.tls_key is not None:
            files += f" / --tls-key {config.tls_key!r}"
        reason = exc.strerror or exc
        raise UserError(f"{files}: cannot load the certificate and its key: {reason}") from None
    return context


def certificate_sha256(path: str) -> str:
    """SHA-256 fingerprint (hex pairs joined by colons) of the first certificate in a PEM
    file: what a client pins (``ClientTLSConfig.pin_sha256``, ``--tls-pin``)."""
    try:
        text = Path(path).read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise UserError(f"--tls-cert {path!r}: cannot read it: {exc.strerror}") from None
    start = text.find("-----BEGIN CERTIFICATE-----")
    end = text.find("-----END CERTIFICATE-----", start)
    if start < 0 or end < 0:
        raise UserError(f"--tls-cert {path!r} holds no PEM certificate")
    der = ssl.PEM_cert_to_DER_cert(text[start : end + len("-----END CERTIFICATE-----")])
    return ":".join(f"{b:02X}" for b in hashlib.sha256(der).digest())


class _Client:
    """One connection's state (server side)."""

    __slots__ = (
        "ack_seq",
        "bad_messages",
        "cid",
        "dropped",
        "every",
        "last_rate_error",
        "name",
        "peer",
        "rate_violations",
        "refill_t",
        "role",
        "subscribe",
        "tokens",
        "writer",
    )

    def __init__(self, cid: int, writer: asyncio.StreamWriter, burst: float) -> None:
        self.cid = cid
        self.writer = writer
        self.peer = str(writer.get_extra_info("peername"))
        self.role = "observer"
        self.name = ""
        self.subscribe: tuple[str, ...] = ()
        self.ack_seq = -1
        self.tokens = burst
        self.refill_t = time.monotonic()
        self.rate_violations = 0
        self.last_rate_error = -1e9
        self.bad_messages = 0
        self.dropped = 0
        self.every = 1


class TeleServer:
    """The slave server; use ``await start()``, then ``await close()`` (or ``serve()``).

    ``stats`` counts connections, refusals and dropped messages for tests and status.
    """

    def __init__(
        self,
        config: ServerConfig | None = None,
        *,
        slave: SlaveHand | None = None,
        slave_config: SlaveConfig | None = None,
    ) -> None:
        self.config = config or ServerConfig()
        self.slave = slave if slave is not None else SlaveHand(slave_config)
        self.clients: dict[int, _Client] = {}
        self.stats: dict[str, int] = {
            "connections": 0,
            "refused": 0,
            "bad_messages": 0,
            "rate_limited": 0,
            "oversized": 0,
            "unauthorized": 0,
            "states_sent": 0,
            "states_dropped": 0,
            "ticks": 0,
        }
        self.camera: CameraFeed | None = None
        self.camera_status = "off"
        self._server: asyncio.Server | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self._handlers: set[asyncio.Task[Any]] = set()
        self._next_id = 1
        self._seq = 0
        self._lag_s = 0.0
        self.address: tuple[str, int] = (self.config.host, self.config.port)

    # ------------------------------------------------------------------ lifecycle
    async def start(self) -> None:
        """Load the TLS certificate (if given), open the camera (if asked), bind and start
        publishing."""
        tls = server_tls_context(self.config)
        if self.slave.config.camera_hz > 0:
            self.camera, self.camera_status = await asyncio.get_running_loop().run_in_executor(
                None, open_camera
            )
            if self.camera is None:
                log.warning("%s", self.camera_status)
        self._server = await asyncio.start_server(
            self._handle,
            self.config.host,
            self.config.port,
            limit=64 * 1024,
            ssl=tls,
            ssl_handshake_timeout=self.config.handshake_timeout_s if tls else None,
        )
        sock = self._server.sockets[0].getsockname()
        self.address = (str(sock[0]), int(sock[1]))
        publisher = asyncio.create_task(self._publish_loop(), name="tele-publish")
        publisher.add_done_callback(self._publisher_done)
        self._tasks.append(publisher)
        log.info("tele server on %s:%d%s", *self.address, " (TLS)" if tls else "")

    @staticmethod
    def _publisher_done(task: asyncio.Task[None]) -> None:
        if not task.cancelled() and task.exception() is not None:
            log.error("the publisher stopped", exc_info=task.exception())

    async def close(self) -> None:
        """Stop publishing, tell clients, close every connection and the camera."""
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks.clear()
        if self._server is not None:
            self._server.close()
        shutdown = P.encode(P.error_message("shutdown", "server closing", fatal=True))
        for client in list(self.clients.values()):
            with contextlib.suppress(Exception):
                client.writer.write(shutdown)
                client.writer.close()
        for task in list(self._handlers):
            task.cancel()
        if self._handlers:
            await asyncio.gather(*self._handlers, return_exceptions=True)
        if self._server is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._server.wait_closed(), 2.0)
        if self.camera is not None:
            await asyncio.get_running_loop().run_in_executor(None, self.camera.close)
            self.camera = None
        await asyncio.get_running_loop().run_in_executor(None, self.slave.close)

    async def serve(self, stop: asyncio.Event | None = None) -> None:
        """Start, run until ``stop`` is set (or forever), close."""
        await self.start()
        try:
            await (stop.wait() if stop is not None else asyncio.Event().wait())
        finally:
            await self.close()

    # ------------------------------------------------------------------ sending
    def _send(self, client: _Client, data: bytes) -> bool:
        """Queue bytes on the client's transport without waiting; False if closed."""
        transport = client.writer.transport
        if transport.is_closing():
            return False
        if transport.get_write_buffer_size() > 4 * self.config.max_send_buffer_bytes:
            transport.abort()  # a client that stopped reading long ago
            return False
        client.writer.write(data)
        return True

    def _send_message(self, client: _Client, message: dict[str, Any]) -> None:
        self._send(client, P.encode(message))

    def _send_error(self, client: _Client, error: P.ProtocolError) -> None:
        self._send_message(client, P.error_message(error.code, error.message, fatal=error.fatal))

    def _broadcast_state(self) -> None:
        fields = self.slave.snapshot()
        fields.update(
            seq=self._seq,
            operators=sum(c.role == "operator" for c in self.clients.values()),
            clients=len(self.clients),
            realtime_lag_s=round(self._lag_s, 6),
        )
        seq = self._seq
        self._seq += 1
        tail = json.dumps(fields, separators=(",", ":"), allow_nan=False).encode()[1:]
        limit = self.config.max_send_buffer_bytes
        for client in list(self.clients.values()):
            if "state" not in client.subscribe or seq % client.every:
                continue
            transport = client.writer.transport
            if transport.get_write_buffer_size() > limit:
                client.dropped += 1
                self.stats["states_dropped"] += 1
                continue
            head = b'{"v":%d,"type":"state","ack_seq":%d,' % (P.SCHEMA_VERSION, client.ack_seq)
            if self._send(client, P.HEADER.pack(len(head) + len(tail)) + head + tail):
                self.stats["states_sent"] += 1

    def _broadcast_image(self, message: dict[str, Any]) -> None:
        data = P.encode(message)
        for client in list(self.clients.values()):
            if "image" in client.subscribe:
                transport = client.writer.transport
                if transport.get_write_buffer_size() <= self.config.max_send_buffer_bytes:
                    self._send(client, data)

    # ------------------------------------------------------------------ the clock
    async def _publish_loop(self) -> None:
        """Every tick: publish the state simulated for this instant, then simulate up to
        the next tick while waiting for it, so a reference that arrives in between is in
        the next state and the simulation's cost is not part of the latency."""
        loop = asyncio.get_running_loop()
        period = 1.0 / self.config.publish_hz
        camera_hz = self.slave.config.camera_hz
        camera_period = 1.0 / camera_hz if camera_hz > 0 else 0.0
        wall0, sim0 = loop.time(), self.slave.time_s
        next_tick = next_camera = wall0
        pending: asyncio.Future[dict[str, Any]] | None = None
        while True:
            self._broadcast_state()
            self.stats["ticks"] += 1
            now = loop.time()
            if self.camera is not None and camera_period:
                if pending is not None and pending.done():
                    try:
                        self._broadcast_image(pending.result())
                    except Exception as exc:  # a failed frame is skipped
                        log.warning("camera frame failed: %s", exc)
                    pending = None
                if pending is None and now >= next_camera:
                    next_camera = now + camera_period
                    pending = asyncio.wrap_future(
                        self.camera.submit(self.slave.measured_rad(), self.slave.time_s)
                    )
            next_tick += period
            if next_tick < now - period:  # fell behind by more than a tick: do not burst
                next_tick = now
            target = sim0 + (next_tick - wall0)
            await self._advance(target)
            self._lag_s = max(0.0, target - self.slave.time_s)
            if self._lag_s > self.slave.config.max_catch_up_s:
                self.slave.skip_to(target)  # stalled (e.g. the host was busy): drop time
            await asyncio.sleep(max(0.0, next_tick - loop.time()))

    async def _advance(self, target_s: float) -> None:
        """Simulate up to ``target_s`` in slices of ``SIM_SLICE_S``, letting the readers
        run in between, so a ping or reference never waits for a whole tick's physics."""
        remaining = self.slave.steps_until(target_s)
        per_slice = max(1, round(SIM_SLICE_S / self.slave.dt_s))
        while remaining > 0:
            n = min(per_slice, remaining)
            self.slave.advance_steps(n)
            remaining -= n
            await asyncio.sleep(0)

    # ------------------------------------------------------------------ connections
    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._handlers.add(task)
        client = _Client(self._next_id, writer, float(self.config.burst))
        self._next_id += 1
        self.stats["connections"] += 1
        try:
            if len(self._handlers) > self.config.max_clients:  # this one counted
                self.stats["refused"] += 1
                self._send_error(
                    client, P.ProtocolError("server_full", "too many clients", fatal=True)
                )
                return
            if not await self._handshake(reader, client):
                return
            self.clients[client.cid] = client
            await self._serve_client(reader, client)
        except (asyncio.IncompleteReadError, ConnectionError, OSError, asyncio.CancelledError):
            pass
        finally:
            self.clients.pop(client.cid, None)
            with contextlib.suppress(Exception):
                writer.close()
            if task is not None:
                self._handlers.discard(task)

    async def _read(self, reader: asyncio.StreamReader, client: _Client) -> dict[str, Any]:
        body = await P.read_frame(reader, self.config.max_message_bytes)
        return P.decode(body, allowed_types=P.CLIENT_TYPES)

    async def _handshake(self, reader: asyncio.StreamReader, client: _Client) -> bool:
        cfg = self.config
        try:
            obj = await asyncio.wait_for(self._read(reader, client), cfg.handshake_timeout_s)
            hello = P.parse_client_message(obj)
            if not isinstance(hello, P.Hello):
                raise P.ProtocolError("handshake", "the first message must be hello", fatal=True)
        except TimeoutError:
            self._send_error(client, P.ProtocolError("handshake", "no hello in time", fatal=True))
            return False
        except P.ProtocolError as exc:
            if exc.code == "too_large":
                self.stats["oversized"] += 1
            self.stats["bad_messages"] += 1
            self._send_error(client, P.ProtocolError(exc.code, exc.message, fatal=True))
            return False
        if cfg.token is not None and not (
            hello.token is not None
            and hmac.compare_digest(hello.token.encode(), cfg.token.encode())
        ):
            self.stats["unauthorized"] += 1
            self._send_error(
                client, P.ProtocolError("unauthorized", "missing or wrong token", fatal=True)
            )
            return False
        client.role, client.subscribe, client.name = hello.role, hello.subscribe, hello.name
        if hello.max_hz is not None:
            client.every = max(1, math.ceil(cfg.publish_hz / hello.max_hz - 1e-9))
        welcome = {
            "type": "welcome",
            "client_id": client.cid,
            "server": P.SERVER_NAME,
            "publish_hz": cfg.publish_hz,
            "state_hz": cfg.publish_hz / client.every,
            "camera": self.camera is not None,
            "camera_status": self.camera_status,
            "max_message_bytes": cfg.max_message_bytes,
            "max_messages_per_s": cfg.max_messages_per_s,
            **self.slave.describe(),
        }
        self._send_message(client, welcome)
        return True

    def _rate_ok(self, client: _Client) -> bool:
        cfg = self.config
        now = time.monotonic()
        client.tokens = min(
            float(cfg.burst), client.tokens + (now - client.refill_t) * cfg.max_messages_per_s
        )
        client.refill_t = now
        if client.tokens >= 1.0:
            client.tokens -= 1.0
            return True
        client.rate_violations += 1
        self.stats["rate_limited"] += 1
        if client.rate_violations > cfg.max_rate_violations:
            raise P.ProtocolError("rate_limited", "too many messages; closing", fatal=True)
        if now - client.last_rate_error >= 1.0:
            client.last_rate_error = now
            self._send_error(
                client,
                P.ProtocolError(
                    "rate_limited", f"more than {cfg.max_messages_per_s:g} messages/s; dropped"
                ),
            )
        return False

    async def _serve_client(self, reader: asyncio.StreamReader, client: _Client) -> None:
        cfg = self.config
        while True:
            try:
                body = await P.read_frame(reader, cfg.max_message_bytes)
                if not self._rate_ok(client):
                    continue
                message = P.parse_client_message(P.decode(body, allowed_types=P.CLIENT_TYPES))
                if isinstance(message, P.Reference):
                    if client.role != "operator":
                        raise P.ProtocolError("not_operator", "observers may not send references")
                    self.slave.set_reference(message.angles_rad)
                    client.ack_seq = message.seq
                elif isinstance(message, P.Ping):
                    self._send_message(
                        client,
                        {
                            "type": "pong",
                            "seq": message.seq,
                            "t": message.t,
                            "server_t": time.time(),
                        },
                    )
                elif isinstance(message, P.Bye):
                    return
                else:  # a second hello
                    raise P.ProtocolError("bad_message", "hello was already received")
            except P.ProtocolError as exc:
                if exc.code == "too_large":
                    self.stats["oversized"] += 1
                if exc.code != "rate_limited":
                    self.stats["bad_messages"] += 1
                    client.bad_messages += 1
                fatal = exc.fatal or client.bad_messages >= cfg.max_bad_messages
                self._send_error(client, P.ProtocolError(exc.code, exc.message, fatal=fatal))
                if fatal:
                    return


# ---------------------------------------------------------------------------- in a thread
class ServerThread:
    """A ``TeleServer`` on its own event loop in a daemon thread (local mode, tests).

    ``with ServerThread(config) as server: host, port = server.address``.
    """

    def __init__(
        self,
        config: ServerConfig | None = None,
        *,
        slave: SlaveHand | None = None,
        slave_config: SlaveConfig | None = None,
    ) -> None:
        self.server = TeleServer(config, slave=slave, slave_config=slave_config)
        self.loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="tele-server", daemon=True)

    @property
    def address(self) -> tuple[str, int]:
        return self.server.address

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)

        async def main() -> None:
            self._stop = asyncio.Event()
            try:
                await self.server.start()
            except BaseException as exc:
                self._error = exc
                self._ready.set()
                raise
            self._ready.set()
            try:
                await self._stop.wait()
            finally:
                await self.server.close()

        with contextlib.suppress(BaseException):
            self.loop.run_until_complete(main())
        self.loop.close()

    def start(self) -> ServerThread:
        self._thread.start()
        self._ready.wait(60.0)
        if self._error is not None:
            raise self._error
        return self

    def call(self, fn: Any, *args: Any) -> Any:
        """Run ``fn(*args)`` on the server's loop (thread-safe) and return its result."""

        async def run() -> Any:
            return fn(*args)

        return asyncio.run_coroutine_threadsafe(run(), self.loop).result(10.0)

    def stop(self) -> None:
        if self._stop is not None and self._thread.is_alive():
            self.loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10.0)

    def __enter__(self) -> ServerThread:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


@contextlib.contextmanager
def running_server(
    config: ServerConfig | None = None, *, slave_config: SlaveConfig | None = None
) -> Iterator[ServerThread]:
    """Context manager: a server thread, stopped on exit."""
    thread = ServerThread(config, slave_config=slave_config).start()
    try:
        yield thread
    finally:
        thread.stop()
