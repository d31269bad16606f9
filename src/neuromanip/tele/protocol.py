"""The telemanipulation wire protocol, schema version 1 (seed 002, sections 1 and 8).

Transport
    TCP. Every message is one frame: a 4-byte unsigned big-endian length N, then N bytes
    of UTF-8 JSON holding one object. N counts the JSON bytes only. A receiver refuses a
    frame longer than its limit before reading the body: the server's limit for client
    messages is ``ServerConfig.max_message_bytes`` (default 65536), a client's for server
    messages ``DEFAULT_MAX_SERVER_MESSAGE_BYTES`` (4 MiB; camera images are the large
    ones). JSON is parsed strictly (no NaN or infinities, the top level must be an
    object); nothing is ever evaluated or unpickled.

Every message
    ``{"v": 1, "type": "<type>", ...}``. ``v`` is the schema version: a receiver answers a
    message of another version with an ``error`` of code ``version`` and closes. Unknown
    extra fields are ignored (a later minor addition does not break an older peer);
    unknown types are errors.

Client → server
    hello      ``{"role": "operator" | "observer", "token": str?, "subscribe": ["state",
               "image"]?, "name": str?, "max_hz": float?}``: must be the first message,
               within ``handshake_timeout_s``. The token is required when the server has one
               (always when it listens off loopback). Observers receive but may not command.
               ``max_hz`` (≥ 1) asks for fewer states: every k-th, k = ⌈publish_hz / max_hz⌉.
    reference  ``{"seq": int, "angles_rad": {joint: float, ...} | [20 floats]}``: new
               reference angles (rad) for any subset of the 20 joints of
               ``sma_hand.JOINT_NAMES``; the others keep their reference. Values outside a
               joint's limits are clipped to them. ``seq`` (0 ≤ seq < 2⁶³) is echoed as
               ``ack_seq`` in later state messages.
    ping       ``{"seq": int, "t": float?}``: answered at once by ``pong`` (echoing both).
    bye        ``{}``: the client is leaving; the server closes the connection.

Server → client
    welcome    ``{"client_id": int, "server": "neuromanip-tele", "joint_names": [20],
               "actuators": [n], "pulled_joints": [n], "limits_rad": [[lo, hi] × 20],
               "publish_hz": float, "state_hz": float (this client's), "control_hz": float,
               "controller": str, "feedback": str, "camera": bool, "camera_status": str,
               "max_message_bytes": int, "max_messages_per_s": float}``.
    state      ``{"ack_seq": int (−1 before the first reference of this client), "seq": int,
               "t_s": float (simulated time), "reference_rad": [20], "measured_rad": [20]
               (the hand's true pose), "duty": [n], "temperature_c": [n], "ambient_c": float,
               "feedback": "truth" | "camera", "feedback_rad": [n] | null (the angles the
               controller last used), "feedback_frames": int, "feedback_missing": int,
               "feedback_late": int, "operators": int, "clients": int,
               "realtime_lag_s": float}``, at ``publish_hz`` to every client subscribed to
               ``state`` (the default).
    image      ``{"t_s": float, "format": "png", "width": int, "height": int, "data_b64": str,
               "estimated_rad": {joint: float | null}}``: the camera picture and the joint
               angles estimated from its markers, at ``camera_hz``, to ``image`` subscribers.
    pong       ``{"seq": int, "t": float | null, "server_t": float}``.
    error      ``{"code": str, "message": str, "fatal": bool}``; after a fatal one the server
               closes the connection. Codes: ``ERROR_CODES``.

Abuse handling (server side)
    A malformed message (bad JSON, wrong fields, unknown type or joint, non-finite numbers)
    gets a non-fatal error; ``max_bad_messages`` of them close the connection. A frame over
    the size limit, a wrong version, a missing or wrong token, a first message that is not
    ``hello`` or a handshake timeout get a fatal error. More than ``max_messages_per_s``
    messages a second (token bucket, ``burst`` deep) are dropped with a ``rate_limited``
    error (at most one a second); persisting past ``max_rate_violations`` closes. A client
    that does not read its state messages loses the oldest ones; it never slows the others.
"""

from __future__ import annotations

import dataclasses
import json
import math
import socket
import struct
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:  # asyncio costs 35 ms to import; `neuromanip tele --help` needs none
    import asyncio

SCHEMA_VERSION = 1
SERVER_NAME = "neuromanip-tele"
HEADER = struct.Struct("!I")
DEFAULT_MAX_CLIENT_MESSAGE_BYTES = 64 * 1024
DEFAULT_MAX_SERVER_MESSAGE_BYTES = 4 * 1024 * 1024
CLIENT_TYPES: tuple[str, ...] = ("hello", "reference", "ping", "bye")
SERVER_TYPES: tuple[str, ...] = ("welcome", "state", "image", "pong", "error")
ROLES: tuple[str, ...] = ("operator", "observer")
SUBSCRIPTIONS: tuple[str, ...] = ("state", "image")
MAX_SEQ = 2**63
MAX_TOKEN_CHARS = 256
MAX_NAME_CHARS = 64

