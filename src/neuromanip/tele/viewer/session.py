"""The viewer's connection to a slave server: ``ViewerSession`` feeds a ``HandViewer``
the server's states and pictures and sends its slider (and glove) references, from a
background thread with its own event loop, reconnecting when the connection drops."""

from __future__ import annotations

import asyncio
import base64
import contextlib
import io
import logging
import math
import threading
import time
from typing import Any

import numpy as np

from neuromanip.tele import protocol as P
from neuromanip.tele.client import TeleClient
from neuromanip.tele.config import ClientTLSConfig
from neuromanip.tele.viewer.scene import HandViewer

log = logging.getLogger(__name__)


class ViewerSession:
    """Connects a ``HandViewer`` to a slave server: states and pictures in, slider (and
    glove) references out. Runs in a daemon thread; reconnects every ``retry_s``."""

    def __init__(
        self,
        viewer: HandViewer,
        host: str,
        port: int,
        *,
        token: str | None = None,
        glove: str | None = None,
        retry_s: float = 1.0,
        tls: ClientTLSConfig | None = None,
    ) -> None:
        self.viewer, self.host, self.port, self.token = viewer, host, port, token
        self.tls = tls
        self.glove, self.retry_s = glove, retry_s
        self.loop = asyncio.new_event_loop()
        self.connected = threading.Event()
        self.states = 0
        self.client: TeleClient | None = None
        self.rtt_ms = math.nan
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="tele-viewer", daemon=True)
        viewer.on_reference = self.send_reference

    def start(self) -> ViewerSession:
        self._thread.start()
        return self

    def send_reference(self, angles_rad: dict[str, float]) -> None:
        """Send a reference (rad by joint name) from any thread; dropped when offline."""

        async def send() -> None:
            if self.client is not None:
                with contextlib.suppress(Exception):
                    await self.client.send_reference(angles_rad)

        if not self._stop:
            asyncio.run_coroutine_threadsafe(send(), self.loop)

    def _run(self) -> None:
        asyncio.set_event_loop(self.loop)
        with contextlib.suppress(BaseException):
            self.loop.run_until_complete(self._main())
        self.loop.close()

    async def _main(self) -> None:
        while not self._stop:
            self.viewer.set_status(f"connecting to {self.host}:{self.port} …")
            try:
                self.client = await TeleClient.connect(
                    self.host, self.port, token=self.token, subscribe=("state", "image"),
                    tls=self.tls,
                    name="viewer", max_hz=100.0,
                )  # fmt: skip
            except (OSError, TimeoutError, P.ProtocolError) as exc:
                self.viewer.set_status(f"**not connected** to {self.host}:{self.port}: {exc}")
                await asyncio.sleep(self.retry_s)
                continue
            self.connected.set()
            tasks = [asyncio.create_task(self._receive()), asyncio.create_task(self._pinger())]
            if self.glove:
                tasks.append(asyncio.create_task(self._glove()))
            done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_EXCEPTION)
            for task in pending:
                task.cancel()
            reason = next((t.exception() for t in done if t.exception()), None)
            client, self.client = self.client, None
            self.connected.clear()
            await client.close()
            self.viewer.set_status(f"**disconnected** from {self.host}:{self.port}: {reason}")
            await asyncio.sleep(self.retry_s)

    async def _receive(self) -> None:
        assert self.client is not None
        count, since = 0, time.monotonic()
        rate = 0.0
        while True:
            msg = await self.client.recv()
            kind = msg["type"]
            if kind == "state":
                self.states += 1
                count += 1
                self.viewer.set_state(msg)
                now = time.monotonic()
                if now - since >= 1.0:
                    rate, count, since = count / (now - since), 0, now
                    self.viewer.set_status(
                        f"**connected** to `{self.host}:{self.port}` · {rate:.0f} states/s · "
                        f"drawn {self.viewer.draw_hz:.0f} Hz · ping {self.rtt_ms:.1f} ms · "
                        f"{msg.get('clients', '?')} clients · controller "
                        f"`{self.client.welcome.get('controller', '?')}` · feedback "
                        f"`{self.client.welcome.get('feedback', msg.get('feedback', '?'))}` "
                        f"({msg.get('feedback_frames', 0)} frames, "
                        f"{msg.get('feedback_missing', 0)} readings held) · lag "
                        f"{1e3 * float(msg.get('realtime_lag_s', 0.0)):.0f} ms"
                    )
            elif kind == "image":
                self._show_image(msg)
            elif kind == "pong" and isinstance(msg.get("t"), float):
                self.rtt_ms = (time.perf_counter() - msg["t"]) * 1e3
            elif kind == "error":
                log.warning("server: %s %s", msg.get("code"), msg.get("message"))

    def _show_image(self, msg: dict[str, Any]) -> None:
        from PIL import Image

        try:
            data = base64.b64decode(str(msg["data_b64"]), validate=True)
            with Image.open(io.BytesIO(data)) as img:
                rgb = np.asarray(img.convert("RGB"))
        except Exception:  # a broken picture is skipped, never fatal
            return
        est = msg.get("estimated_rad")
        self.viewer.set_image(rgb, est if isinstance(est, dict) else None)

    async def _pinger(self) -> None:
        while self.client is not None:
            await self.client.ping()
            await asyncio.sleep(1.0)

    async def _glove(self) -> None:
        from neuromanip.tele.glove import angles_by_name, glove_stream, read_glove_csv

        spec = str(self.glove)
        if spec.startswith("tcp:"):
            from neuromanip.tele.client import parse_address

            host, port = parse_address(spec[4:])
            async for sample in glove_stream(host, port, skip_bad=True):
                if self.client is not None:
                    await self.client.send_reference(angles_by_name(sample.angles_rad))
            return
        recording = read_glove_csv(spec)
        loop = asyncio.get_running_loop()
        while True:  # replay the recording in a loop
            start = loop.time()
            for i in range(recording.t_s.shape[0]):
                due = start + recording.t_s[i] - recording.t_s[0]
                await asyncio.sleep(max(0.0, due - loop.time()))
                if self.client is not None:
                    await self.client.send_reference(angles_by_name(recording.sample(i).angles_rad))
            await asyncio.sleep(0.5)

    def stop(self) -> None:
        self._stop = True

        def cancel_all() -> None:
            for task in asyncio.all_tasks(self.loop):
                task.cancel()

        if self._thread.is_alive():
            self.loop.call_soon_threadsafe(cancel_all)
            self._thread.join(5.0)
