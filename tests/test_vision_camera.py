"""The camera: the hand's MJCF agrees with its kinematics, the pinhole camera read from
MuJoCo projects points where MuJoCo draws them, the documented image model, bad input."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import JOINT_NAMES, HandConfig
from neuromanip.sim.sma.mjcf import (
    MARKER_NAMES,
    HandGeometry,
    HandScene,
    SceneConfig,
    flexion_planes,
    forward_kinematics,
    passive_pose_rad,
)
from neuromanip.vision import camera as camera_module
from neuromanip.vision.camera import (
    EGL_HINT,
    TUNED_SETTINGS,
    HandCamera,
    ImageModel,
    RenderingUnavailable,
    camera_from_mujoco,
    check_image,
)
from neuromanip.vision.segment import MarkerSegmenter, SegmentConfig


def _renderer_or_skip(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    try:
        return camera_module._renderer(model, height, width)
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")


@pytest.fixture(scope="module")
def hand_camera() -> HandCamera:
    try:
        cam = HandCamera()
    except RenderingUnavailable as exc:
        pytest.skip(f"no OpenGL context: {exc}")
    yield cam
    cam.close()


# --------------------------------------------------------------------- the MJCF hand
def test_mjcf_joints_and_markers_follow_the_kinematic_model() -> None:
    scene = HandScene()
    assert tuple(scene.model.joint(i).name for i in range(20)) == JOINT_NAMES
    limits = HandConfig().limits_rad()
    rng = np.random.default_rng(0)
    for _ in range(5):
        pose = rng.uniform(limits[:, 0], limits[:, 1])
        scene.set_pose(pose)
        np.testing.assert_allclose(
            scene.marker_positions_m(), forward_kinematics(scene.geometry, pose), atol=1e-12
        )
    assert len(MARKER_NAMES) == 20


def test_straight_finger_and_flexion_plane() -> None:
    geo = HandGeometry()
    pose = np.zeros(20)
    points = forward_kinematics(geo, pose)
    # the straight index points up (+z) from its knuckle; links keep their lengths
    index = points[1]
    np.testing.assert_allclose(index[:, 0], geo.finger_base_x_m[0])
    np.testing.assert_allclose(np.diff(index[:, 2]), geo.finger_links_m[0], atol=1e-15)
    # a 90 deg knuckle flexion points the proximal link to -y (the palm side)
    pose[JOINT_NAMES.index("index.mcp")] = math.pi / 2
    pip = forward_kinematics(geo, pose)[1, 1]
    np.testing.assert_allclose(pip - index[0], [0.0, -geo.finger_links_m[0][0], 0.0], atol=1e-15)
    # the flexion plane's axes: e1 straight finger, e2 flexion direction, orthonormal
    _, e1, e2 = flexion_planes(geo, passive_pose_rad()[[0, 4, 8, 12, 16]])
    np.testing.assert_allclose((e1 * e2).sum(-1), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(e1, axis=-1), 1.0)


def test_scene_rejects_bad_options() -> None:
    with pytest.raises(UserError, match="hand_colour"):
        SceneConfig(hand_colour="blue")
    with pytest.raises(UserError, match="multisample"):
        SceneConfig(multisample=3)
    with pytest.raises(UserError, match="20 finite angles"):
        HandScene().set_pose(np.zeros(19))


# --------------------------------------------------------------------- camera model
def test_pinhole_from_mujoco_fovy_camera_is_exact() -> None:
    scene = HandScene()
    cam = camera_from_mujoco(scene.model, scene.data, "hand_cam", width=160, height=120)
    f = 60.0 / math.tan(math.radians(scene.scene.fovy_deg) / 2)
    assert cam.fx == pytest.approx(f, rel=1e-12) and cam.fy == pytest.approx(f, rel=1e-12)
    assert (cam.cx, cam.cy) == (79.5, 59.5)  # pixel-index coordinates of the centre
    np.testing.assert_allclose(cam.rotation @ cam.rotation.T, np.eye(3), atol=1e-12)
    # the target the camera looks at projects to the image centre
    uv, z = cam.project(np.asarray(scene.scene.camera_target_m))
    np.testing.assert_allclose(uv, [79.5, 59.5], atol=1e-9)
    assert z == pytest.approx(scene.scene.distance_m)


@pytest.mark.parametrize(
    "camera_xml",
    [
        'fovy="40"',
        'focal="0.004 0.0045" sensorsize="0.0064 0.0048" resolution="160 120" '
        'principal="0.0005 0.0003"',
    ],
)
def test_projection_equals_rendered_sphere(camera_xml: str) -> None:
    centre = np.array([0.05, 0.02, 0.04])
    xml = f"""<mujoco><visual><global offwidth="160" offheight="120"/>
      <quality offsamples="0" shadowsize="0"/>
      <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6" specular="0 0 0"/></visual>
      <asset><material name="matte" rgba="0.9 0.05 0.05 1" specular="0"/></asset>
      <worldbody><camera name="c" pos="0.02 -1 0.01" xyaxes="1 0.1 0 0 0 1" {camera_xml}/>
      <geom type="sphere" size="0.03" pos="{centre[0]} {centre[1]} {centre[2]}"
            material="matte"/></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    cam = camera_from_mujoco(model, data, "c", width=160, height=120)
    renderer = _renderer_or_skip(model, 120, 160)
    renderer.update_scene(data, camera="c")
    image = np.asarray(renderer.render())
    renderer.close()
    blobs = MarkerSegmenter(SegmentConfig(value_min=30, max_area_px=5000)).blobs(image)
    assert len(blobs) == 1
    uv, _ = cam.project(centre)
    # within the quantisation of a binarised 6 px disc
    np.testing.assert_allclose(blobs.centroids[0], uv, atol=0.15)


