"""An asyncio client of the slave server (operators, viewers, the study, benchmarks).

Over TLS (``tls=ClientTLSConfig(...)``) the client checks the server before it sends
anything, its token included: the certificate chain against a CA file (or the system's
CAs) and the name connected to, and/or the certificate's SHA-256 fingerprint against a pin.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import ssl
import time
from collections.abc import Mapping
from typing import Any

from neuromanip.errors import UserError
from neuromanip.tele import protocol as P
from neuromanip.tele.config import ClientTLSConfig


class PinMismatchError(ssl.SSLCertVerificationError):
    """The server's certificate is not the pinned one (nothing was sent to it)."""


def client_tls_context(tls: ClientTLSConfig) -> ssl.SSLContext:
    """The client's TLS context (TLS 1.2 or newer): the chain and name checked against
    ``ca_file`` (or the system's CAs); with a pin and no CA file, no chain check (the pin,
    checked after the handshake, decides). ``UserError`` naming ``ca_file`` if unreadable."""
    if tls.pin_sha256 is not None and tls.ca_file is None:
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
        context.check_hostname = False
        context.verify_mode = ssl.CERT_NONE
    else:
        try:
            context = ssl.create_default_context(cafile=tls.ca_file)
        except (OSError, ssl.SSLError) as exc:
            reason = exc.strerror or exc
            raise UserError(
                f"ca_file (--tls-ca) {tls.ca_file!r}: cannot load it: {reason}"
            ) from None
    context.minimum_version = ssl.TLSVersion.TLSv1_2
    return context


def check_pin(writer: asyncio.StreamWriter, pin_sha256: str) -> None:
    """``PinMismatchError`` unless the peer's certificate has the SHA-256 ``pin_sha256``."""
    ssl_object = writer.get_extra_info("ssl_object")
    der = ssl_object.getpeercert(binary_form=True) if ssl_object is not None else None
    got = hashlib.sha256(der).hexdigest() if der else "none"
    if not hmac.compare_digest(got, pin_sha256):
        raise PinMismatchError(
            f"the server's certificate (SHA-256 {got}) is not the pinned one ({pin_sha256})"
        )


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` (IPv6 as ``[::1]:PORT``) → (host, port); ``UserError`` if malformed."""
    host, sep, port_text = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port_text.isdigit() or not (0 < int(port_text) < 65536):
        raise UserError(f"--connect: {text!r} is not HOST:PORT (e.g. 127.0.0.1:8765)")
    return host, int(port_text)


class TeleClient:
    """One connection to a ``TeleServer``; make it with ``await TeleClient.connect(...)``.

    ``welcome`` holds the server's description; ``recv()`` returns the next message;
    ``send_reference`` returns the sequence number it sent (echoed as ``ack_seq``).
    """

    def __init__(
        self,
        reader: asyncio.StreamReader,
        writer: asyncio.StreamWriter,
        *,
        max_bytes: int = P.DEFAULT_MAX_SERVER_MESSAGE_BYTES,
    ) -> None:
        self.reader, self.writer = reader, writer
        self.max_bytes = max_bytes
        self.welcome: dict[str, Any] = {}
        self._seq = 0

    @classmethod
    async def connect(
        cls,
        host: str,
        port: int,
        *,
        role: P.Role = "operator",
        token: str | None = None,
        subscribe: tuple[str, ...] = ("state",),
        name: str = "",
        max_hz: float | None = None,
        timeout_s: float = 10.0,
        max_bytes: int = P.DEFAULT_MAX_SERVER_MESSAGE_BYTES,
        tls: ClientTLSConfig | None = None,
    ) -> TeleClient:
        """Connect (over TLS with ``tls``: the server is checked first), say hello and wait
        for ``welcome``; ``P.ProtocolError`` if refused, ``ssl.SSLCertVerificationError``
        (``PinMismatchError`` for a wrong pin) if the server's certificate is not trusted."""
        options: dict[str, Any] = {}
        if tls is not None:
            options.update(ssl=client_tls_context(tls), ssl_handshake_timeout=timeout_s)
            if tls.server_name is not None:
                options.update(server_hostname=tls.server_name)
        reader, writer = await asyncio.wait_for(
            asyncio.open_connection(host, port, limit=max_bytes + 16, **options), timeout_s
        )
        if tls is not None and tls.pin_sha256 is not None:
            try:
                check_pin(writer, tls.pin_sha256)
            except PinMismatchError:
                writer.transport.abort()  # not even a bye to a server we do not trust
                raise
        client = cls(reader, writer, max_bytes=max_bytes)
        try:
            await client.send(
                P.hello_message(
                    role=role, token=token, subscribe=subscribe, name=name, max_hz=max_hz
                )
            )
            first = await asyncio.wait_for(client.recv(), timeout_s)
            if first["type"] != "welcome":
                raise P.ProtocolError("handshake", f"expected welcome, got {first['type']}")
        except BaseException:
            await client.close()
            raise
        client.welcome = first
        return client

    async def send(self, message: Mapping[str, Any]) -> None:
        """Send one message (``v`` is added)."""
        self.writer.write(P.encode(message))
        await self.writer.drain()

    async def send_reference(self, angles_rad: Mapping[str, float] | list[float]) -> int:
        """Send reference angles (rad, by joint name or all 20); returns their ``seq``."""
        seq = self._seq
        self._seq += 1
        await self.send(P.reference_message(seq, angles_rad))
        return seq

    async def ping(self) -> int:
        """Send a ping stamped with ``time.perf_counter()``; returns its ``seq``."""
        seq = self._seq
        self._seq += 1
        await self.send({"type": "ping", "seq": seq, "t": time.perf_counter()})
        return seq

    async def recv(self) -> dict[str, Any]:
        """The next message from the server; a fatal ``error`` raises ``ProtocolError``."""
        body = await P.read_frame(self.reader, self.max_bytes)
        message = P.decode(body, allowed_types=P.SERVER_TYPES)
        if message["type"] == "error" and message.get("fatal"):
            raise P.ProtocolError(str(message.get("code")), str(message.get("message")), fatal=True)
        return message

    async def close(self) -> None:
        """Say bye (best effort) and close."""
        with contextlib.suppress(Exception):
            self.writer.write(P.encode({"type": "bye"}))
        self.writer.close()
        with contextlib.suppress(Exception):
            await asyncio.wait_for(self.writer.wait_closed(), 1.0)