ERROR_CODES: dict[str, str] = {
    "bad_json": "the frame is not one UTF-8 JSON object",
    "bad_message": "a field is missing, of the wrong type or out of range",
    "unknown_type": "the message type is not one of the protocol's",
    "version": "the schema version is not this peer's",
    "too_large": "the frame is longer than the receiver's limit",
    "rate_limited": "too many messages per second; this one was dropped",
    "unauthorized": "the token is missing or wrong",
    "not_operator": "observers may not send references",
    "handshake": "the first message must be hello, within the handshake timeout",
    "server_full": "the server has its maximum number of clients",
    "shutdown": "the server is shutting down",
}

Role = Literal["operator", "observer"]


class ProtocolError(Exception):
    """A message that breaks the protocol: ``code`` from ``ERROR_CODES``; ``fatal`` ones
    end the connection."""

    def __init__(self, code: str, message: str, *, fatal: bool = False) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
        self.fatal = fatal


# ---------------------------------------------------------------------------- framing
def encode(message: Mapping[str, Any], *, max_bytes: int | None = None) -> bytes:
    """One frame (length prefix + JSON) for ``message``; ``v`` is set to the schema version.

    Raises ``ProtocolError("too_large")`` past ``max_bytes`` and ``ValueError`` for values
    JSON cannot carry (NaN, infinities).
    """
    body = json.dumps(
        {"v": SCHEMA_VERSION, **message}, separators=(",", ":"), allow_nan=False
    ).encode()
    return frame(body, max_bytes=max_bytes)


def frame(body: bytes, *, max_bytes: int | None = None) -> bytes:
    """Prefix an encoded JSON body with its length."""
    if max_bytes is not None and len(body) > max_bytes:
        raise ProtocolError("too_large", f"{len(body)} bytes > limit {max_bytes}")
    return HEADER.pack(len(body)) + body


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not allowed")


