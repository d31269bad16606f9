"""Telemanipulation protocol and slave server: framing round trip, versioning, references
and acks, abuse handling (malformed, oversized, too frequent, unauthenticated), fuzzing,
a 50-client churn while a follower keeps its update rate, the glove formats and the
scripted-session study. The hostile-input tests run over plain TCP and over TLS (the
``transport`` fixture; certificates from test_tele_tls.py)."""

import asyncio
import json
import math
import os
import re
import ssl
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.tele import protocol as P
from neuromanip.tele.client import TeleClient, parse_address
from neuromanip.tele.glove import (
    GloveFormatError,
    demo_recording,
    glove_line,
    glove_stream,
    parse_glove_csv,
    parse_glove_line,
    read_glove_csv,
    serve_glove_lines,
    write_glove_csv,
)
from neuromanip.tele.server import ServerConfig, ServerThread, TeleServer, check_bind, is_loopback
from test_tele_tls import Certificates, Transport, make_certificates

TOKEN = "correct-horse-battery-staple"
PLAIN = Transport()


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Certificates:
    return make_certificates(tmp_path_factory.mktemp("certs"))


@pytest.fixture(params=["tcp", "tls"])
def transport(request: pytest.FixtureRequest, certs: Certificates) -> Transport:
    """Plain TCP, or TLS with certificates made for this module."""
    return Transport(certs if request.param == "tls" else None)


def run(coro: Any) -> Any:
    return asyncio.run(asyncio.wait_for(coro, 30.0))


async def started(via: Transport = PLAIN, **overrides: Any) -> TeleServer:
    server = TeleServer(ServerConfig(port=0, **via.server(), **overrides))
    await server.start()
    return server


async def raw(
    server: TeleServer, via: Transport = PLAIN
) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
    return await via.open(server.address)


async def recv(reader: asyncio.StreamReader, kind: str | None = None) -> dict[str, Any]:
    """The next message (of ``kind``, skipping others)."""
    while True:
        body = await asyncio.wait_for(P.read_frame(reader, P.DEFAULT_MAX_SERVER_MESSAGE_BYTES), 5)
        msg = json.loads(body)
        if kind is None or msg["type"] == kind:
            return msg


async def closed(reader: asyncio.StreamReader) -> bool:
    """True if the server closes the connection (after any pending messages)."""
    try:
        while await asyncio.wait_for(reader.read(65536), 5):
            pass
    except (ConnectionError, ssl.SSLError):
        pass
    return True


# ---------------------------------------------------------------------------- framing
def test_frame_round_trip_and_field_checks() -> None:
    msg = P.reference_message(7, {"index.mcp": 0.5, "thumb.abd": -0.1})
    data = P.encode(msg)
    (length,) = struct.unpack("!I", data[:4])
    assert length == len(data) - 4
    obj = P.decode(data[4:], allowed_types=P.CLIENT_TYPES)
    assert obj["v"] == P.SCHEMA_VERSION == 1
    parsed = P.parse_client_message(obj)
    assert parsed == P.Reference(seq=7, angles_rad={5: 0.5, 0: -0.1})
    hello = P.parse_client_message(
        P.decode(
            P.encode(P.hello_message(role="observer", token="t", name="x"))[4:],
            allowed_types=P.CLIENT_TYPES,
        )
    )
    assert hello == P.Hello(role="observer", token="t", subscribe=("state",), name="x")
    listed = P.parse_client_message({"type": "reference", "seq": 0, "angles_rad": list(range(20))})
    assert isinstance(listed, P.Reference) and listed.angles_rad[19] == 19.0
    # unknown extra fields are ignored (forward compatible)
    assert P.parse_client_message({"v": 1, "type": "ping", "seq": 3, "new": [1]}) == P.Ping(3, None)
    with pytest.raises(P.ProtocolError, match="too_large"):
        P.encode({"type": "ping", "x": "a" * 100}, max_bytes=50)
    with pytest.raises(ValueError):
        P.encode({"type": "ping", "t": math.nan})


