"""Telemanipulation study (seed 002, sections 1 and 8): a scripted operator session.

``run_tele_study`` replays a glove recording (a CSV, ``tele.glove``) headless through the
whole chain of Fig. 2, in one process: an operator client sends each glove sample as a
``reference`` over loopback TCP to the slave server (SMA hand simulation + controller),
which publishes the hand's state at ``publish_hz``; the operator records what comes back.

Headline numbers (``results.json``)
    tracking_rmse_deg   RMS of (reference − measured) over the wire-pulled joints the
                        recording drives, over every state received after the first
                        reference arrived (deg). It includes the SMA's thermal lag: the
                        wires need ~1 s to heat (seed Fig. 8–11).
    latency_ms_p50/p99  operator command → measured state back at the operator: from
                        sending a reference to receiving the first state whose ``ack_seq``
                        shows it was applied (ms; wall clock, loopback).
    update_hz           state messages received per second of session.

    Also: the controller's name and the feedback used (``--controller``, ``--feedback``;
    a camera without GL falls back to the truth and says so), the camera's
    ``feedback_frames`` / ``feedback_missing`` / ``feedback_missing_fraction`` (readings
    held over readings) / ``feedback_late`` (ticks without a ready picture),
    ``realtime_lag_ms_max`` and ``sim_to_wall_ratio`` (simulated over wall time between
    the first and last state; below 1 when the server dropped simulated time).

``run_piece`` is the part piece for ``neuromanip reproduce`` (the demo session, once per
configuration of the scale, merged flat results).

Run folder::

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

from neuromanip.config import check_range, knob
from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.tele.client import TeleClient
from neuromanip.tele.controller import PWMAdapterConfig, check_controller_kind
from neuromanip.tele.feedback import check_feedback_kind
from neuromanip.tele.glove import GloveRecording, angles_by_name, read_glove_csv
from neuromanip.tele.server import ServerConfig, TeleServer
from neuromanip.tele.slave import SlaveConfig


@dataclasses.dataclass(frozen=True)
class TeleStudyConfig:
    """The replayed session's server and timing."""

    publish_hz: float = knob(200.0, "state messages per second (Hz)")
    control_hz: float = knob(50.0, "controller rate (Hz)")
    ambient_c: float = knob(20.0, "ambient temperature (deg C)")
    settle_s: float = knob(1.0, "time recorded after the last glove sample (s)")
    speed: float = knob(1.0, "replay speed (1 = real time; the hand always runs in real time)")
    controller: str = knob("pwm", "'pwm' (the seed's PWM controller) or 'pi' (baseline)")
    controller_state: str | None = knob(
        None, "SMA-study controller checkpoint for the PWM networks (none: the prior)"
    )
    feedback: str = knob("truth", "'truth' (simulator angles) or 'camera' (from the markers)")
    min_move_interval_s: float = knob(
        PWMAdapterConfig.min_interval_s, "shortest time between two PWM moves of a joint (s)"
    )

    def __post_init__(self) -> None:
        owner = "TeleStudyConfig"
        check_controller_kind(self.controller)
        check_feedback_kind(self.feedback)
        check_range(owner, "publish_hz", self.publish_hz, 1.0, 1000.0)
        check_range(owner, "settle_s", self.settle_s, 0.0, 600.0)
        check_range(owner, "speed", self.speed, 0.01, 100.0)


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


def _plot(log: SessionLog, welcome: dict[str, Any], out: Path) -> None:
    from neuromanip.figures import new_figure, save_figure

    fig, ax = new_figure(7.0, 4.0)
    t = np.asarray(log.t_s)
    ref, meas = np.degrees(np.asarray(log.reference_rad)), np.degrees(np.asarray(log.measured_rad))
    for name, colour in (("index.mcp", "C0"), ("index.dip", "C1"), ("ring.mcp", "C2")):
        j = JOINT_NAMES.index(name)
        ax.plot(t, ref[:, j], "--", color=colour, label=f"{name} reference")
        ax.plot(t, meas[:, j], "-", color=colour, label=f"{name} measured")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title(
        f"telemanipulated SMA hand ({welcome.get('controller', '')}, "
        f"feedback: {welcome.get('feedback', 'truth')})"
    )
    ax.legend(fontsize=7, ncol=3)
    save_figure(fig, out / "figures" / "tracking")


def _metrics_lines(log: SessionLog) -> bytes:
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


