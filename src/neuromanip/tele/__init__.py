"""Telemanipulation (seed 002, sections 1 and 8): the wire protocol, the slave server
(SMA hand + the seed's PWM controller + camera feedback), clients, the glove input and the
browser viewer.

The names below load on first use: ``from neuromanip.tele import ServerConfig`` imports
only the light ``tele.config``, not the simulator or torch. ``tele.viewer``
(``HandViewer``, ``ViewerSession``) needs the ``viewer`` extra (viser) to draw; it is
imported on its own so that the server runs without it. See docs/telemanipulation.md.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "client": ["PinMismatchError", "TeleClient", "client_tls_context", "parse_address"],
        "config": [
            "ClientTLSConfig",
            "normalise_pin",
            "PWMAdapterConfig",
            "ServerConfig",
            "SlaveConfig",
            "check_bind",
            "is_loopback",
        ],
        "controller": ["PWMDutyController"],
        "feedback": ["CameraFeedback", "TruthFeedback"],
        "glove": ["GloveRecording", "read_glove_csv", "write_glove_csv", "demo_recording"],
        "protocol": ["SCHEMA_VERSION", "ProtocolError"],
        "server": ["ServerThread", "TeleServer", "certificate_sha256", "server_tls_context"],
        "slave": ["DutyController", "PIConfig", "PIDutyController", "SlaveHand"],
        "viewer": ["HandViewer", "ViewerSession"],
    },
)