@pytest.mark.parametrize(
    ("body", "code"),
    [
        (b"\xff\xfe", "bad_json"),
        (b"[1, 2]", "bad_json"),
        (b'{"v": 1, "type": "ping", "seq": NaN}', "bad_json"),
        (b"[" * 5000 + b"]" * 5000, "bad_json"),
        (b'{"type": "ping", "seq": 1}', "version"),
        (b'{"v": 2, "type": "ping", "seq": 1}', "version"),
        (b'{"v": true, "type": "ping", "seq": 1}', "version"),
        (b'{"v": 1, "type": "launch"}', "unknown_type"),
        (b'{"v": 1, "type": "ping", "seq": -1}', "bad_message"),
        (b'{"v": 1, "type": "ping", "seq": true}', "bad_message"),
        (b'{"v": 1, "type": "ping", "seq": 1e3}', "bad_message"),
        (
            b'{"v": 1, "type": "reference", "seq": 1, "angles_rad": {"index.knee": 1}}',
            "bad_message",
        ),
        (
            b'{"v": 1, "type": "reference", "seq": 1, "angles_rad": {"index.mcp": "1"}}',
            "bad_message",
        ),
        (b'{"v": 1, "type": "reference", "seq": 1, "angles_rad": [1, 2]}', "bad_message"),
        (
            b'{"v": 1, "type": "reference", "seq": 1, "angles_rad": {"index.mcp": 1e400}}',
            "bad_message",
        ),
        (b'{"v": 1, "type": "hello", "role": "admin"}', "bad_message"),
        (b'{"v": 1, "type": "hello", "subscribe": ["secrets"]}', "bad_message"),
    ],
)
def test_malformed_messages_are_protocol_errors(body: bytes, code: str) -> None:
    with pytest.raises(P.ProtocolError) as info:
        P.parse_client_message(P.decode(body, allowed_types=P.CLIENT_TYPES))
    assert info.value.code == code
    assert info.value.fatal == (code == "version")


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4)
    ),
    max_leaves=12,
)
message_like = st.fixed_dictionaries(
    {"v": st.sampled_from([1, 1, 1, 2, "1"]), "type": st.sampled_from([*P.CLIENT_TYPES, "x"])},
    optional={
        "seq": json_values | st.integers(-3, 2**64),
        "angles_rad": json_values
        | st.dictionaries(st.sampled_from(JOINT_NAMES), json_values, max_size=3),
        "role": json_values | st.sampled_from(P.ROLES),
        "token": json_values,
        "subscribe": json_values,
        "t": json_values,
    },
)


@settings(max_examples=400, deadline=None)
@given(obj=message_like | json_values)
def test_parser_never_fails_other_than_protocol_error(obj: Any) -> None:
    body = json.dumps(obj).encode()
    try:
        msg = P.parse_client_message(P.decode(body, allowed_types=P.CLIENT_TYPES))
    except P.ProtocolError as exc:
        assert exc.code in P.ERROR_CODES
        return
    assert isinstance(msg, P.Hello | P.Reference | P.Ping | P.Bye)


# ---------------------------------------------------------------------------- the slave
def test_slave_clock_controller_and_references() -> None:
    from neuromanip.tele.controller import PWMDutyController
    from neuromanip.tele.slave import PIDutyController, SlaveConfig, SlaveHand

    assert isinstance(SlaveHand().controller, PWMDutyController)  # the default
    slave = SlaveHand(SlaveConfig(controller="pi"))
    assert isinstance(slave.controller, PIDutyController)
    assert slave.describe()["controller"] == "pi (baseline)"
    assert slave.advance_to(0.0105) == 10 and slave.steps == 10  # whole 1 ms steps only
    assert slave.advance_to(0.0109) == 0
    assert slave.advance_to(5.0) == 20  # at most max_catch_up_s (20 ms) per call
    slave.skip_to(5.0)
    assert slave.time_s == pytest.approx(5.0)
    # the wires stay off at the rest reference, and heat towards a flexion reference
    slave.advance_to(5.2)
    assert np.all(slave.duty == 0.0)
    slave.set_reference({JOINT_NAMES.index("index.mcp"): 1.0, JOINT_NAMES.index("index.abd"): 9.0})
    assert slave.reference_rad[JOINT_NAMES.index("index.abd")] == pytest.approx(math.radians(20))
    slave.advance_to(5.4)
    a = list(slave.hand.actuator_names).index("index.mcp")
    assert slave.duty[a] > 0.5 and slave.duty[np.arange(8) != a].max() == 0.0
    pi = PIDutyController(1)
    for _ in range(100):  # saturated at full duty: the integral must not wind up
        assert pi.duty(np.array([1.5]), np.array([0.0]), ambient_c=20.0, dt_s=0.02)[0] == 1.0
    assert pi.integral[0] == 0.0
    # the PWM controller: a move at full duty (Fig. 8's maximum speed) on the one wire
    pwm = SlaveHand()
    pwm.set_reference({JOINT_NAMES.index("index.mcp"): 1.0})
    pwm.advance_to(0.1)
    assert pwm.duty[a] == 1.0 and pwm.duty[np.arange(8) != a].max() == 0.0


