"""The viewer's panels and extra scenes without a browser: plots, temperature, camera
picture and connection status from a live server; the grasp hand of seed 000."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pytest

from neuromanip.sim.sma.hand import JOINT_NAMES
from neuromanip.tele.grasp_drawing import GraspHandShapes

pytest.importorskip("viser")


def _wait_for(check: Callable[[], bool], timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if check():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return math.acos(float(np.clip(np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v), -1, 1)))


def test_grasp_hand_shapes_follow_the_curl() -> None:
    shapes = GraspHandShapes()
    lo, hi = shapes.curl_limits_rad
    assert (lo, hi) == pytest.approx((0.0, math.pi / 2))
    straight, curled = shapes.pose(0.0), shapes.pose(math.radians(40.0))
    names = [shapes.model.geom(int(g)).name for g in shapes.capsules]
    assert len(names) == 9 and "object" in names
    np.testing.assert_allclose(curled.capsule_length_m, straight.capsule_length_m)
    for finger in ("finger1", "finger2", "finger3", "thumb"):
        prox, dist = names.index(f"{finger}_prox"), names.index(f"{finger}_dist")
        assert straight.capsule_length_m[prox] == pytest.approx(0.045)
        assert straight.capsule_length_m[dist] == pytest.approx(0.035)
        axis = {k: p.capsule_rotation[:, :, 0] for k, p in (("s", straight), ("c", curled))}
        # each hinge turned by the curl: the proximal link by 40 deg, the distal by 80
        assert _angle(axis["s"][prox], axis["c"][prox]) == pytest.approx(math.radians(40), abs=1e-9)
        assert _angle(axis["s"][dist], axis["c"][dist]) == pytest.approx(math.radians(80), abs=1e-9)
    obj = names.index("object")
    np.testing.assert_allclose(curled.capsule_start_m[obj], straight.capsule_start_m[obj])
    assert shapes.pose(3.0).capsule_length_m.shape == (9,) and shapes.curl_rad == hi  # clipped


def test_panels_show_a_live_server() -> None:
    from neuromanip.tele.server import ServerConfig, ServerThread
    from neuromanip.tele.slave import SlaveConfig
    from neuromanip.tele.viewer import ARM_OFFSET_M, HandViewer, ViewerSession

    with ServerThread(ServerConfig(port=0), slave_config=SlaveConfig(controller="pi")) as server:
        viewer = HandViewer(port=0, plain_lighting=True, show_grasp=True, show_arm=True)
        session = ViewerSession(viewer, *server.address).start()
        try:
            _wait_for(lambda: "states/s" in viewer.status.content, 10, "the connection status")
            status = viewer.status.content
            assert "**connected**" in status and "controller `pi (baseline)`" in status
            assert "feedback `truth`" in status and "readings held" in status
            session.send_reference({"index.mcp": 1.2})
            # index.mcp: the dropdown's default joint; the plots refresh every 0.2 s
            _wait_for(lambda: abs(viewer.plot.data[1][-1] - math.degrees(1.2)) < 1e-3, 10,
                      "the angle plot to show the new reference")  # fmt: skip
            t, _ref, meas = viewer.plot.data
            assert np.all(np.diff(t) > 0) and len(t) > 20
            assert len(meas) == len(t)
            temps = viewer.temp_plot.data
            assert temps[1].min() >= 19.0 and np.all(temps[2] == 20.0)  # hottest, ambient
            assert viewer.temp_text.content.startswith("wires: ")
            rgb = np.zeros((120, 160, 3), dtype=np.uint8)
            rgb[10:20, 10:20, 0] = 255
            viewer.set_image(rgb, {"index.mcp": math.radians(30.0), "index.pip": None})
            assert viewer.estimated.content == "estimated: index.mcp: 30°, index.pip: –"
            np.testing.assert_array_equal(viewer.image.image, rgb)
            # the reaching arm (seed 001) beside the hand: straight up at zero angles, a
            # quarter scale; link k starts at the k-th joint of the planar kinematics
            n = viewer.arm_config.n_joints
            viewer.show_arm(np.zeros(n))
            straight = np.array(viewer.arm_links.batched_positions)  # a copy
            np.testing.assert_allclose(straight[:, 0], ARM_OFFSET_M[0], atol=1e-6)
            assert np.all(np.diff(straight[:, 2]) > 0)
            viewer.show_arm(np.full(n, 0.4))
            bent = np.array(viewer.arm_links.batched_positions)
            assert np.abs(bent - straight).max() > 0.01 and bent[0] == pytest.approx(straight[0])
            ends = viewer.grasp_drawn_ends.copy()
            viewer.show_grasp(math.radians(60.0))
            assert np.abs(viewer.grasp_drawn_ends - ends).max() > 0.01
            _wait_for(lambda: viewer.measured_rad[JOINT_NAMES.index("index.mcp")] > 0.05, 10,
                      "the measured hand to move")  # fmt: skip
        finally:
            session.stop()
            viewer.close()


def test_glove_over_tcp_drives_the_server_through_the_viewer_session() -> None:
    """The master device: a glove streaming JSON lines over TCP (``serve_glove_lines`` plays
    a recording), read by the viewer session and sent to the server as references."""
    import asyncio
    import threading

    from neuromanip.tele.glove import demo_recording, serve_glove_lines
    from neuromanip.tele.server import ServerConfig, ServerThread
    from neuromanip.tele.slave import SlaveConfig
    from neuromanip.tele.viewer import HandViewer, ViewerSession

    recording = demo_recording(0.4, 50.0)
    last = recording.sample(recording.t_s.shape[0] - 1).angles_rad
    loop = asyncio.new_event_loop()
    glove_thread = threading.Thread(target=loop.run_forever, daemon=True)
    glove_thread.start()
    with ServerThread(ServerConfig(port=0), slave_config=SlaveConfig(controller="pi")) as server:
        viewer = HandViewer(port=0, plain_lighting=True)
        session: ViewerSession | None = None
        glove: asyncio.Server | None = None
        try:
            # the glove starts playing when the session connects to it
            glove = asyncio.run_coroutine_threadsafe(serve_glove_lines(recording), loop).result(10)
            host, port = glove.sockets[0].getsockname()[:2]
            session = ViewerSession(viewer, *server.address, glove=f"tcp:{host}:{port}").start()

            def arrived() -> bool:
                ref = server.call(lambda: server.server.slave.reference_rad.copy())
                return all(abs(ref[j] - v) < 1e-6 for j, v in last.items())

            _wait_for(arrived, 15, "the glove's last sample as the server's reference")
        finally:
            if session is not None:
                session.stop()
            viewer.close()
            if glove is not None:
                loop.call_soon_threadsafe(glove.close)
            loop.call_soon_threadsafe(loop.stop)
            glove_thread.join(5)
