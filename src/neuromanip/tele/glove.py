"""The master device (seed 002, section 1: "the glove type master device"): joint angles
from a sensor glove, streamed as JSON lines over TCP or replayed from a CSV file.

CSV recording (``read_glove_csv`` / ``write_glove_csv``)
    UTF-8, comma separated, lines starting with ``#`` ignored. The header's first column
    is ``t_s`` (seconds from the start, non-decreasing); every other column is a joint of
    ``sma_hand.JOINT_NAMES`` with its unit, ``<joint>_deg`` or ``<joint>_rad`` (e.g.
    ``index.mcp_deg``). Any subset of joints may appear, each once; joints not named keep
    the slave's current reference. Every cell is a finite number. Example::

        t_s,index.mcp_deg,index.dip_deg
        0.00,0,0
        0.02,1.5,0.8

JSON-lines stream (``parse_glove_line``, ``glove_stream``)
    The glove (or its driver) listens on TCP and writes one JSON object per line
    (``\\n``-terminated, UTF-8, at most ``MAX_LINE_BYTES``):
    ``{"t_s": float?, "angles_deg": {joint: float}}`` or the same with ``angles_rad``.
    ``t_s`` is optional (the arrival time is used). A malformed line raises
    ``GloveFormatError`` naming the problem; ``glove_stream(skip_bad=True)`` skips it.
    ``serve_glove_lines`` is such a glove for tests and demonstrations: it plays a
    recording to whoever connects.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import dataclasses
import io
import json
import math
import os
from collections.abc import AsyncIterator, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES

FloatArray = NDArray[np.float64]
MAX_LINE_BYTES = 16 * 1024
UNITS: dict[str, float] = {"deg": math.pi / 180.0, "rad": 1.0}


class GloveFormatError(UserError):
    """A glove CSV file or JSON line that does not follow the documented format."""


@dataclasses.dataclass(frozen=True)
class GloveSample:
    """One glove reading: time (s) and angles (rad) by joint index."""

    t_s: float | None
    angles_rad: dict[int, float]


@dataclasses.dataclass(frozen=True)
class GloveRecording:
    """A recorded operator session: ``t_s`` (n,), the joints (indices into ``JOINT_NAMES``)
    and their angles (rad), (n, k)."""

    t_s: FloatArray
    joints: tuple[int, ...]
    angles_rad: FloatArray

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if self.t_s.ndim != 1 or n < 1 or self.angles_rad.shape != (n, len(self.joints)):
            raise GloveFormatError("a glove recording needs t_s (n,) and angles (n, joints)")
        if not (np.isfinite(self.t_s).all() and np.isfinite(self.angles_rad).all()):
            raise GloveFormatError("a glove recording holds finite numbers only")
        if (np.diff(self.t_s) < 0).any():
            raise GloveFormatError("t_s must not decrease")

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def sample(self, i: int) -> GloveSample:
        return GloveSample(
            float(self.t_s[i]),
            {j: float(v) for j, v in zip(self.joints, self.angles_rad[i], strict=True)},
        )

    def at(self, t_s: float) -> dict[int, float]:
        """The reference held at time ``t_s`` (the last sample at or before it)."""
        i = max(0, int(np.searchsorted(self.t_s, t_s, side="right")) - 1)
        return self.sample(i).angles_rad


def _joint_column(name: str) -> tuple[int, float]:
    joint, sep, unit = name.strip().rpartition("_")
    if not sep or unit not in UNITS or joint not in JOINT_NAMES:
        raise GloveFormatError(
            f"glove CSV column {name!r} is not <joint>_deg or <joint>_rad with a joint of "
            f"{', '.join(JOINT_NAMES)}"
        )
    return JOINT_NAMES.index(joint), UNITS[unit]


def parse_glove_csv(text: str, *, source: str = "glove CSV") -> GloveRecording:
    """Parse the CSV format described in the module notes."""
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise GloveFormatError(f"{source}: empty (a header t_s,<joint>_deg,... is needed)")
    header = [h.strip() for h in rows[0]]
    if header[0] != "t_s" or len(header) < 2:
        raise GloveFormatError(f"{source}: the header must start with t_s and name joints")
    columns = [_joint_column(h) for h in header[1:]]
    joints = tuple(j for j, _ in columns)
    if len(set(joints)) != len(joints):
        raise GloveFormatError(f"{source}: a joint appears twice in the header")
    scale = np.array([s for _, s in columns])
    data = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise GloveFormatError(f"{source}: row {line} has {len(row)} cells, not {len(header)}")
        try:
            values = [float(cell) for cell in row]
        except ValueError:
            raise GloveFormatError(
                f"{source}: row {line} holds a cell that is not a number"
            ) from None
        if not all(math.isfinite(v) for v in values):
            raise GloveFormatError(f"{source}: row {line} holds a non-finite number")
        data.append(values)
    if not data:
        raise GloveFormatError(f"{source}: no samples after the header")
    arr = np.array(data, dtype=np.float64)
    try:
        return GloveRecording(arr[:, 0].copy(), joints, arr[:, 1:] * scale)
    except GloveFormatError as exc:
        raise GloveFormatError(f"{source}: {exc}") from None


def read_glove_csv(path: str | os.PathLike[str]) -> GloveRecording:
    """Read a glove recording; ``GloveFormatError`` (a ``UserError``) names the problem."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise UserError(f"--scenario: cannot read {str(file)!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise GloveFormatError(f"{file}: not UTF-8 text") from None
    return parse_glove_csv(text, source=str(file))


def write_glove_csv(
    path: str | os.PathLike[str], recording: GloveRecording, *, unit: str = "deg"
) -> None:
    """Write a recording in the CSV format (atomically)."""
    from neuromanip.runs import atomic_write_bytes  # (imports torch: only when writing)

    if unit not in UNITS:
        raise UserError(f"unit={unit!r}: choose deg or rad")
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["t_s", *(f"{JOINT_NAMES[j]}_{unit}" for j in recording.joints)])
    values = recording.angles_rad / UNITS[unit]
    for t, row in zip(recording.t_s, values, strict=True):
        writer.writerow([f"{t:.6f}", *(f"{v:.6f}" for v in row)])
    atomic_write_bytes(path, out.getvalue().encode())