def test_rendered_hand_markers_sit_on_their_projections(hand_camera: HandCamera) -> None:
    pose = passive_pose_rad()  # straight fingers: every fingertip marker stands clear
    image = hand_camera.capture(pose, TUNED_SETTINGS)
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    blobs = MarkerSegmenter().blobs(image)
    uv, _ = hand_camera.camera.project(forward_kinematics(hand_camera.world.geometry, pose))
    for tip in uv[1:, 3]:  # a fingertip's own link points away from the camera here
        assert np.hypot(*(blobs.centroids - tip).T).min() < 0.4  # a 3.5 px disc, binarised


# --------------------------------------------------------------------- image model
def test_image_model_identity_and_paper_sequence_arithmetic() -> None:
    grey = np.full((2, 2, 3), 100, np.uint8)
    np.testing.assert_array_equal(ImageModel().apply(grey), grey)
    # brightness 16: luma - 112, a grey of 100 goes black
    np.testing.assert_array_equal(ImageModel(brightness=16).apply(grey), 0)
    # a red marker keeps its colour, darkened: Y = 0.299*200 + 0.587*20 + 0.114*20 = 73.82
    red = np.array([[[200, 20, 20]]], np.uint8)
    y = 0.299 * 200 + 0.587 * 20 + 0.114 * 20
    cr, cb = 0.713 * (200 - y), 0.564 * (20 - y)
    dark = ImageModel(brightness=16).apply(red)[0, 0]
    assert dark[0] == round(y - 112 + 1.402 * cr)
    assert dark[1] == dark[2] == 0
    # saturation 255 doubles the chroma (255/128), the luma is kept
    sat = ImageModel(saturation=255).apply(red)[0, 0]
    assert sat[0] == 255  # clipped
    assert sat[1] == max(0, round(y - 255 / 128 * (0.344136 * cb + 0.714136 * cr)))
    # contrast and white balance
    img = np.array([[[100, 100, 100]]], np.uint8)
    np.testing.assert_array_equal(ImageModel(contrast=64).apply(img), [[[114, 114, 114]]])
    wb = ImageModel(white_balance=(1.5, 1.0, 0.5)).apply(img)[0, 0]
    assert wb[0] > wb[1] > wb[2]


def _card_step_by_step(model: ImageModel, image: np.ndarray) -> np.ndarray:
    """The module notes' steps 1, 3, 4 one after the other, in float64."""
    rgb = image.astype(np.float64) * np.asarray(model.white_balance)
    y = rgb @ np.array([0.299, 0.587, 0.114])
    cb, cr = 0.564 * (rgb[..., 2] - y), 0.713 * (rgb[..., 0] - y)
    y = 128.0 + model.contrast / 128.0 * (y - 128.0) + (model.brightness - 128.0)
    cb, cr = cb * model.saturation / 128.0, cr * model.saturation / 128.0
    out = np.stack([y + 1.402 * cr, y - 0.344136 * cb - 0.714136 * cr, y + 1.772 * cb], -1)
    return np.clip(np.rint(out), 0, 255)


@pytest.mark.parametrize(
    "model",
    [
        ImageModel(brightness=16.0, saturation=255.0),
        ImageModel(contrast=64.0, brightness=100.0),
        ImageModel(white_balance=(1.5, 1.0, 0.5), saturation=200.0),
        ImageModel(white_balance=(0.0, 1.0, 1.0)),
    ],
)
def test_image_model_is_the_steps_as_one_affine_map(model: ImageModel) -> None:
    image = np.random.default_rng(4).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    ours = model.apply(image).astype(np.float64)
    steps = _card_step_by_step(model, image)
    # float32 against float64 arithmetic: a level apart only where the exact value is a
    # rounding tie to within float32's precision
    assert np.abs(ours - steps).max() <= 1.0
    assert (ours != steps).mean() < 1e-4


def test_image_model_noise_is_seeded() -> None:
    img = np.full((8, 8, 3), 128, np.uint8)
    model = ImageModel(noise_std=5.0)
    a = model.apply(img, np.random.default_rng(3))
    b = model.apply(img, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert 2.0 < np.std(a.astype(float) - 128) < 8.0
    with pytest.raises(UserError, match="random generator"):
        model.apply(img)
    with pytest.raises(UserError, match="brightness"):
        ImageModel(brightness=300)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((120, 160, 3), np.float32), "dtype uint8"),
        (np.zeros((120, 160), np.uint8), "shape"),
        (np.zeros((0, 160, 3), np.uint8), "empty"),
        ([[0, 0, 0]], "numpy array"),
    ],
)
def test_bad_images_are_user_errors(image: object, message: str) -> None:
    with pytest.raises(UserError, match=message):
        check_image(image)


def test_no_gl_gives_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("eglInitialize failed")

    monkeypatch.setattr(camera_module.mujoco, "Renderer", broken)
    with pytest.raises(RenderingUnavailable, match="MUJOCO_GL=egl") as info:
        HandCamera()
    assert isinstance(info.value, UserError)
    assert EGL_HINT in str(info.value)