# ---------------------------------------------------------------------------- the server
def test_session_welcome_reference_ack_and_passive_pose() -> None:
    async def main() -> None:
        server = await started()
        try:
            client = await TeleClient.connect(*server.address)
            welcome = client.welcome
            assert welcome["v"] == 1 and welcome["server"] == "neuromanip-tele"
            assert welcome["joint_names"] == list(JOINT_NAMES)
            assert len(welcome["pulled_joints"]) == 8
            first = await client.recv()
            assert first["type"] == "state" and first["ack_seq"] == -1
            seqs = [(await recv(client.reader, "state"))["seq"] for _ in range(10)]
            assert np.diff(seqs).tolist() == [1] * 9  # every tick, none dropped
            seq = await client.send_reference({"index.abd": 0.1, "index.mcp": 0.5, "ring.dip": 9.0})
            while (state := await client.recv())["ack_seq"] < seq:
                pass
            ref = state["reference_rad"]
            assert ref[JOINT_NAMES.index("index.abd")] == pytest.approx(0.1)
            assert ref[JOINT_NAMES.index("index.mcp")] == pytest.approx(0.5)
            assert ref[JOINT_NAMES.index("ring.dip")] == pytest.approx(
                math.radians(100.0)
            )  # clipped
            # the sideways joint is passive: it is at its reference in the same state
            assert state["measured_rad"][JOINT_NAMES.index("index.abd")] == pytest.approx(0.1)
            assert len(state["temperature_c"]) == len(state["duty"]) == 8
            await client.ping()
            pong = await recv(client.reader, "pong")
            assert pong["seq"] == seq + 1
            await client.close()
            # a slower client: every 4th state of the 200 Hz stream
            slow = await TeleClient.connect(*server.address, max_hz=50.0)
            assert slow.welcome["state_hz"] == 50.0
            seqs = [(await recv(slow.reader, "state"))["seq"] for _ in range(3)]
            assert np.diff(seqs).tolist() == [4, 4]
            await slow.close()
        finally:
            await server.close()

    run(main())


def test_versions_tokens_observers_and_limits(transport: Transport) -> None:
    tls = transport.client()

    async def main() -> None:
        server = await started(
            transport, token=TOKEN, max_message_bytes=1024, handshake_timeout_s=0.3
        )
        try:
            host, port = server.address
            for token in (None, "wrong-token-of-enough-length"):
                with pytest.raises(P.ProtocolError, match="unauthorized"):
                    await TeleClient.connect(host, port, token=token, tls=tls)
            observer = await TeleClient.connect(host, port, token=TOKEN, role="observer", tls=tls)
            await observer.send_reference({"index.mcp": 0.3})
            err = await recv(observer.reader, "error")
            assert err["code"] == "not_operator" and not err["fatal"]
            # another schema version: a fatal error, then the server closes
            reader, writer = await raw(server, transport)
            writer.write(P.frame(b'{"v": 99, "type": "hello"}'))
            err = await recv(reader)
            assert (err["code"], err["fatal"]) == ("version", True)
            assert await closed(reader)
            # oversized: refused from the length prefix alone
            reader, writer = await raw(server, transport)
            writer.write(P.encode(P.hello_message(token=TOKEN)))
            await recv(reader, "welcome")
            writer.write(struct.pack("!I", 10_000_000) + b"x" * 100)
            err = await recv(reader, "error")
            assert (err["code"], err["fatal"]) == ("too_large", True)
            assert await closed(reader)
            # silence: the handshake times out
            reader, writer = await raw(server, transport)
            err = await recv(reader)
            assert err["code"] == "handshake"
            assert await closed(reader)
            # the observer was served all along
            await observer.ping()
            assert (await recv(observer.reader, "pong"))["type"] == "pong"
            assert server.stats["unauthorized"] == 2 and server.stats["oversized"] == 1
            await observer.close()
        finally:
            await server.close()

    run(main())


