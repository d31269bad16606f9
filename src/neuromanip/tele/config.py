"""The telemanipulation configurations: where the slave server listens (``ServerConfig``),
the simulated slave (``SlaveConfig``) and how an operator's reference stream becomes PWM
moves (``PWMAdapterConfig``), with the choices of controller and feedback.

Light on purpose: it imports no torch, numba, MuJoCo or SciPy, so the ``neuromanip tele``
command reads its defaults and help texts before it parses anything. The SMA hand's own
``HandConfig`` (``sim.sma.hand``, numba kernels beside it) is imported only when a
``SlaveConfig`` is made.
"""

from __future__ import annotations

import dataclasses
import ipaddress
import typing
from typing import TYPE_CHECKING, Literal

from neuromanip.config import Knobs, knob
from neuromanip.control.pwm.config import MoveScheme
from neuromanip.errors import UserError
from neuromanip.tele import protocol as P

if TYPE_CHECKING:
    from neuromanip.sim.sma.hand import HandConfig

ControllerKind = Literal["pwm", "pi"]
CONTROLLER_KINDS: tuple[str, ...] = typing.get_args(ControllerKind)
FeedbackKind = Literal["truth", "camera"]
FEEDBACK_KINDS: tuple[str, ...] = typing.get_args(FeedbackKind)
MIN_TOKEN_CHARS = 16


def check_controller_kind(kind: str) -> ControllerKind:
    """``kind`` if it is a known controller, else ``UserError`` naming ``--controller``."""
    if kind not in CONTROLLER_KINDS:
        allowed = ", ".join(CONTROLLER_KINDS)
        raise UserError(f"--controller {kind!r} is not allowed; choose one of {allowed}")
    return typing.cast(ControllerKind, kind)


def check_feedback_kind(kind: str) -> FeedbackKind:
    """``kind`` if it is a known feedback, else ``UserError`` naming ``--feedback``."""
    if kind not in FEEDBACK_KINDS:
        allowed = ", ".join(FEEDBACK_KINDS)
        raise UserError(f"--feedback {kind!r} is not allowed; choose one of {allowed}")
    return typing.cast(FeedbackKind, kind)


