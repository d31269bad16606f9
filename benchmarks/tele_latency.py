"""Round-trip latency and state throughput of the telemanipulation server on loopback.

The server runs in its own process (``neuromanip tele serve``, camera
off); ``--clients`` operators (default 10) connect from this process. Each sends a
reference at ``--send-hz`` (default 50 Hz, a glove's rate) and a ping every 100 ms, and
reads every state message. Measured per client:

* command → state latency: from sending a reference to receiving the first state whose
  ``ack_seq`` shows it applied (the study's ``latency_ms``; bounded below by the publish
  period, since states go out at a fixed rate);
* ping round trip: ``ping`` → ``pong`` (the protocol's own round trip, no waiting for a
  tick);
* state messages received per second.

Targets (issue 9): p99 round trip ≤ 20 ms with 10 clients; ≥ 100 state messages/s per
client. Each configuration is CONTROLLER:FEEDBACK:PUBLISH_HZ; by default, one after the
other on the same machine: the server's default (the seed's PWM controller on true
angles, 200 Hz), the PI baseline controller (the controller's cost side by side), and the
PWM controller on camera angles (rendering and marker reading in the loop at 50 Hz).
Every client's references change at every send, so the PWM controller starts a move as
often as its ``min_interval_s`` allows: the worst case for its cost.

    python benchmarks/tele_latency.py [--clients 10] [--seconds 8] [--out FILE.json]
        [--configs pwm:truth:200 pi:truth:200 pwm:camera:200]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from neuromanip.tele.client import TeleClient

SERVE = """
import sys
from neuromanip.cli import main
main(["tele", "serve", "--port", "0", "--camera-hz", "0", "--publish-hz", sys.argv[1],
     "--duration-s", sys.argv[2], "--controller", sys.argv[3], "--feedback", sys.argv[4]])