def test_malformed_then_too_many_bad_messages_closes(transport: Transport) -> None:
    async def main() -> None:
        server = await started(transport, max_bad_messages=3)
        try:
            client = await TeleClient.connect(*server.address, subscribe=(), tls=transport.client())
            client.writer.write(P.frame(b"{not json"))
            err = await recv(client.reader, "error")
            assert (err["code"], err["fatal"]) == ("bad_json", False)
            await client.ping()  # still served
            assert (await recv(client.reader, "pong"))["type"] == "pong"
            client.writer.write(P.frame(b'{"v": 1, "type": "ping"}') * 2)
            errors = [await recv(client.reader, "error") for _ in range(2)]
            assert [e["fatal"] for e in errors] == [False, True]
            assert await closed(client.reader)
        finally:
            await server.close()

    run(main())


def test_too_frequent_messages_are_dropped_then_closed(transport: Transport) -> None:
    tls = transport.client()

    async def main() -> None:
        server = await started(transport, max_messages_per_s=50, burst=10, max_rate_violations=200)
        try:
            client = await TeleClient.connect(*server.address, subscribe=(), tls=tls)
            pings = b"".join(P.encode({"type": "ping", "seq": i}) for i in range(100))
            client.writer.write(pings)
            pongs, errors = 0, []
            while pongs + len(errors) < 11:
                msg = await recv(client.reader)
                pongs += msg["type"] == "pong"
                if msg["type"] == "error":
                    errors.append(msg)
            assert 10 <= pongs <= 12  # the burst, plus what refilled meanwhile
            assert errors[0]["code"] == "rate_limited" and not errors[0]["fatal"]
            client.writer.write(pings * 3)  # keeps flooding: closed
            assert await closed(client.reader)
            assert server.stats["rate_limited"] > 200
            other = await TeleClient.connect(*server.address, tls=tls)  # others are unaffected
            await other.close()
        finally:
            await server.close()

    run(main())


def test_bind_needs_a_token_off_loopback() -> None:
    for host in ("127.0.0.1", "127.5.6.7", "::1", "[::1]", "localhost"):
        assert is_loopback(host)
        check_bind(host, None)
    for host in ("0.0.0.0", "::", "192.168.1.10", "10.0.0.1", "example.org", ""):
        assert not is_loopback(host)
        with pytest.raises(UserError, match="requires --token"):
            ServerConfig(host=host)
        with pytest.raises(UserError, match="requires TLS"):  # a token alone is not enough
            ServerConfig(host=host, token=TOKEN)
        tls = {"tls_cert": "server.pem", "tls_key": "server.key"}  # config only, never bound
        assert ServerConfig(host=host, token=TOKEN, **tls).token == TOKEN
    with pytest.raises(UserError, match="at least 16"):
        ServerConfig(host="0.0.0.0", token="short")
    assert ServerConfig().host == "127.0.0.1"


def test_parse_address() -> None:
    assert parse_address("127.0.0.1:8765") == ("127.0.0.1", 8765)
    assert parse_address("[::1]:9") == ("::1", 9)
    for bad in ("127.0.0.1", ":80", "host:0", "host:x", "host:70000"):
        with pytest.raises(UserError, match="HOST:PORT"):
            parse_address(bad)


# ---------------------------------------------------------------------------- fuzzing
@pytest.fixture
def live_server(transport: Transport) -> Iterator[tuple[ServerThread, Transport]]:
    config = ServerConfig(
        port=0, max_message_bytes=4096, handshake_timeout_s=0.5, **transport.server()
    )
    with ServerThread(config) as thread:
        yield thread, transport


def _frames(payloads: list[bytes]) -> bytes:
    return b"".join(struct.pack("!I", len(p)) + p for p in payloads)


