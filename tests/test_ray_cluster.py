"""A real two-node Ray cluster runs the smoke reproduction and survives losing a node.

The fixture starts a head and a worker as separate Ray nodes on this machine (``ray
start --head`` and ``ray start --address``, one CPU each, free ports, their own short
temp dirs, each in a session of its own). The test runs ``reproduce --scale smoke``
with the local executor, then through the cluster, SIGKILLs every process of the worker
node while it runs a piece, and checks that the Ray run still succeeds (Ray retries the
lost pieces on the head) with the local run's numbers (``smoke_compare``; timings and
the real-time tele loop aside). Slow: about 2.5 minutes on 2 idle cores. Only processes the
test started are ended (by their session ids), never with ``ray stop``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from smoke_compare import differences, results_of

pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
ENV = {**os.environ, "MUJOCO_GL": "egl", "RAY_USAGE_STATS_ENABLED": "0"}
KILL_AFTER_S = 15.0  # every part has started; the worker dies at its next running piece
RUN_TIMEOUT_S = 900.0
# Each node's ports, chosen free at run time (Ray's fixed defaults could be taken).
NAMES = "node-manager object-manager metrics-export dashboard-agent-listen dashboard-agent-grpc"
NODE_PORTS = tuple(f"--{name}-port" for name in [*NAMES.split(), "runtime-env-agent"])
# Ray's own processes on a node; any other ``ray::NAME`` process is running a task.
NOT_TASKS = {"ray::IDLE", "ray::DashboardAgent", "ray::RuntimeEnvAgent"}


def free_ports(n: int) -> list[int]:
    """``n`` distinct ports free right now (held open together while choosing)."""
    sockets = [socket.create_server(("127.0.0.1", 0)) for _ in range(n)]
    ports = [s.getsockname()[1] for s in sockets]
    for s in sockets:
        s.close()
    return ports


def session_pids(sid: int) -> dict[int, str]:
    """Every live process of session ``sid``: pid -> command line."""
    out = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
        except (OSError, IndexError):
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out[int(entry.name)] = cmdline
    return out


def signal_session(sid: int, sig: signal.Signals) -> None:
    """Send ``sig`` to every process of session ``sid`` (one the test started)."""
    for pid in session_pids(sid):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, sig)


def gone(sid: int, timeout_s: float) -> bool:
    """Whether session ``sid`` has no live process within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while session_pids(sid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.2)
    return True


def end(proc: subprocess.Popen[bytes], grace_s: float = 10.0) -> None:
    """SIGTERM the session ``proc`` leads, SIGKILL what is left after ``grace_s``."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    if not gone(proc.pid, grace_s):
        signal_session(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


def tail(path: Path, n: int = 3000) -> str:
    return path.read_text(errors="replace")[-n:] if path.exists() else ""


@dataclass
class Cluster:
    address: str
    worker: subprocess.Popen[bytes]


def start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    """``args`` in a session of its own (its id is the pid), output to ``log``."""
    with log.open("wb") as sink:
        return subprocess.Popen(
            args, stdout=sink, stderr=subprocess.STDOUT, env=ENV, start_new_session=True
        )


def alive_nodes(address: str) -> int:
    code = (
        "import ray, sys; ray.init(address=sys.argv[1], log_to_driver=False, "
        "logging_level='ERROR'); print(sum(n['Alive'] for n in ray.nodes()))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, address], capture_output=True, text=True, env=ENV
    )
    return int(done.stdout.strip() or 0) if done.returncode == 0 else 0


def wait_for_nodes(address: str, n: int, logs: list[Path], timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while alive_nodes(address) < n:
        if time.monotonic() > deadline:
            told = "\n".join(f"--- {p.name}\n{tail(p)}" for p in logs)
            pytest.fail(f"Ray at {address}: not {n} alive nodes after {timeout_s:.0f} s\n{told}")
        time.sleep(2)


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    """A head and a worker node, one CPU each, ended by the sessions the test started."""
    if importlib.util.find_spec("ray") is None or not (BIN / "ray").exists():
        pytest.skip("ray is not installed (pip install 'neuromanip[ray]')")
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to find the processes of each Ray node")
    temp = Path(tempfile.mkdtemp(prefix="rt", dir="/tmp"))  # Ray needs short socket paths
    gcs, dashboard, *ports = free_ports(2 + 2 * len(NODE_PORTS))
    flags = [a for pair in zip(NODE_PORTS * 2, map(str, ports), strict=True) for a in pair]
    common = [str(BIN / "ray"), "start", "--block", "--num-cpus", "1", "--disable-usage-stats"]
    common += ["--object-store-memory", "300000000"]
    address, logs = f"127.0.0.1:{gcs}", [tmp_path / "head.log", tmp_path / "worker.log"]
    head = [*common, "--head", "--port", str(gcs), "--temp-dir", str(temp / "h")]
    head += ["--include-dashboard", "false", "--dashboard-port", str(dashboard)]
    worker = [*common, "--address", address, "--temp-dir", str(temp / "w")]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        procs.append(start([*head, *flags[: len(flags) // 2]], logs[0]))
        wait_for_nodes(address, 1, logs[:1])
        procs.append(start([*worker, *flags[len(flags) // 2 :]], logs[1]))
        wait_for_nodes(address, 2, logs)
        yield Cluster(address, procs[1])
    finally:
        for proc in reversed(procs):
            end(proc)
        shutil.rmtree(temp, ignore_errors=True)


def reproduce(out: Path, *extra: str) -> list[str]:
    return [str(BIN / "neuromanip"), "reproduce", "--scale", "smoke", "--out", str(out), *extra]


def test_smoke_on_ray_survives_losing_the_worker(cluster: Cluster, tmp_path: Path) -> None:
    local, remote, log = tmp_path / "local", tmp_path / "ray", tmp_path / "ray-run.log"
    local_run = start(reproduce(local, "--workers", "1"), tmp_path / "local-run.log")
    try:
        assert local_run.wait(timeout=RUN_TIMEOUT_S) == 0, tail(tmp_path / "local-run.log")
    finally:
        end(local_run)

    run = start(reproduce(remote, "--executor", "ray", "--address", cluster.address), log)
    try:
        began, task = time.monotonic(), ""
        while run.poll() is None and time.monotonic() - began < RUN_TIMEOUT_S:
            tasks = [c for c in session_pids(cluster.worker.pid).values() if c.startswith("ray::")]
            task = next((c for c in tasks if c not in NOT_TASKS), "")
            if task and time.monotonic() - began >= KILL_AFTER_S:
                break
            time.sleep(0.2)
        assert run.poll() is None, f"the Ray run ended before the worker died\n{tail(log)}"
        assert task, "no piece ever ran on the worker node"
        assert cluster.worker.poll() is None, "the worker node died by itself"
        signal_session(cluster.worker.pid, signal.SIGKILL)  # the whole node, mid-piece
        killed_at = time.monotonic() - began
        assert gone(cluster.worker.pid, 30), "worker node processes outlived SIGKILL"
        rc = run.wait(timeout=RUN_TIMEOUT_S)
    finally:
        end(run)
    assert rc == 0, f"the Ray run failed after losing the worker at {killed_at:.0f} s\n{tail(log)}"
    assert "will be retried" in log.read_text(), f"no piece was retried\n{tail(log)}"
    diffs = differences(results_of(local), results_of(remote))
    assert not diffs, "\n".join(diffs[:40])
