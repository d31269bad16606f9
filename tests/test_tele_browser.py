"""The browser viewer: the DH skeleton it draws, and a real headless Chromium that loads
it, sees the 3D canvas drawn, moves a slider and thereby the server's reference and the
drawn hand.

The browser test needs the ``playwright`` Python package (its driver only: no browser is
downloaded) and Debian's ``chromium`` at /usr/bin/chromium (or ``$CHROMIUM``); it is
skipped with the reason otherwise.
"""

import importlib.util
import io
import math
import os
import shutil
import time
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from neuromanip.sim.sma.dh import DHHand
from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.tele.viewer import HandSkeleton, wxyz_from_matrix

CHROMIUM = os.environ.get("CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    # loopback only: anything else goes to a dead proxy
    "--proxy-server=http://127.0.0.1:9",
    "--proxy-bypass-list=127.0.0.1",
]


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@settings(max_examples=100, deadline=None)
@given(
    q=arrays(np.float64, (4,), elements=st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 0.1)
)
def test_quaternion_of_a_rotation_round_trips(q: np.ndarray) -> None:
    q = q / np.linalg.norm(q)
    back = wxyz_from_matrix(_quat_to_matrix(q))
    assert min(np.abs(back - q).max(), np.abs(back + q).max()) < 1e-9  # q and -q: one rotation
    assert back[0] >= 0.0


def test_skeleton_follows_the_dh_chain() -> None:
    skeleton = HandSkeleton()
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, 20)
    starts, wxyz, lengths, joints, frames = skeleton.pose(q)
    assert len(skeleton.segments) == starts.shape[0] == 26  # 5 per finger, 6 for the thumb
    # each segment ends where the DH chain says: start + length * (rotated +x)
    ends = starts + lengths[:, None] * np.array([_quat_to_matrix(w)[:, 0] for w in wxyz])
    for s, (digit, k, kind) in enumerate(skeleton.segments):
        target = frames[digit, k + 1, :3, 3] if kind == "a" else None
        if target is not None:
            np.testing.assert_allclose(ends[s], target, atol=1e-12)
    np.testing.assert_allclose(joints[1:].reshape(5, 4, 3), DHHand().joint_positions(q), atol=1e-12)


def _browser_missing() -> str | None:
    if importlib.util.find_spec("viser") is None:
        return "viser not installed (pip install 'neuromanip[viewer]')"
    if importlib.util.find_spec("playwright") is None:
        return "playwright (the Python package; no browser download) not installed"
    if not os.path.exists(CHROMIUM):
        return f"no Chromium at {CHROMIUM} (apt-get install chromium, or set $CHROMIUM)"
    return None


BROWSER_MISSING = _browser_missing()


def _wait_for(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _drawn_fraction(png: bytes) -> float:
    """Share of pixels that differ from the background (the corner pixel's colour)."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    background = img[-1, -1]
    return float(np.mean(np.abs(img - background).sum(axis=-1) > 30))


@pytest.mark.skipif(BROWSER_MISSING is not None, reason=str(BROWSER_MISSING))
def test_browser_slider_moves_reference_and_drawn_hand() -> None:
    from PIL import Image
    from playwright.sync_api import sync_playwright

    from neuromanip.tele.server import ServerConfig, ServerThread
    from neuromanip.tele.viewer import HandViewer, ViewerSession

    joint = JOINT_NAMES.index("index.abd")
    with ServerThread(ServerConfig(port=0)) as server:
        viewer = HandViewer(port=0, plain_lighting=True)
        session = ViewerSession(viewer, *server.address).start()
        try:
            _wait_for(lambda: session.states > 5, 10, "states from the server")
            start_ref = float(server.call(lambda: server.server.slave.reference_rad[joint]))
            assert start_ref == pytest.approx(math.radians(-16.0))  # the camera scene's fan
            before_joints = viewer.hand.drawn_joints.copy()
            with sync_playwright() as pw:
                browser = pw.chromium.launch(
                    executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS
                )
                page = browser.new_page(viewport={"width": 800, "height": 600})
                page.goto(f"http://127.0.0.1:{viewer.port}/")
                label = page.locator("label", has_text="index.abd")
                label.wait_for(timeout=20_000)
                canvas = page.locator("canvas").first
                time.sleep(1.0)  # let the first frames render
                shot_before = canvas.screenshot()
                assert _drawn_fraction(shot_before) > 0.005, "the 3D canvas is blank"
                # move the slider with the keyboard, as a user would
                thumb = page.locator(f'[id="{label.get_attribute("for")}"] [role="slider"]')
                thumb.focus()
                thumb.press("End")  # to its maximum, +20 deg
                _wait_for(
                    lambda: (
                        abs(
                            float(server.call(lambda: server.server.slave.reference_rad[joint]))
                            - math.radians(20.0)
                        )
                        < 1e-9
                    ),
                    10,
                    "the server's reference to follow the slider",
                )
                _wait_for(
                    lambda: np.abs(viewer.hand.drawn_joints - before_joints).max() > 0.01,
                    10,
                    "the drawn hand to move",
                )
                time.sleep(1.0)
                draw_hz = viewer.draw_hz  # redraws per second while the browser watched
                shot_after = canvas.screenshot()
                browser.close()
            moved = np.abs(viewer.hand.drawn_joints - before_joints).max(axis=1)
            index = slice(1 + 4 * 1, 1 + 4 * 2)  # the index finger's four spheres
            assert moved[index].max() > 0.02  # the fingertip swung by 36 deg
            others = np.delete(moved, np.r_[index])
            assert others.max() < 1e-9  # nothing else moved
            a = np.asarray(Image.open(io.BytesIO(shot_before)).convert("RGB")).astype(int)
            b = np.asarray(Image.open(io.BytesIO(shot_after)).convert("RGB")).astype(int)
            assert np.mean(np.abs(a - b).sum(axis=-1) > 30) > 1e-4, "the picture did not change"
            assert draw_hz >= 30.0, draw_hz
        finally:
            session.stop()
            viewer.close()
