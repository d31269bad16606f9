"""Telemanipulation over TLS, with real certificates made here (a CA, a server certificate
it signed, and a CA that signed nothing): a round trip checked by CA and by pin, clients
that refuse a wrong pin, an unknown CA and a wrong name before they send their token, plain
TCP refused by a TLS server (and TLS by a plain one), and the bind rule: off loopback a
token and TLS. The hostile-input tests run over TLS too (test_tele_protocol.py)."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import datetime
import json
import socket
import ssl
from pathlib import Path
from typing import Any

import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
from typer.testing import CliRunner

from neuromanip.errors import UserError
from neuromanip.tele import protocol as P
from neuromanip.tele.client import PinMismatchError, TeleClient
from neuromanip.tele.config import ClientTLSConfig, ServerConfig, normalise_pin
from neuromanip.tele.server import TeleServer, certificate_sha256, server_tls_context

TOKEN = "correct-horse-battery-staple"


# ---------------------------------------------------------------------------- certificates
@dataclasses.dataclass(frozen=True)
class Certificates:
    """PEM files: a CA, the server certificate it signed (localhost, 127.0.0.1, ::1) and its
    key, another CA that signed nothing; the server certificate's SHA-256 (hex)."""

    ca: Path
    cert: Path
    key: Path
    other_ca: Path
    sha256: str


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


CA_USAGE = dict.fromkeys(
    (
        "digital_signature", "content_commitment", "key_encipherment", "data_encipherment",
        "key_agreement", "encipher_only", "decipher_only",
    ),
    False,
) | {"key_cert_sign": True, "crl_sign": True}  # fmt: skip


def _ca(common_name: str, now: datetime.datetime) -> tuple[x509.Certificate, Any]:
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name(common_name))
        .issuer_name(_name(common_name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(x509.KeyUsage(**CA_USAGE), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), False)
        .sign(key, hashes.SHA256())
    )
    return cert, key