fuzz_payload = st.one_of(
    st.binary(max_size=64),
    message_like.map(lambda m: json.dumps(m).encode()),
    json_values.map(lambda m: json.dumps(m).encode()),
)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    hello=st.booleans(),
    payloads=st.lists(fuzz_payload, max_size=4),
    tail=st.binary(max_size=8),
    lying_length=st.none() | st.integers(0, 2**32 - 1),
)
def test_fuzzed_clients_never_crash_the_server(
    live_server: tuple[ServerThread, Transport],
    hello: bool,
    payloads: list[bytes],
    tail: bytes,
    lying_length: int | None,
) -> None:
    server, via = live_server
    data = P.encode(P.hello_message(subscribe=())) if hello else b""
    data += _frames(payloads)
    if lying_length is not None:
        data += struct.pack("!I", lying_length) + tail  # a frame whose body never comes
    else:
        data += tail  # a torn header or garbage
    with via.socket(server.address, timeout_s=2) as sock:
        sock.sendall(data)
        sock.settimeout(0.05)
        end = time.monotonic() + 0.2  # read replies (states, if it subscribed) for a while
        try:
            while sock.recv(65536) and time.monotonic() < end:
                pass
        except (TimeoutError, ConnectionError, ssl.SSLError):
            pass
    # the server still serves a well-behaved client
    with via.socket(server.address, timeout_s=2) as sock:
        sock.sendall(P.encode(P.hello_message(subscribe=())) + P.encode({"type": "ping", "seq": 1}))
        kinds = [json.loads(P.recv_frame(sock))["type"] for _ in range(2)]
        assert kinds == ["welcome", "pong"]


# ---------------------------------------------------------------------------- load
SERVE_SCRIPT = """
import sys
from neuromanip.cli import main
main(["tele", "serve", "--port", "0", "--camera-hz", "0", "--duration-s", "25", *sys.argv[1:]])
"""


@pytest.fixture
def server_process(transport: Transport) -> Iterator[tuple[str, int]]:
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVE_SCRIPT, *transport.serve_args()],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        found = re.search(r"tele server on ([\d.]+):(\d+)", line)
        assert found, line
        if transport.certs is not None:  # the fingerprint a client would pin
            pin = transport.certs.sha256.upper()
            assert f"TLS, certificate SHA-256 {':'.join(re.findall('..', pin))};" in line, line
        else:
            assert "(plain TCP;" in line, line
        yield found.group(1), int(found.group(2))
    finally:
        proc.terminate()
        proc.wait(10)


# Over TLS the 50 churning clients' handshakes cost enough CPU that on a loaded or
# slower 2-core machine the follower's rate dips below 30 Hz (seen at load average 3.5),
# so that case runs with the slow ones (make test-slow); the TLS hostile-input cases
# above stay in the default run.
@pytest.mark.parametrize(
    "transport", ["tcp", pytest.param("tls", marks=pytest.mark.slow)], indirect=True
)
def test_fifty_clients_churn_while_a_follower_keeps_30_hz(
    server_process: tuple[str, int], transport: Transport
) -> None:
    host, port = server_process
    tls = transport.client()
    duration = 3.0

    async def churner(k: int, stop_at: float) -> int:
        rng = np.random.default_rng(k)
        cycles = 0
        while time.monotonic() < stop_at:
            reader, writer = await transport.open((host, port))
            subscribed = k % 2 == 1
            writer.write(P.encode(P.hello_message(subscribe=("state",) if subscribed else ())))
            end = time.monotonic() + rng.uniform(0.1, 0.6)
            seq = 0
            while time.monotonic() < end:
                angles = {"index.mcp": float(rng.uniform(0, 1.5)), "thumb.abd": 0.1}
                writer.write(P.encode(P.reference_message(seq, angles)))
                seq += 1
                if subscribed and k % 3 == 0:  # some read their states, others never do
                    await asyncio.wait_for(reader.read(65536), 1.0)
                await asyncio.sleep(0.02)
            if k % 4 == 0:
                writer.write(struct.pack("!I", 500) + b'{"v": 1, "ty')  # torn mid-frame
            writer.transport.abort()  # no bye, no FIN: a reset
            cycles += 1
        return cycles

    async def follower(stop_at: float) -> list[float]:
        client = await TeleClient.connect(host, port, role="observer", name="follower", tls=tls)
        times = []
        try:
            while time.monotonic() < stop_at:
                msg = await client.recv()
                if msg["type"] == "state":
                    times.append(time.monotonic())
        finally:
            await client.close()
        return times

    async def main() -> tuple[list[float], list[int], dict[str, Any]]:
        stop_at = time.monotonic() + duration
        results = await asyncio.gather(follower(stop_at), *(churner(k, stop_at) for k in range(50)))
        probe = await TeleClient.connect(host, port, tls=tls)
        state = await recv(probe.reader, "state")
        await probe.close()
        return results[0], list(results[1:]), state

    times, cycles, state = run(main())
    arrivals = np.asarray(times)
    assert sum(cycles) >= 100  # every client connected and dropped several times
    rate = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0])
    assert rate >= 30.0, rate
    # and in every half second of the run, not just on average
    edges = np.arange(arrivals[0], arrivals[-1] - 0.5, 0.25)
    counts = [np.count_nonzero((arrivals >= e) & (arrivals < e + 0.5)) for e in edges]
    assert min(counts) >= 15, counts
    assert state["clients"] <= 3  # the dropped clients were all cleaned up (probe + stragglers)