def is_loopback(host: str) -> bool:
    """True for ``localhost`` and loopback IP literals (127.0.0.0/8, ::1); any other name or
    address, including the wildcard ``0.0.0.0``, is not loopback."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind(host: str, token: str | None, *, tls: bool = False) -> None:
    """``UserError`` unless the server may listen on ``host`` with ``token`` and (``tls``)
    a certificate: off loopback both a token of at least ``MIN_TOKEN_CHARS`` characters and
    TLS are required, so that neither the token nor a command crosses the network in clear.
    """
    if token is not None and len(token) < MIN_TOKEN_CHARS:
        raise UserError(
            f"--token must have at least {MIN_TOKEN_CHARS} characters "
            "(e.g. python -c 'import secrets; print(secrets.token_urlsafe(24))')"
        )
    if token is not None and len(token) > P.MAX_TOKEN_CHARS:
        raise UserError(f"--token must have at most {P.MAX_TOKEN_CHARS} characters")
    if is_loopback(host) or (token is not None and tls):
        return
    missing = " and ".join(
        name
        for name, absent in (("--token", token is None), ("TLS (--tls-cert, --tls-key)", not tls))
        if absent
    )
    raise UserError(
        f"--host {host!r} is not a loopback address: listening there requires {missing} "
        "(clients must present the token, and TLS keeps it and every command from crossing "
        "the network in clear); without them use --host 127.0.0.1"
    )


def normalise_pin(pin: str) -> str:
    """A SHA-256 certificate fingerprint as 64 lower-case hex digits (colons and spaces
    dropped); ``UserError`` naming ``pin_sha256`` (``--tls-pin``) if it is not one."""
    digits = pin.replace(":", "").replace(" ", "").lower()
    if len(digits) != 64 or any(c not in "0123456789abcdef" for c in digits):
        raise UserError(
            f"pin_sha256 (--tls-pin) {pin!r} is not a SHA-256 fingerprint (64 hex digits, "
            "colons allowed; the server prints it at start, or: openssl x509 -noout "
            "-fingerprint -sha256 -in F)"
        )
    return digits


@dataclasses.dataclass(frozen=True)
class ServerConfig(Knobs):
    """Where the slave server listens and how it treats clients."""

    host: str = knob(
        "127.0.0.1", "address to listen on; off loopback a --token and TLS are required"
    )
    port: int = knob(8765, "TCP port (0: any free port)", range=(0, 65535))
    token: str | None = knob(None, "shared secret clients must present (required off loopback)")
    tls_cert: str | None = knob(
        None,
        "PEM certificate (chain) file: serve TLS with it (required off loopback); clients "
        "verify it against their CA file or pin its SHA-256 fingerprint",
    )
    tls_key: str | None = knob(
        None, "PEM private key file of tls_cert (none: the key is in the tls_cert file)"
    )
    publish_hz: float = knob(
        200.0,
        "state messages per second (Hz); a client may ask for fewer (hello max_hz). 200 Hz "
        "keeps command-to-state latency at ~2.5 ms + transport on average",
        range=(1.0, 1000.0),
    )
    max_clients: int = knob(
        128, "most simultaneous connections; more get 'server_full'", range=(1, 10000)
    )
    max_message_bytes: int = knob(
        P.DEFAULT_MAX_CLIENT_MESSAGE_BYTES,
        "largest client frame accepted (bytes)",
        range=(256, 16 * 1024 * 1024),
    )
    max_messages_per_s: float = knob(
        400.0, "sustained client messages per second", range=(1.0, 1e6)
    )
    burst: int = knob(
        100, "client messages allowed at once above the sustained rate", range=(1, 1e6)
    )
    max_rate_violations: int = knob(
        1000, "messages dropped for rate before the connection is closed", range=(1, 1e9)
    )
    max_bad_messages: int = knob(
        20, "malformed messages before the connection is closed", range=(1, 1e9)
    )
    handshake_timeout_s: float = knob(
        5.0,
        "time a new connection has to send hello (s); over TLS also the time it has to "
        "complete the TLS handshake before that",
        range=(0.05, 600.0),
    )
    max_send_buffer_bytes: int = knob(
        256 * 1024,
        "unsent bytes above which a slow client misses state messages",
        range=(1024, 1 << 30),
    )

    @property
    def tls(self) -> bool:
        """True when the server speaks TLS (a certificate is given)."""
        return self.tls_cert is not None

    def check(self) -> None:
        """A key only with a certificate; off loopback a token and TLS (``check_bind``)."""
        if self.tls_key is not None and self.tls_cert is None:
            raise UserError("--tls-key needs --tls-cert (the certificate the key belongs to)")
        check_bind(self.host, self.token, tls=self.tls)


@dataclasses.dataclass(frozen=True)
class ClientTLSConfig(Knobs):
    """How a client checks the server's TLS certificate before it sends anything (its token
    included): against a CA file (or the system's CAs), by a pinned fingerprint, or both."""

    ca_file: str | None = knob(
        None,
        "PEM file of the CA(s) that signed the server's certificate, or the server's "
        "self-signed certificate itself (none: the system's CAs, unless pin_sha256 is given)",
    )
    pin_sha256: str | None = knob(
        None,
        "SHA-256 fingerprint of the server's certificate (hex, colons allowed): exactly that "
        "certificate is accepted; without ca_file no CA or name check is made",
    )
    server_name: str | None = knob(
        None, "name the certificate must carry (none: the host connected to)"
    )

    def __post_init__(self) -> None:
        if self.pin_sha256 is not None:
            object.__setattr__(self, "pin_sha256", normalise_pin(self.pin_sha256))
        super().__post_init__()


@dataclasses.dataclass(frozen=True)
class PWMAdapterConfig(Knobs):
    """How an operator's reference stream is turned into the PWM controller's moves."""

    min_change_deg: float = knob(
        0.0,
        "a joint's reference is passed on as a new move when it differs from the last one "
        "passed by at least this (deg); smaller changes wait for steady_s",
        range=(0.0, 90.0),
    )
    steady_s: float = knob(
        0.2,
        "a reference unchanged for this long is passed on whatever its change (s)",
        range=(0.0, 60.0),
    )
    min_interval_s: float = knob(
        0.1,
        "shortest time between two moves of one joint (s); a change in between waits "
        "(0: every control tick may start one). 0.1: a move costs three generalised-network "
        "evaluations (~1.5 ms idle, up to 14 ms on a busy machine), at every 50 Hz tick up "
        "to 70 % of a core of the server's event loop; demo-wave RMSE 6.6 deg at 0, 6.7 at "
        "0.04, 7.7 at 0.06, 8.5 at 0.1 and 0.2 (docs/telemanipulation.md)",
        range=(0.0, 60.0),
    )


def _default_hand() -> HandConfig:
    """The default SMA hand (imported here: ``sim.sma.hand`` brings numba)."""
    from neuromanip.sim.sma.hand import HandConfig

    return HandConfig()


@dataclasses.dataclass(frozen=True)
class SlaveConfig(Knobs):
    """The simulated slave: hand, controller rate, ambient, camera."""

    hand: HandConfig = dataclasses.field(
        default_factory=_default_hand, metadata={"doc": "the SMA hand (see HandConfig)"}
    )
    control_hz: float = knob(
        50.0, "controller rate (Hz); the seed's PWM controller: 50 Hz", range=(1.0, 1000.0)
    )
    ambient_c: float = knob(20.0, "ambient temperature (deg C)", range=(-40.0, 80.0))
    camera_hz: float = knob(
        0.0, "camera pictures per second (0: no camera; needs headless GL)", range=(0.0, 30.0)
    )
    controller: str = knob(
        "pwm", "'pwm' (the seed's two-duty PWM controller) or 'pi' (the PI baseline)"
    )
    controller_state: str | None = knob(
        None,
        "SMA-study controller checkpoint (safetensors) for the PWM networks; none: the "
        "controller's physical prior, retuned online",
    )
    move_scheme: MoveScheme = knob(  # noqa: RUF009 (a Literal alias, not a call)
        "timed",
        "PWM moves of the controller's prior (no --controller-state): 'timed' (the network "
        "times the whole pulse) or 'onset' (the SMA study's default: wait for each move's "
        "onset); a glove reference moves all the time, and on the demo wave the onset "
        "scheme tracked at 18.2 deg RMSE against 10.6 deg timed (PI 15.3)",
    )
    adapter: PWMAdapterConfig = knob(  # noqa: RUF009 (a frozen dataclass is an immutable default)
        PWMAdapterConfig(), "how the reference stream becomes PWM moves (PWMAdapterConfig)"
    )
    feedback: str = knob(
        "truth",
        "'truth' (the simulator's angles) or 'camera' (read from the markers; the PWM "
        "controller then uses control.pwm.NOISY_SENSOR's settings)",
    )
    camera_seed: int = knob(0, "seed of the camera's sensor noise (feedback camera)")
    camera_wait: bool = knob(
        False,
        "feedback camera: wait for every picture (deterministic; a busy machine then holds "
        "up the server) instead of keeping the last measurement while it is not ready",
    )
    max_catch_up_s: float = knob(
        0.02,
        "most simulated time one tick may run to catch up with the wall clock (s); after a "
        "longer stall the simulation drops the time instead of blocking the server",
        range=(1e-3, 10.0),
    )

    def check(self) -> None:
        """A known controller and feedback (one line naming the command-line option), and
        a controller checkpoint only for the PWM controller."""
        check_controller_kind(self.controller)
        check_feedback_kind(self.feedback)
        if self.controller_state is not None and self.controller != "pwm":
            raise UserError("--controller-state is only used with --controller pwm")
