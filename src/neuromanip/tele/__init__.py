"""Telemanipulation (seed 002, sections 1 and 8): the wire protocol, the slave server
(SMA hand + the seed's PWM controller + camera feedback), clients, the glove input and the
browser viewer.

``tele.viewer`` (``HandViewer``, ``ViewerSession``) needs the ``viewer`` extra (viser); it
is imported on its own so that the server runs without it. See docs/telemanipulation.md.
"""

from neuromanip.tele.client import TeleClient as TeleClient
from neuromanip.tele.client import parse_address as parse_address
from neuromanip.tele.controller import PWMAdapterConfig as PWMAdapterConfig
from neuromanip.tele.controller import PWMDutyController as PWMDutyController
from neuromanip.tele.feedback import CameraFeedback as CameraFeedback
from neuromanip.tele.feedback import TruthFeedback as TruthFeedback
from neuromanip.tele.glove import GloveRecording as GloveRecording
from neuromanip.tele.glove import read_glove_csv as read_glove_csv
from neuromanip.tele.protocol import SCHEMA_VERSION as SCHEMA_VERSION
from neuromanip.tele.protocol import ProtocolError as ProtocolError
from neuromanip.tele.server import ServerConfig as ServerConfig
from neuromanip.tele.server import ServerThread as ServerThread
from neuromanip.tele.server import TeleServer as TeleServer
from neuromanip.tele.slave import DutyController as DutyController
from neuromanip.tele.slave import PIDutyController as PIDutyController
from neuromanip.tele.slave import SlaveConfig as SlaveConfig
from neuromanip.tele.slave import SlaveHand as SlaveHand