# ---------------------------------------------------------------------------- glove
def test_glove_csv_round_trip_and_errors(tmp_path: Path) -> None:
    rec = demo_recording(1.0, 20.0)
    write_glove_csv(tmp_path / "s.csv", rec)
    back = read_glove_csv(tmp_path / "s.csv")
    assert back.joints == rec.joints
    np.testing.assert_allclose(back.angles_rad, rec.angles_rad, atol=1e-7)
    np.testing.assert_allclose(back.t_s, rec.t_s, atol=1e-9)
    text = "# comment\nt_s,index.mcp_rad,thumb.abd_deg\n0,0.5,10\n0.1,0.6,-10\n"
    parsed = parse_glove_csv(text)
    assert parsed.joints == (JOINT_NAMES.index("index.mcp"), JOINT_NAMES.index("thumb.abd"))
    np.testing.assert_allclose(parsed.angles_rad[1], [0.6, math.radians(-10)])
    assert parsed.at(0.05) == parsed.sample(0).angles_rad
    for bad, match in (
        ("", "empty"),
        ("time,index.mcp_deg\n0,1\n", "start with t_s"),
        ("t_s,index.knee_deg\n0,1\n", "not <joint>_deg"),
        ("t_s,index.mcp\n0,1\n", "not <joint>_deg"),
        ("t_s,index.mcp_deg,index.mcp_rad\n0,1,1\n", "twice"),
        ("t_s,index.mcp_deg\n0\n", "row 2"),
        ("t_s,index.mcp_deg\n0,x\n", "not a number"),
        ("t_s,index.mcp_deg\n0,nan\n", "non-finite"),
        ("t_s,index.mcp_deg\n1,0\n0,0\n", "must not decrease"),
        ("t_s,index.mcp_deg\n", "no samples"),
    ):
        with pytest.raises(GloveFormatError, match=match):
            parse_glove_csv(bad)
    with pytest.raises(UserError, match="cannot read"):
        read_glove_csv(tmp_path / "missing.csv")


def test_glove_json_lines_over_tcp() -> None:
    sample = parse_glove_line(b'{"t_s": 0.5, "angles_deg": {"index.mcp": 90}}')
    assert sample.t_s == 0.5 and sample.angles_rad == {5: pytest.approx(math.pi / 2)}
    assert parse_glove_line(glove_line(sample)).angles_rad == {5: pytest.approx(math.pi / 2)}
    for bad in (
        b"nope",
        b"[]",
        b'{"angles_deg": {"x": 1}}',
        b'{"angles_rad": {}, "angles_deg": {}}',
        b'{"angles_deg": {"index.mcp": "1"}}',
        b'{"t_s": "now", "angles_deg": {}}',
    ):
        with pytest.raises(GloveFormatError):
            parse_glove_line(bad)

    async def main() -> list[Any]:
        rec = demo_recording(0.2, 50.0)
        glove = await serve_glove_lines(rec, speed=20.0)
        host, port = glove.sockets[0].getsockname()[:2]
        try:
            return [s async for s in glove_stream(host, port)]
        finally:
            glove.close()

    samples = run(main())
    assert len(samples) == 11
    assert samples[-1].t_s == pytest.approx(0.2)
    assert set(samples[0].angles_rad) == set(demo_recording(0.2, 50.0).joints)