def demo_recording(duration_s: float = 8.0, rate_hz: float = 50.0) -> GloveRecording:
    """A scripted operator session: the four fingers close and open in a slow wave (knuckle
    20–70 deg, distal knuckle 10–60 deg, 0.2 Hz, each finger a quarter period later),
    sampled at ``rate_hz`` like a glove."""
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    fingers = ("index", "middle", "ring", "little")
    joints, cols = [], []
    for k, finger in enumerate(fingers):
        phase = 2 * math.pi * (0.2 * t - 0.25 * k / len(fingers))
        wave = 0.5 - 0.5 * np.cos(phase)
        joints += [JOINT_NAMES.index(f"{finger}.mcp"), JOINT_NAMES.index(f"{finger}.dip")]
        cols += [np.radians(20.0 + 50.0 * wave), np.radians(10.0 + 50.0 * wave)]
    return GloveRecording(t, tuple(joints), np.stack(cols, axis=1))


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed")


def parse_glove_line(line: bytes | str) -> GloveSample:
    """One JSON line of the glove stream → a ``GloveSample``."""
    if isinstance(line, bytes):
        if len(line) > MAX_LINE_BYTES:
            raise GloveFormatError(f"glove line longer than {MAX_LINE_BYTES} bytes")
        try:
            line = line.decode("utf-8")
        except UnicodeDecodeError:
            raise GloveFormatError("glove line is not UTF-8") from None
    try:
        obj = json.loads(line, parse_constant=_reject_constant)
    except (ValueError, RecursionError):
        raise GloveFormatError("glove line is not JSON") from None
    if not isinstance(obj, dict):
        raise GloveFormatError("a glove line must be a JSON object")
    t = obj.get("t_s")
    if t is not None and (type(t) not in (int, float) or not math.isfinite(t)):
        raise GloveFormatError("t_s must be a finite number")
    units = [u for u in UNITS if f"angles_{u}" in obj]
    if len(units) != 1:
        raise GloveFormatError("a glove line needs exactly one of angles_deg, angles_rad")
    raw = obj[f"angles_{units[0]}"]
    if not isinstance(raw, dict):
        raise GloveFormatError(f"angles_{units[0]} must be an object {{joint: angle}}")
    angles = {}
    for name, value in raw.items():
        if name not in JOINT_NAMES:
            raise GloveFormatError(f"unknown joint {name[:32]!r}")
        if type(value) not in (int, float) or not math.isfinite(value):
            raise GloveFormatError(f"angle of {name} must be a finite number")
        angles[JOINT_NAMES.index(name)] = float(value) * UNITS[units[0]]
    return GloveSample(None if t is None else float(t), angles)


def glove_line(sample: GloveSample) -> bytes:
    """The JSON line (with newline) of a sample, angles in degrees."""
    obj: dict[str, object] = {
        "angles_deg": {
            JOINT_NAMES[j]: round(math.degrees(v), 6) for j, v in sample.angles_rad.items()
        }
    }
    if sample.t_s is not None:
        obj["t_s"] = round(sample.t_s, 6)
    return (json.dumps(obj, separators=(",", ":")) + "\n").encode()


async def glove_stream(
    host: str, port: int, *, skip_bad: bool = False
) -> AsyncIterator[GloveSample]:
    """Samples from a glove that streams JSON lines on ``host:port``, until it closes."""
    reader, writer = await asyncio.open_connection(host, port, limit=MAX_LINE_BYTES + 2)
    try:
        while True:
            try:
                line = await reader.readline()
            except ValueError:  # a line over the limit
                raise GloveFormatError(f"glove line longer than {MAX_LINE_BYTES} bytes") from None
            if not line:
                return
            if not line.strip():
                continue
            try:
                yield parse_glove_line(line.rstrip(b"\r\n"))
            except GloveFormatError:
                if not skip_bad:
                    raise
    finally:
        writer.close()
        with contextlib.suppress(Exception):
            await writer.wait_closed()


async def serve_glove_lines(
    recording: GloveRecording, host: str = "127.0.0.1", port: int = 0, *, speed: float = 1.0
) -> asyncio.Server:
    """A simulated glove: every connection gets ``recording`` as JSON lines in real time
    (``speed`` × faster), then the connection closes. Returns the started server."""

    async def play(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        loop = asyncio.get_running_loop()
        start = loop.time()
        try:
            for i in range(recording.t_s.shape[0]):
                due = start + (recording.t_s[i] - recording.t_s[0]) / speed
                await asyncio.sleep(max(0.0, due - loop.time()))
                writer.write(glove_line(recording.sample(i)))
                await writer.drain()
        except (ConnectionError, OSError):
            pass
        finally:
            writer.close()

    return await asyncio.start_server(play, host, port)


def angles_by_name(angles_rad: Mapping[int, float]) -> dict[str, float]:
    """Index-keyed angles → name-keyed (for ``reference`` messages)."""
    return {JOINT_NAMES[j]: float(v) for j, v in angles_rad.items()}