def decode(body: bytes, *, allowed_types: tuple[str, ...]) -> dict[str, Any]:
    """Parse one frame body into a message object, checking version and type."""
    try:
        obj = json.loads(body.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ProtocolError("bad_json", f"not JSON: {type(exc).__name__}") from None
    if not isinstance(obj, dict):
        raise ProtocolError("bad_json", "a message must be a JSON object")
    version = obj.get("v")
    if type(version) is not int or version != SCHEMA_VERSION:
        raise ProtocolError(
            "version",
            f"schema version {version!r} is not supported; this peer speaks v{SCHEMA_VERSION}",
            fatal=True,
        )
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in allowed_types:
        shown = kind if isinstance(kind, str) and len(kind) <= 32 else type(kind).__name__
        raise ProtocolError(
            "unknown_type", f"type {shown!r} is not one of {', '.join(allowed_types)}"
        )
    return obj


async def read_frame(reader: asyncio.StreamReader, max_bytes: int) -> bytes:
    """Read one frame body; ``ProtocolError("too_large", fatal)`` before reading a body
    over ``max_bytes``; ``asyncio.IncompleteReadError`` at end of stream."""
    header = await reader.readexactly(HEADER.size)
    (length,) = HEADER.unpack(header)
    if length > max_bytes:
        raise ProtocolError("too_large", f"frame of {length} bytes > limit {max_bytes}", fatal=True)
    return await reader.readexactly(length)


def recv_exactly(sock: socket.socket, n: int) -> bytes:
    """Read exactly ``n`` bytes from a blocking socket (``ConnectionError`` at EOF)."""
    chunks, got = [], 0
    while got < n:
        chunk = sock.recv(n - got)
        if not chunk:
            raise ConnectionError("connection closed")
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def recv_frame(sock: socket.socket, max_bytes: int = DEFAULT_MAX_SERVER_MESSAGE_BYTES) -> bytes:
    """Blocking counterpart of ``read_frame``."""
    (length,) = HEADER.unpack(recv_exactly(sock, HEADER.size))
    if length > max_bytes:
        raise ProtocolError("too_large", f"frame of {length} bytes > limit {max_bytes}", fatal=True)
    return recv_exactly(sock, length)


# ---------------------------------------------------------------------------- client messages
@dataclasses.dataclass(frozen=True)
class Hello:
    """The handshake: role, token, subscriptions, display name."""

    role: Role = "operator"
    token: str | None = None
    subscribe: tuple[str, ...] = ("state",)
    name: str = ""
    max_hz: float | None = None


@dataclasses.dataclass(frozen=True)
class Reference:
    """New reference angles (rad) by joint index into ``JOINT_NAMES``."""

    seq: int
    angles_rad: dict[int, float]


@dataclasses.dataclass(frozen=True)
class Ping:
    """A latency probe, echoed by ``pong``."""

    seq: int
    t: float | None


@dataclasses.dataclass(frozen=True)
class Bye:
    """The client is leaving."""


ClientMessage = Hello | Reference | Ping | Bye


def _bad(message: str) -> ProtocolError:
    return ProtocolError("bad_message", message)


def _seq(obj: Mapping[str, Any]) -> int:
    seq = obj.get("seq")
    if type(seq) is not int or not (0 <= seq < MAX_SEQ):
        raise _bad(f"seq must be an integer in [0, 2^63), got {type(seq).__name__}")
    return seq


def _finite(value: Any, what: str) -> float:
    if type(value) not in (int, float):
        raise _bad(f"{what} must be a number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise _bad(f"{what} must be finite")
    return number


def _angles(raw: Any) -> dict[int, float]:
    # imported here: the protocol (and the configs beside it) stay free of the
    # simulator's numba kernels; after the first message this is a dictionary look-up
    from neuromanip.sim.sma.hand import JOINT_NAMES

    if isinstance(raw, list):
        if len(raw) != len(JOINT_NAMES):
            raise _bad(f"angles_rad as a list must hold {len(JOINT_NAMES)} values")
        return {i: _finite(v, f"angles_rad[{i}]") for i, v in enumerate(raw)}
    if isinstance(raw, dict):
        if len(raw) > len(JOINT_NAMES):
            raise _bad("angles_rad names more joints than the hand has")
        out = {}
        for name, value in raw.items():
            if name not in JOINT_NAMES:
                shown = name if len(name) <= 32 else name[:32] + "…"
                raise _bad(f"unknown joint {shown!r}; joints are {', '.join(JOINT_NAMES)}")
            out[JOINT_NAMES.index(name)] = _finite(value, f"angles_rad[{name!r}]")
        return out
    raise _bad("angles_rad must be an object {joint: rad} or a list of 20 numbers")


def parse_client_message(obj: Mapping[str, Any]) -> ClientMessage:
    """Check the fields of a decoded client message; ``ProtocolError`` if wrong."""
    kind = obj["type"]
    if kind == "hello":
        role = obj.get("role", "operator")
        if role not in ROLES:
            raise _bad(f"role must be one of {', '.join(ROLES)}")
        token = obj.get("token")
        if token is not None and not (isinstance(token, str) and len(token) <= MAX_TOKEN_CHARS):
            raise _bad(f"token must be a string of at most {MAX_TOKEN_CHARS} characters")
        subscribe = obj.get("subscribe", ["state"])
        if not (
            isinstance(subscribe, list)
            and len(subscribe) <= len(SUBSCRIPTIONS)
            and all(isinstance(s, str) and s in SUBSCRIPTIONS for s in subscribe)
        ):
            raise _bad(f"subscribe must be a list drawn from {', '.join(SUBSCRIPTIONS)}")
        name = obj.get("name", "")
        if not (isinstance(name, str) and len(name) <= MAX_NAME_CHARS):
            raise _bad(f"name must be a string of at most {MAX_NAME_CHARS} characters")
        max_hz = obj.get("max_hz")
        if max_hz is not None:
            max_hz = _finite(max_hz, "max_hz")
            if not 1.0 <= max_hz <= 1e4:
                raise _bad("max_hz must be in [1, 10000]")
        return Hello(
            role=role,
            token=token,
            subscribe=tuple(dict.fromkeys(subscribe)),
            name=name,
            max_hz=max_hz,
        )
    if kind == "reference":
        if "angles_rad" not in obj:
            raise _bad("reference needs angles_rad")
        return Reference(seq=_seq(obj), angles_rad=_angles(obj["angles_rad"]))
    if kind == "ping":
        t = obj.get("t")
        return Ping(seq=_seq(obj), t=None if t is None else _finite(t, "t"))
    if kind == "bye":
        return Bye()
    raise ProtocolError("unknown_type", f"type {kind!r} is not a client message")


def hello_message(
    *,
    role: Role = "operator",
    token: str | None = None,
    subscribe: tuple[str, ...] = ("state",),
    name: str = "",
    max_hz: float | None = None,
) -> dict[str, Any]:
    """The ``hello`` message (without ``v``; ``encode`` adds it)."""
    msg: dict[str, Any] = {"type": "hello", "role": role, "subscribe": list(subscribe)}
    if max_hz is not None:
        msg["max_hz"] = float(max_hz)
    if token is not None:
        msg["token"] = token
    if name:
        msg["name"] = name
    return msg


def reference_message(seq: int, angles_rad: Mapping[str, float] | list[float]) -> dict[str, Any]:
    """The ``reference`` message for joint angles (rad) by name, or all 20 as a list."""
    angles = (
        [float(v) for v in angles_rad]
        if isinstance(angles_rad, list)
        else {str(k): float(v) for k, v in angles_rad.items()}
    )
    return {"type": "reference", "seq": int(seq), "angles_rad": angles}


def error_message(code: str, message: str, *, fatal: bool = False) -> dict[str, Any]:
    """The ``error`` message (``code`` from ``ERROR_CODES``)."""
    return {"type": "error", "code": code, "message": message, "fatal": fatal}