"""


def start_server(
    publish_hz: float, seconds: float, controller: str, feedback: str
) -> tuple[subprocess.Popen[str], str, int, str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVE, str(publish_hz), str(seconds + 30), controller, feedback],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()
    found = re.search(r"tele server on ([\d.]+):(\d+)", line)
    if not found:
        proc.kill()
        raise SystemExit(f"server did not start: {line!r}")
    return proc, found.group(1), int(found.group(2)), line.strip()


async def operator(host: str, port: int, k: int, seconds: float, send_hz: float) -> dict[str, Any]:
    client = await TeleClient.connect(host, port, name=f"bench-{k}")
    sent: dict[int, float] = {}
    latency, rtt, state_times, lag = [], [], [], []
    stop_at = time.perf_counter() + seconds
    rng = np.random.default_rng(k)

    async def sender() -> None:
        period = 1.0 / send_hz
        next_t = time.perf_counter() + rng.uniform(0, period)  # clients out of phase
        n = 0
        while time.perf_counter() < stop_at:
            await asyncio.sleep(max(0.0, next_t - time.perf_counter()))
            next_t += period
            seq = await client.send_reference({"index.mcp": float(rng.uniform(0.0, 1.5))})
            sent[seq] = time.perf_counter()
            n += 1
            if n % max(1, round(send_hz / 10)) == 0:
                await client.ping()

    async def receiver() -> None:
        while time.perf_counter() < stop_at + 0.1:
            msg = await client.recv()
            now = time.perf_counter()
            if msg["type"] == "state":
                state_times.append(now)
                lag.append(float(msg.get("realtime_lag_s", 0.0)))
                ack = msg["ack_seq"]
                for seq in [s for s in sent if s <= ack]:
                    latency.append(now - sent.pop(seq))
            elif msg["type"] == "pong" and isinstance(msg.get("t"), float):
                rtt.append(now - msg["t"])

    recv_task = asyncio.create_task(receiver())
    await sender()
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(recv_task, 2.0)
    await client.close()
    span = state_times[-1] - state_times[0] if len(state_times) > 1 else float("nan")
    return {
        "latency_s": latency,
        "rtt_s": rtt,
        "states_per_s": (len(state_times) - 1) / span,
        "lag_s": lag,
        "controller": client.welcome.get("controller", "?"),
        "feedback": client.welcome.get("feedback", "?"),
    }


def sleep_overshoot_ms(seconds: float = 2.0) -> dict[str, float]:
    """How late ``time.sleep(1 ms)`` wakes up here: the machine's own scheduling noise,
    a floor under every latency above (a shared 2-core box is far from idle)."""
    late = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        t = time.perf_counter()
        time.sleep(0.001)
        late.append((time.perf_counter() - t - 0.001) * 1e3)
    return {
        "sleep_overshoot_ms_p50": float(np.percentile(late, 50)),
        "sleep_overshoot_ms_p99": float(np.percentile(late, 99)),
        "sleep_overshoot_ms_max": float(np.max(late)),
    }


def run(config: str, clients: int, seconds: float, send_hz: float) -> dict[str, Any]:
    controller, feedback, hz = config.split(":")
    publish_hz = float(hz)
    load_before = os.getloadavg()[0]
    proc, host, port, banner = start_server(publish_hz, seconds, controller, feedback)
    try:

        async def main() -> list[dict[str, Any]]:
            return await asyncio.gather(
                *(operator(host, port, k, seconds, send_hz) for k in range(clients))
            )

        per_client = asyncio.run(main())
    finally:
        proc.terminate()
        proc.wait(10)
    lat = np.concatenate([c["latency_s"] for c in per_client]) * 1e3
    rtt = np.concatenate([c["rtt_s"] for c in per_client]) * 1e3
    rates = np.array([c["states_per_s"] for c in per_client])
    lag = np.concatenate([c["lag_s"] for c in per_client]) * 1e3
    return {
        "config": config,
        "controller": per_client[0]["controller"],
        "feedback": per_client[0]["feedback"],
        "server": banner,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg()[0],
        "realtime_lag_ms_max": float(lag.max()),
        "publish_hz": publish_hz,
        "clients": clients,
        "seconds": seconds,
        "send_hz": send_hz,
        "command_to_state_ms_p50": float(np.percentile(lat, 50)),
        "command_to_state_ms_p99": float(np.percentile(lat, 99)),
        "command_to_state_ms_max": float(lat.max()),
        "ping_rtt_ms_p50": float(np.percentile(rtt, 50)),
        "ping_rtt_ms_p99": float(np.percentile(rtt, 99)),
        "states_per_s_per_client_min": float(rates.min()),
        "states_per_s_per_client_mean": float(rates.mean()),
        "references": int(lat.size),
        "pings": int(rtt.size),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--clients", type=int, default=10, help="operators (default 10)")
    p.add_argument("--seconds", type=float, default=8.0, help="measured time per run (s)")
    p.add_argument("--send-hz", type=float, default=50.0, help="references per second per client")
    p.add_argument(
        "--configs",
        nargs="+",
        default=["pwm:truth:200", "pi:truth:200", "pwm:camera:200"],
        help="CONTROLLER:FEEDBACK:PUBLISH_HZ of each run",
    )
    p.add_argument("--out", type=Path, default=None, help="also write the numbers as JSON")
    args = p.parse_args()
    baseline = sleep_overshoot_ms()
    rows = [run(c, args.clients, args.seconds, args.send_hz) for c in args.configs]
    print(
        f"machine noise: sleep(1 ms) wakes late by p50 {baseline['sleep_overshoot_ms_p50']:.2f}"
        f" ms, p99 {baseline['sleep_overshoot_ms_p99']:.2f} ms, max "
        f"{baseline['sleep_overshoot_ms_max']:.2f} ms; load average {os.getloadavg()[0]:.2f}"
    )
    print(
        f"{'config':>16} {'load':>5} {'clients':>7} {'cmd->state p50':>15} {'p99':>7} "
        f"{'max':>7} {'ping p50':>9} {'p99':>7} {'states/s/client min':>20} {'lag max':>8}"
    )
    for r in rows:
        print(
            f"{r['config']:>16} {r['load_average_after']:>5.1f} {r['clients']:>7d} "
            f"{r['command_to_state_ms_p50']:>12.2f} ms "
            f"{r['command_to_state_ms_p99']:>7.2f} {r['command_to_state_ms_max']:>7.2f} "
            f"{r['ping_rtt_ms_p50']:>6.2f} ms {r['ping_rtt_ms_p99']:>7.2f} "
            f"{r['states_per_s_per_client_min']:>20.1f} {r['realtime_lag_ms_max']:>5.0f} ms"
        )
    print("limits: cmd->state and ping p99 <= 20 ms; >= 100 states/s per client")
    for r in rows:
        ok_latency = r["command_to_state_ms_p99"] <= 20.0 and r["ping_rtt_ms_p99"] <= 20.0
        ok_rate = r["states_per_s_per_client_min"] >= 100.0
        print(f"{r['config']}: p99 <= 20 ms {'met' if ok_latency else 'MISSED'}; "
              f">= 100 states/s per client {'met' if ok_rate else 'MISSED'}")  # fmt: skip
    if args.out is not None:
        args.out.write_text(
            json.dumps(
                {
                    "runs": rows,
                    "baseline": baseline,
                    "machine_cpus": os.cpu_count(),
                    "limits": {"p99_ms": 20.0, "states_per_s_per_client": 100.0},
                },
                indent=2,
            )
            + "\n"
        )


if __name__ == "__main__":
    main()