# ---------------------------------------------------------------------------- the study
def test_scripted_session_study_and_cli(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from neuromanip.cli import app

    runner = CliRunner()
    scenario = tmp_path / "session.csv"
    assert (
        runner.invoke(
            app, ["tele", "demo-scenario", str(scenario), "--duration-s", "1.5"]
        ).exit_code
        == 0
    )
    argv = ["tele", "--local", "--scenario", str(scenario), "--out", str(tmp_path / "run")]
    result = runner.invoke(app, argv)
    assert result.exit_code == 0, result.output
    assert "pwm_truth: sma-pwm (generalised, prior), feedback truth" in result.output
    merged = json.loads((tmp_path / "run" / "results.json").read_text())
    assert merged["scale"] == "custom" and merged["scenario_s"] == pytest.approx(1.5)
    session = tmp_path / "run" / "pwm_truth"
    results = json.loads((session / "results.json").read_text())
    for key in ("tracking_rmse_deg", "latency_ms_p50", "latency_ms_p99", "update_hz"):
        assert isinstance(results[key], float) and math.isfinite(results[key])
        assert merged[f"pwm_truth.{key}"] == results[key]
    assert results["references_acknowledged"] == results["references_sent"] == 76
    assert 150 <= results["update_hz"] <= 210  # publish_hz 200
    assert results["latency_ms_p50"] < results["latency_ms_p99"] < 100
    assert 0 < results["tracking_rmse_deg"] < 60
    assert results["controller"] == "sma-pwm (generalised, prior)"
    assert results["feedback"] == "truth" and results["feedback_missing_fraction"] == 0.0
    assert 0.9 < results["sim_to_wall_ratio"] < 1.1  # the hand ran in real time
    lines = (session / "metrics.jsonl").read_text().splitlines()
    assert len(lines) == results["states_received"]
    assert (session / "figures" / "tracking.png").stat().st_size > 0
    # a finished run is reused with --resume, never overwritten without --force
    again = runner.invoke(app, [*argv, "--resume"])
    assert again.exit_code == 0 and json.loads((session / "results.json").read_text()) == results
    bad = runner.invoke(app, argv)
    assert bad.exit_code == 2 and "--force" in bad.output
    # user mistakes: one line, exit status 2
    bad = runner.invoke(
        app, ["tele", "--local", "--scenario", str(tmp_path / "none.csv"), "--out", str(tmp_path)]
    )
    assert bad.exit_code == 2 and "cannot read" in bad.output
    assert not (tmp_path / "config.json").exists()  # nothing was claimed
    bad = runner.invoke(app, ["tele", "--local", "--scale", "smoke"])
    assert bad.exit_code == 2 and "--scale needs --out" in bad.output
    bad = runner.invoke(app, ["tele", "serve", "--host", "0.0.0.0", "--port", "0"])
    assert bad.exit_code == 2 and "requires --token" in bad.output
    for args, message in (
        (["--controller", "pid"], "--controller 'pid' is not allowed"),
        (["--feedback", "eyes"], "--feedback 'eyes' is not allowed"),
        (["--controller-state", str(tmp_path / "none.safetensors")], "does not exist"),
        (["--controller", "pi", "--controller-state", str(scenario)], "only used with"),
    ):
        argv = ["tele", "--local", "--scenario", str(scenario), "--out", str(tmp_path / "x")]
        bad = runner.invoke(app, argv + args)
        assert bad.exit_code == 2 and message in bad.output, bad.output


def test_a_scale_runs_its_sessions_unless_a_session_is_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`tele --local --scale quick` replays the scale's three sessions and records the
    scale; --controller/--feedback replace them by the one session named. (typer's own
    copy of click once made every option look user-given, so a scale ran one session.)"""
    from typer.testing import CliRunner

    import neuromanip.studies.tele.study as tele_study
    from neuromanip.cli import app
    from neuromanip.studies.tele.config import TeleStudyConfig

    seen: list[TeleStudyConfig] = []

    def capture(study: TeleStudyConfig, *_: Any, **__: Any) -> dict[str, Any]:
        seen.append(study)
        return {}

    monkeypatch.setattr(tele_study, "run", capture)
    runner = CliRunner()
    argv = ["tele", "--local", "--scale", "quick", "--out", str(tmp_path / "q")]
    assert runner.invoke(app, argv).exit_code == 0
    assert seen[-1] == TeleStudyConfig.quick()
    assert runner.invoke(app, [*argv, "--feedback", "camera"]).exit_code == 0
    assert seen[-1].sessions == ("pwm_camera",)