def make_certificates(folder: Path) -> Certificates:
    """Write a test CA, a server certificate signed by it (ECDSA P-256, valid a day) and a
    second CA into ``folder``."""
    import ipaddress

    now = datetime.datetime.now(datetime.UTC)
    ca, ca_key = _ca("neuromanip test CA", now)
    other, _ = _ca("someone else's CA", now)
    key = ec.generate_private_key(ec.SECP256R1())
    names = [
        x509.DNSName("localhost"),
        x509.IPAddress(ipaddress.ip_address("127.0.0.1")),
        x509.IPAddress(ipaddress.ip_address("::1")),
    ]
    cert = (
        x509.CertificateBuilder()
        .subject_name(_name("neuromanip tele server"))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName(names), critical=False)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), False
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), False)
        .sign(ca_key, hashes.SHA256())
    )
    pem = serialization.Encoding.PEM
    files = Certificates(
        ca=folder / "ca.pem",
        cert=folder / "server.pem",
        key=folder / "server.key",
        other_ca=folder / "other_ca.pem",
        sha256=cert.fingerprint(hashes.SHA256()).hex(),
    )
    files.ca.write_bytes(ca.public_bytes(pem))
    files.other_ca.write_bytes(other.public_bytes(pem))
    files.cert.write_bytes(cert.public_bytes(pem))
    files.key.write_bytes(
        key.private_bytes(pem, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    )
    return files


@dataclasses.dataclass(frozen=True)
class Transport:
    """How a test reaches the server: plain TCP (``certs`` None) or TLS checked by the CA."""

    certs: Certificates | None = None

    def server(self) -> dict[str, str]:
        """``ServerConfig`` fields of this transport."""
        if self.certs is None:
            return {}
        return {"tls_cert": str(self.certs.cert), "tls_key": str(self.certs.key)}

    def serve_args(self) -> list[str]:
        """``neuromanip tele serve`` options of this transport."""
        return [arg for k, v in self.server().items() for arg in (f"--{k.replace('_', '-')}", v)]

    def client(self) -> ClientTLSConfig | None:
        """``TeleClient.connect(tls=...)`` of this transport."""
        return None if self.certs is None else ClientTLSConfig(ca_file=str(self.certs.ca))

    def context(self) -> ssl.SSLContext | None:
        """A client context for raw connections (asyncio ``ssl=`` or ``wrap``)."""
        if self.certs is None:
            return None
        return ssl.create_default_context(cafile=str(self.certs.ca))

    async def open(
        self, address: tuple[str, int]
    ) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
        """A raw asyncio connection."""
        return await asyncio.open_connection(*address, ssl=self.context())

    def socket(self, address: tuple[str, int], timeout_s: float) -> socket.socket:
        """A raw blocking socket (TLS-wrapped over TLS)."""
        sock = socket.create_connection(address, timeout=timeout_s)
        context = self.context()
        return sock if context is None else context.wrap_socket(sock, server_hostname=address[0])


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Certificates:
    return make_certificates(tmp_path_factory.mktemp("certs"))


def run(coro: Any) -> Any:
    return asyncio.run(asyncio.wait_for(coro, 30.0))


async def started(**overrides: Any) -> TeleServer:
    server = TeleServer(ServerConfig(port=0, **overrides))
    await server.start()
    return server


async def settled(server: TeleServer) -> None:
    """Wait until the server has finished with every connection."""
    for _ in range(200):
        if not server._handlers:
            return
        await asyncio.sleep(0.01)


# ---------------------------------------------------------------------------- the tests
def test_round_trip_over_tls_checked_by_ca_and_by_pin(certs: Certificates) -> None:
    pretty = certificate_sha256(str(certs.cert))
    assert pretty.replace(":", "").lower() == certs.sha256 and pretty.count(":") == 31

    async def main() -> None:
        server = await started(tls_cert=str(certs.cert), tls_key=str(certs.key))
        try:
            host, port = server.address
            client = await TeleClient.connect(
                host, port, tls=ClientTLSConfig(ca_file=str(certs.ca))
            )
            tls = client.writer.get_extra_info("ssl_object")
            assert tls.version() in ("TLSv1.2", "TLSv1.3")
            assert client.welcome["server"] == "neuromanip-tele"
            first = await client.recv()
            assert first["type"] == "state" and first["ack_seq"] == -1
            seq = await client.send_reference({"index.mcp": 0.5})
            while (state := await client.recv())["ack_seq"] < seq:
                pass
            assert state["reference_rad"][5] == pytest.approx(0.5)
            await client.ping()
            while (msg := await client.recv())["type"] != "pong":
                pass
            assert msg["seq"] == seq + 1
            await client.close()
            # pinned: the fingerprint as the server prints it, or plain hex, with or
            # without the CA check
            for tls_config in (
                ClientTLSConfig(pin_sha256=pretty),
                ClientTLSConfig(pin_sha256=certs.sha256, ca_file=str(certs.ca)),
                ClientTLSConfig(ca_file=str(certs.ca), server_name="localhost"),
            ):
                client = await TeleClient.connect(host, port, tls=tls_config, subscribe=())
                await client.ping()
                assert (await client.recv())["type"] == "pong"
                await client.close()
            assert server.stats["bad_messages"] == 0
        finally:
            await server.close()

    run(main())


def test_client_refuses_a_wrong_pin_unknown_ca_and_wrong_name(certs: Certificates) -> None:
    wrong_pin = "00" * 32
    refusals: list[tuple[ClientTLSConfig, type[Exception], str]] = [
        (ClientTLSConfig(pin_sha256=wrong_pin), PinMismatchError, "not the pinned one"),
        (  # the CA is right, the pin is not: the pin still decides
            ClientTLSConfig(ca_file=str(certs.ca), pin_sha256=wrong_pin),
            PinMismatchError,
            "not the pinned one",
        ),
        (ClientTLSConfig(ca_file=str(certs.other_ca)), ssl.SSLCertVerificationError, "issuer"),
        (ClientTLSConfig(), ssl.SSLCertVerificationError, "issuer"),  # the system's CAs
        (
            ClientTLSConfig(ca_file=str(certs.ca), server_name="tele.example.org"),
            ssl.SSLCertVerificationError,
            "mismatch",
        ),
    ]

    async def main() -> None:
        server = await started(tls_cert=str(certs.cert), tls_key=str(certs.key), token=TOKEN)
        try:
            host, port = server.address
            for tls_config, error, words in refusals:
                with pytest.raises(error, match=words):
                    # a wrong token: had the hello been sent, the server would count it
                    await TeleClient.connect(
                        host, port, token="wrong-token-of-enough-length", tls=tls_config
                    )
            await settled(server)
            assert server.stats["unauthorized"] == 0  # no token ever reached the server
            assert server.stats["bad_messages"] == 0 and not server.clients
            good = ClientTLSConfig(ca_file=str(certs.ca), pin_sha256=certs.sha256)
            client = await TeleClient.connect(host, port, token=TOKEN, tls=good)
            await client.close()
        finally:
            await server.close()

    run(main())
    with pytest.raises(UserError, match=r"ca_file \(--tls-ca\)"):
        run(TeleClient.connect("127.0.0.1", 1, tls=ClientTLSConfig(ca_file="/no/such.pem")))


def test_plain_tcp_to_a_tls_server_and_tls_to_a_plain_one(certs: Certificates) -> None:
    async def main() -> None:
        server = await started(
            tls_cert=str(certs.cert), tls_key=str(certs.key), handshake_timeout_s=1.0
        )
        plain = await started()
        try:
            # a plain client's hello never reaches the protocol: no welcome, closed
            reader, writer = await asyncio.open_connection(*server.address)
            writer.write(P.encode(P.hello_message(subscribe=())) + P.encode({"type": "ping"}))
            received = b""
            with contextlib.suppress(ConnectionError):  # read until the server closes
                while chunk := await asyncio.wait_for(reader.read(65536), 5.0):
                    received += chunk
            assert b"welcome" not in received and b"pong" not in received
            writer.close()
            with pytest.raises((P.ProtocolError, asyncio.IncompleteReadError, ConnectionError)):
                await TeleClient.connect(*server.address)
            # a plain client that says nothing is dropped after the handshake timeout
            reader, writer = await asyncio.open_connection(*server.address)
            assert await asyncio.wait_for(reader.read(65536), 5.0) == b""
            writer.close()
            # a TLS client of a plain server fails in the handshake
            with pytest.raises(ssl.SSLError):
                await TeleClient.connect(*plain.address, tls=ClientTLSConfig(ca_file=str(certs.ca)))
            await settled(server)
            assert server.stats["bad_messages"] == 0 and server.stats["connections"] == 0
            # and the TLS server still serves a TLS client
            client = await TeleClient.connect(
                *server.address, tls=ClientTLSConfig(ca_file=str(certs.ca))
            )
            assert client.welcome["type"] == "welcome"
            await client.close()
        finally:
            await server.close()
            await plain.close()

    run(main())


def test_off_loopback_needs_a_token_and_tls(certs: Certificates) -> None:
    tls = {"tls_cert": str(certs.cert), "tls_key": str(certs.key)}
    for host in ("0.0.0.0", "::", "192.168.1.10", "example.org"):
        with pytest.raises(UserError, match=r"requires --token and TLS \(--tls-cert, --tls-key\)"):
            ServerConfig(host=host)
        with pytest.raises(UserError, match=r"requires TLS \(--tls-cert, --tls-key\) \("):
            ServerConfig(host=host, token=TOKEN)
        with pytest.raises(UserError, match=r"requires --token \("):
            ServerConfig(host=host, **tls)
        assert ServerConfig(host=host, token=TOKEN, **tls).tls
    for host in ("127.0.0.1", "::1", "localhost"):  # loopback: plain TCP, no token, as before
        assert not ServerConfig(host=host).tls
    with pytest.raises(UserError, match="--tls-key needs --tls-cert"):
        ServerConfig(tls_key=str(certs.key))
    assert ServerConfig(tls_cert=str(certs.cert)).tls_key is None  # key in the cert file
    assert normalise_pin(certificate_sha256(str(certs.cert))) == certs.sha256
    for bad in ("abc", "zz" * 32, certs.sha256 + "00"):
        with pytest.raises(UserError, match=r"pin_sha256 \(--tls-pin\)"):
            ClientTLSConfig(pin_sha256=bad)
    # certificates that cannot be loaded: one line naming the options, at start
    for cert, key in ((certs.cert, certs.cert.parent / "none.key"), (certs.cert, certs.ca)):
        with pytest.raises(UserError, match=r"--tls-cert .* cannot load"):
            server_tls_context(ServerConfig(tls_cert=str(cert), tls_key=str(key)))

    async def main() -> None:  # served on every interface, reached on loopback
        server = await started(host="0.0.0.0", token=TOKEN, **tls)
        try:
            port = server.address[1]
            good = ClientTLSConfig(ca_file=str(certs.ca))
            with pytest.raises(P.ProtocolError, match="unauthorized"):
                await TeleClient.connect("127.0.0.1", port, tls=good)
            client = await TeleClient.connect("127.0.0.1", port, token=TOKEN, tls=good)
            assert client.welcome["type"] == "welcome"
            await client.close()
        finally:
            await server.close()

    run(main())


def test_serve_command_refuses_off_loopback_without_tls(certs: Certificates) -> None:
    from neuromanip.cli import app

    runner = CliRunner()
    serve = ["tele", "serve", "--host", "0.0.0.0", "--port", "0", "--duration-s", "0.1"]
    result = runner.invoke(app, [*serve, "--token", TOKEN])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "requires TLS (--tls-cert, --tls-key)" in lines[0], lines
    result = runner.invoke(app, [*serve, "--tls-cert", str(certs.cert)])
    assert result.exit_code == 2 and "requires --token" in result.output
    missing = str(certs.cert.parent / "missing.pem")
    result = runner.invoke(app, [*serve, "--token", TOKEN, "--tls-cert", missing])
    assert result.exit_code == 2 and "--tls-cert" in result.output
    assert "cannot read" in result.output
    result = runner.invoke(app, ["tele", "serve", "--help"])
    assert "--tls-cert" in result.output and "--tls-key" in result.output


def test_certificate_helpers_report_what_is_wrong(tmp_path: Path) -> None:
    text_file = tmp_path / "not.pem"
    text_file.write_text(json.dumps({"not": "a certificate"}))
    with pytest.raises(UserError, match="holds no PEM certificate"):
        certificate_sha256(str(text_file))
    with pytest.raises(UserError, match="cannot read"):
        certificate_sha256(str(tmp_path / "missing.pem"))


def test_the_browser_viewer_connects_over_tls_by_pin(certs: Certificates) -> None:
    """`tele view --tls-pin`: the viewer's session reaches a TLS server and shows its
    states; a wrong pin never connects."""
    import time

    from neuromanip.tele.config import ClientTLSConfig
    from neuromanip.tele.server import ServerThread
    from neuromanip.tele.slave import SlaveConfig
    from neuromanip.tele.viewer import HandViewer, ViewerSession

    config = ServerConfig(port=0, tls_cert=str(certs.cert), tls_key=str(certs.key))
    with ServerThread(config, slave_config=SlaveConfig(controller="pi")) as server:
        for pin, expect in ((certs.sha256, True), ("00" * 32, False)):
            viewer = HandViewer(port=0, plain_lighting=True)
            tls = ClientTLSConfig(pin_sha256=pin)
            session = ViewerSession(viewer, *server.address, tls=tls, retry_s=0.2).start()
            try:
                deadline = time.monotonic() + (10.0 if expect else 2.0)
                while time.monotonic() < deadline and session.states == 0:
                    time.sleep(0.05)
                assert (session.states > 0) is expect
            finally:
                session.stop()
                viewer.close()
