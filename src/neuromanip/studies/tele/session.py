"""One replayed operator session (seed 002, Fig. 2): an operator client sends each glove
sample as a ``reference`` over loopback TCP to a slave server (SMA hand simulation +
controller) in this process, which publishes the hand's state at ``publish_hz``; the
operator records what comes back.

Its numbers (``session_metrics``, the session's ``results.json``)
    tracking_rmse_deg   RMS of (reference − measured) over the wire-pulled joints the
                        recording drives, over every state received after the first
                        reference arrived (deg). It includes the SMA's thermal lag: the
                        wires need ~1 s to heat (seed Fig. 8–11).
    latency_ms_p50/p99  operator command → measured state back at the operator: from
                        sending a reference to receiving the first state whose ``ack_seq``
                        shows it was applied (ms; wall clock, loopback).
    update_hz           state messages received per second of session.

    Also: the controller's name and the feedback used (a camera without GL falls back to
    the truth and says so), the camera's ``feedback_frames`` / ``feedback_missing`` /
    ``feedback_missing_fraction`` (readings held over readings) / ``feedback_late`` (ticks
    without a ready picture), ``realtime_lag_ms_max`` and ``sim_to_wall_ratio`` (simulated
    over wall time between the first and last state; below 1 when the server dropped
    simulated time).

A session's folder::

    config.json  metrics.jsonl (one line per state received)  results.json
    figures/tracking.{png,svg}
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.run_folder import RunFolder
from neuromanip.runs import atomic_write_bytes
from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.studies.tele.config import TeleStudyConfig, session_kinds
from neuromanip.studies.tele.figures import plot_tracking
from neuromanip.tele.client import TeleClient
from neuromanip.tele.config import PWMAdapterConfig, ServerConfig, SlaveConfig
from neuromanip.tele.glove import GloveRecording, angles_by_name
from neuromanip.tele.server import TeleServer


@dataclasses.dataclass
class SessionLog:
    """What the operator saw: per state the receive time, ack and angles."""

    recv_s: list[float] = dataclasses.field(default_factory=list)
    t_s: list[float] = dataclasses.field(default_factory=list)
    ack: list[int] = dataclasses.field(default_factory=list)
    reference_rad: list[list[float]] = dataclasses.field(default_factory=list)
    measured_rad: list[list[float]] = dataclasses.field(default_factory=list)
    temperature_c: list[list[float]] = dataclasses.field(default_factory=list)
    lag_s: list[float] = dataclasses.field(default_factory=list)
    last_state: dict[str, Any] = dataclasses.field(default_factory=dict)
    latency_s: list[float] = dataclasses.field(default_factory=list)
    sent: int = 0
    duration_s: float = 0.0


async def replay_session(
    recording: GloveRecording,
    host: str,
    port: int,
    *,
    token: str | None = None,
    speed: float = 1.0,
    settle_s: float = 1.0,
) -> tuple[SessionLog, dict[str, Any]]:
    """Play ``recording`` to a server as an operator; returns the log and the welcome."""
    client = await TeleClient.connect(host, port, token=token, name="scenario")
    log = SessionLog()
    sent_at: dict[int, float] = {}
    loop = asyncio.get_running_loop()
    start = loop.time()
    t0 = time.perf_counter()

    async def operator() -> None:
        for i in range(recording.t_s.shape[0]):
            due = start + (recording.t_s[i] - recording.t_s[0]) / speed
            await asyncio.sleep(max(0.0, due - loop.time()))
            seq = await client.send_reference(angles_by_name(recording.sample(i).angles_rad))
            sent_at[seq] = time.perf_counter()
            log.sent += 1
        await asyncio.sleep(settle_s)

    async def listener() -> None:
        while True:
            msg = await client.recv()
            if msg["type"] != "state":
                continue
            now = time.perf_counter()
            ack = int(msg["ack_seq"])
            for seq in [s for s in sent_at if s <= ack]:
                log.latency_s.append(now - sent_at.pop(seq))
            log.recv_s.append(now - t0)
            log.t_s.append(float(msg["t_s"]))
            log.ack.append(ack)
            log.reference_rad.append(msg["reference_rad"])
            log.measured_rad.append(msg["measured_rad"])
            log.temperature_c.append(msg["temperature_c"])
            log.lag_s.append(float(msg.get("realtime_lag_s", 0.0)))
            log.last_state = msg

    listen = asyncio.create_task(listener())
    try:
        await operator()
    finally:
        listen.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await listen
        log.duration_s = time.perf_counter() - t0
        await client.close()
    return log, client.welcome


def session_metrics(
    log: SessionLog, welcome: dict[str, Any], recording: GloveRecording
) -> dict[str, Any]:
    """The headline numbers of a session (see the module notes)."""
    pulled = [JOINT_NAMES.index(n) for n in welcome["pulled_joints"]]
    driven = [j for j in pulled if j in recording.joints] or pulled
    ack = np.asarray(log.ack)
    use = ack >= 0
    ref = np.asarray(log.reference_rad)[use][:, driven]
    meas = np.asarray(log.measured_rad)[use][:, driven]
    err_deg = np.degrees(ref - meas)
    lat_ms = np.asarray(log.latency_s) * 1e3
    per_joint = (
        np.sqrt(np.mean(err_deg**2, axis=0)) if err_deg.size else np.full(len(driven), np.nan)
    )
    results: dict[str, Any] = {
        "tracking_rmse_deg": float(np.sqrt(np.mean(err_deg**2))) if err_deg.size else math.nan,
        "latency_ms_p50": float(np.percentile(lat_ms, 50)) if lat_ms.size else math.nan,
        "latency_ms_p99": float(np.percentile(lat_ms, 99)) if lat_ms.size else math.nan,
        "latency_ms_max": float(lat_ms.max()) if lat_ms.size else math.nan,
        "update_hz": len(log.recv_s) / log.duration_s if log.duration_s > 0 else 0.0,
        "references_sent": log.sent,
        "references_acknowledged": int(lat_ms.size),
        "states_received": len(log.recv_s),
        "session_s": log.duration_s,
        "controller": welcome.get("controller", ""),
        "feedback": welcome.get("feedback", "truth"),
        "realtime_lag_ms_max": 1e3 * max(log.lag_s) if log.lag_s else math.nan,
        # simulated over wall-clock time between the first and last state: < 1 means the
        # server could not keep up with real time and dropped simulated time
        "sim_to_wall_ratio": (
            (log.t_s[-1] - log.t_s[0]) / (log.recv_s[-1] - log.recv_s[0])
            if len(log.t_s) > 1 and log.recv_s[-1] > log.recv_s[0]
            else math.nan
        ),
    }
    last = log.last_state
    frames = int(last.get("feedback_frames", 0) or 0)
    missing = int(last.get("feedback_missing", 0) or 0)
    n_act = len(welcome.get("actuators", ())) or 1
    results["feedback_frames"] = frames
    results["feedback_missing"] = missing
    results["feedback_missing_fraction"] = missing / (frames * n_act) if frames else 0.0
    results["feedback_late"] = int(last.get("feedback_late", 0) or 0)
    for j, value in zip(driven, per_joint, strict=True):
        results[f"tracking_rmse_deg.{JOINT_NAMES[j]}"] = float(value)
    return results


def metrics_lines(log: SessionLog) -> bytes:
    """``metrics.jsonl``: one line per state received (time, ack, angles, temperatures)."""
    lines = []
    for i in range(len(log.recv_s)):
        record = {
            "recv_s": round(log.recv_s[i], 6),
            "t_s": log.t_s[i],
            "ack_seq": log.ack[i],
            "reference_rad": log.reference_rad[i],
            "measured_rad": log.measured_rad[i],
            "temperature_c": log.temperature_c[i],
        }
        lines.append(json.dumps(record, separators=(",", ":")))
    return ("\n".join(lines) + "\n").encode() if lines else b""


def run_session(
    name: str,
    recording: GloveRecording,
    scenario: str | Path,
    out: str | Path,
    config: TeleStudyConfig,
) -> dict[str, Any]:
    """Replay ``recording`` (read from ``scenario``) as session ``name``
    (``<controller>_<feedback>``) through a local server; write its folder ``out`` (a
    stale one is replaced: the study's phase records which sessions finished) and
    return its results (NaN as None)."""
    controller, feedback = session_kinds(name)
    server_cfg = ServerConfig(port=0, publish_hz=config.publish_hz)
    slave_cfg = SlaveConfig(
        control_hz=config.control_hz,
        ambient_c=config.ambient_c,
        controller=controller,
        controller_state=config.controller_state,
        feedback=feedback,
        adapter=PWMAdapterConfig(min_interval_s=config.min_move_interval_s),
    )
    described = {
        "session": name,
        "study": config,
        "server": server_cfg,
        "slave": slave_cfg,
        "scenario": str(scenario),
        "scenario_joints": [JOINT_NAMES[j] for j in recording.joints],
        "scenario_duration_s": recording.duration_s,
    }
    folder = RunFolder(out, described, force=True, what="tele session")

    async def main() -> tuple[SessionLog, dict[str, Any]]:
        server = TeleServer(server_cfg, slave_config=slave_cfg)
        await server.start()
        try:
            return await replay_session(
                recording, *server.address, speed=config.speed, settle_s=config.settle_s
            )
        finally:
            await server.close()

    log, welcome = asyncio.run(main())
    results = session_metrics(log, welcome, recording)
    atomic_write_bytes(folder.file("metrics.jsonl"), metrics_lines(log))
    if log.t_s:
        plot_tracking(
            log.t_s,
            log.reference_rad,
            log.measured_rad,
            controller=welcome.get("controller", ""),
            feedback=welcome.get("feedback", "truth"),
            stem=folder.figures / "tracking",
        )
    return folder.write_results(results)