def run_tele_study(
    scenario: str | Path, out: str | Path, config: TeleStudyConfig | None = None
) -> dict[str, Any]:
    """Replay ``scenario`` (a glove CSV) through a local server; write the run folder."""
    from neuromanip.runs import atomic_write_bytes, atomic_write_json

    config = config or TeleStudyConfig()
    recording = read_glove_csv(scenario)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    server_cfg = ServerConfig(port=0, publish_hz=config.publish_hz)
    slave_cfg = SlaveConfig(
        control_hz=config.control_hz,
        ambient_c=config.ambient_c,
        controller=config.controller,
        controller_state=config.controller_state,
        feedback=config.feedback,
        adapter=PWMAdapterConfig(min_interval_s=config.min_move_interval_s),
    )
    atomic_write_json(
        out / "config.json",
        {
            "study": dataclasses.asdict(config),
            "server": dataclasses.asdict(server_cfg),
            "slave": slave_cfg,
            "scenario": str(scenario),
            "scenario_joints": [JOINT_NAMES[j] for j in recording.joints],
            "scenario_duration_s": recording.duration_s,
        },
    )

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
    atomic_write_bytes(out / "metrics.jsonl", _metrics_lines(log))
    if log.t_s:
        _plot(log, welcome, out)
    results = {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v)
        for k, v in results.items()
    }
    atomic_write_json(out / "results.json", results)
    return results


# ---------------------------------------------------------------------------- reproduce
#: The sessions of each scale: (name, controller, feedback) and the scenario's length (s).
_ALL_SESSIONS = (
    ("pwm_truth", "pwm", "truth"),
    ("pwm_camera", "pwm", "camera"),
    ("pi_truth", "pi", "truth"),
)
SCALE_SESSIONS: dict[str, tuple[tuple[tuple[str, str, str], ...], float]] = {
    "smoke": ((("pwm_truth", "pwm", "truth"),), 1.5),
    "quick": (_ALL_SESSIONS, 6.0),
    "paper": (_ALL_SESSIONS, 30.0),
}
#: The numbers of each session copied into the merged results (``<session>.<key>``).
SESSION_KEYS: tuple[str, ...] = (
    "tracking_rmse_deg",
    "latency_ms_p50",
    "latency_ms_p99",
    "update_hz",
    "feedback_missing_fraction",
    "sim_to_wall_ratio",
)


def run_piece(out_dir: str, scale: str = "quick") -> dict[str, Any]:
    """The tele study for ``neuromanip reproduce``: the demo operator session
    (``glove.demo_recording``) replayed in real time once per session of ``scale``
    (``SCALE_SESSIONS``: quick = 6 s with the PWM controller on true and on camera angles,
    and the PI baseline on true angles; ~25 s on 2 cores). Each session has its own run
    folder ``out_dir/<session>/`` (reused when its results exist); ``out_dir/results.json``
    holds ``<session>.<key>`` for ``SESSION_KEYS`` plus ``<session>.feedback`` (the
    feedback actually used: a camera without GL falls back to the truth)."""
    from neuromanip.runs import atomic_write_json
    from neuromanip.tele.glove import demo_recording, write_glove_csv

    if scale not in SCALE_SESSIONS:
        allowed = ", ".join(SCALE_SESSIONS)
        raise UserError(f"scale {scale!r} is not allowed; choose one of {allowed}")
    import torch

    torch.set_num_threads(1)  # the PWM networks are tiny (ARCHITECTURE.md, "One thread")
    sessions, duration_s = SCALE_SESSIONS[scale]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = out / "scenario.csv"
    recording = demo_recording(duration_s, 50.0)
    write_glove_csv(scenario, recording)  # deterministic: the same file every time
    merged: dict[str, Any] = {"scale": scale, "scenario_s": duration_s}
    for name, controller, feedback in sessions:
        done, used = out / name / "results.json", out / name / "config.json"
        same = used.exists() and json.loads(used.read_text()).get("scenario_duration_s") == (
            recording.duration_s
        )
        if done.exists() and same:
            results = json.loads(done.read_text())
        else:
            config = TeleStudyConfig(controller=controller, feedback=feedback)
            results = run_tele_study(scenario, out / name, config)
        for key in SESSION_KEYS:
            merged[f"{name}.{key}"] = results.get(key)
        merged[f"{name}.feedback"] = results.get("feedback")
        merged[f"{name}.controller"] = results.get("controller")
    atomic_write_json(out / "results.json", merged)
    return merged
