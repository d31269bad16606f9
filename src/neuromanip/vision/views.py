"""Several views of the SMA hand (issue 17): the seed's camera (``hand_cam``) plus the
added MJCF cameras (``sim.sma.mjcf.CameraView``, e.g. ``SIDE_VIEW``), rendered offscreen
from one posed scene, each 160 x 120, each with its own calibration read from the compiled
model (``camera.camera_from_mujoco``) and its own ``JointAngleEstimator``.

``HandCameras`` renders every view of one pose (one GL context, one renderer, the cameras
in turn); ``view_estimators`` calibrates one estimator per view (no GL needed), each with
its view's tolerances (``VIEW_TOLERANCES``); ``fused_estimator`` builds the
``angles.fusion.FusedEstimator`` that combines their readings, each view giving by itself
only the joints it reads reliably (``VIEW_ALONE``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import (
    BOX_GROUP,
    SIDE_VIEW,
    VIEWS,
    CameraView,
    HandGeometry,
    HandScene,
    SceneConfig,
)
from neuromanip.vision.angles.config import EstimatorConfig
from neuromanip.vision.angles.estimator import JointAngleEstimator
from neuromanip.vision.angles.fusion import FusedEstimator
from neuromanip.vision.camera import PinholeCamera, _renderer, camera_from_mujoco
from neuromanip.vision.image import TUNED_SETTINGS, Image, ImageModel
from neuromanip.vision.segment_config import SegmentConfig

FloatArray = NDArray[np.float64]

#: The views of the fused measurement by default: the seed's camera and the side camera.
DEFAULT_VIEWS: tuple[CameraView, ...] = (SIDE_VIEW,)
#: Each added view's tolerances where they differ from ``EstimatorConfig()`` (which was
#: set on the seed's view). The side camera sees the fingers' links leave their markers
#: towards it, so a marker partly merged with, or cut by, what lies in front grows less
#: than a blob in the seed's view: with the seed's 1.02 its bounding-box check let 7 of
#: 1,315 readings over 300 poses (closed-loop, one-finger and random poses, seeds 3, 11
#: and 12) through off by 3-5 deg, with 0.98 none of 953.
VIEW_TOLERANCES: dict[str, EstimatorConfig] = {
    SIDE_VIEW.name: EstimatorConfig(size_ratio_max=0.98),
}
#: The joints an added view may give by itself (``FusedEstimator``'s ``alone``); its other
#: readings count only beside another view's. The side camera sees the middle and distal
#: links foreshortened, so 1 px of centroid error moves its PIP and DIP angles 8-35 deg
#: (the seed's view: 3-12): over 1,300 study poses (500 random, 500 alike, 300 one
#: finger) its PIP and DIP readings alone were off by more than 3 deg 27 times (max
#: 6.5 deg) with the tolerance above, its MCP readings never; with only its MCP alone the
#: fused readings had none off by more than 3 deg.
VIEW_ALONE: dict[str, tuple[str, ...]] = {SIDE_VIEW.name: ("mcp",)}


def views_by_name(names: Sequence[str]) -> tuple[CameraView, ...]:
    """The added views named (``sim.sma.mjcf.VIEWS``); ``hand_cam`` (always present) is
    skipped. ``UserError`` naming the valid ones otherwise."""
    out = []
    for name in names:
        if name == "hand_cam":
            continue
        if name not in VIEWS:
            raise UserError(
                f"unknown camera view {name!r}; valid: hand_cam, {', '.join(sorted(VIEWS))}"
            )
        out.append(VIEWS[name])
    return tuple(out)


def scene_cameras(world: HandScene) -> list[PinholeCamera]:
    """The calibrated pinhole camera of every view of ``world`` (seed's first)."""
    return [
        camera_from_mujoco(
            world.model,
            world.data,
            name,
            width=world.scene.width_px,
            height=world.scene.height_px,
        )
        for name in world.camera_names
    ]


def view_estimators(
    scene: SceneConfig | None = None,
    views: tuple[CameraView, ...] = DEFAULT_VIEWS,
    geometry: HandGeometry | None = None,
    *,
    config: EstimatorConfig | None = None,
    segment: SegmentConfig | None = None,
) -> list[JointAngleEstimator]:
    """One estimator per view (seed's first), each calibrated from its MuJoCo camera."""
    world = HandScene(geometry, scene, views=views)
    return [
        JointAngleEstimator(
            cam, geometry=world.geometry, config=tolerances(name, config), segment=segment
        )
        for name, cam in zip(world.camera_names, scene_cameras(world), strict=True)
    ]


def tolerances(name: str, config: EstimatorConfig | None = None) -> EstimatorConfig | None:
    """The estimator tolerances of view ``name``: ``config`` if given, else the view's own
    (``VIEW_TOLERANCES``), else the defaults (None)."""
    return config if config is not None else VIEW_TOLERANCES.get(name)


def fused_estimator(
    cameras: HandCameras,
    *,
    rule: str = "agree",
    config: EstimatorConfig | None = None,
) -> FusedEstimator:
    """One estimator per view of ``cameras`` (each with ``tolerances``), fused by ``rule``,
    each view giving by itself the joints of ``VIEW_ALONE`` (all where it has none)."""
    return FusedEstimator(
        [
            JointAngleEstimator(cam, geometry=cameras.world.geometry, config=tolerances(n, config))
            for n, cam in zip(cameras.names, cameras.cameras, strict=True)
        ],
        rule=rule,
        alone=[VIEW_ALONE.get(n) for n in cameras.names],
    )


class HandCameras:
    """Every camera of the scene: renders the posed hand from each view and applies the
    image model (one GL context; the views share the scene and its pose)."""

    def __init__(
        self,
        scene: SceneConfig | None = None,
        views: tuple[CameraView, ...] = DEFAULT_VIEWS,
        geometry: HandGeometry | None = None,
        hand: HandConfig | None = None,
    ) -> None:
        self.world = HandScene(geometry, scene, hand, views)
        self.scene = self.world.scene
        self.names = self.world.camera_names
        self.cameras = scene_cameras(self.world)
        self._ids = [self.world.model.camera(n).id for n in self.names]
        self._renderer = _renderer(self.world.model, self.scene.height_px, self.scene.width_px)
        # per view: MuJoCo's visualisation options (a view with a window in the box does
        # not draw the box's walls), None for the defaults
        self._options: list[Any] = [None]
        for view in self.world.views:
            option = None
            if view.box_window:
                import mujoco

                option = mujoco.MjvOption()
                option.geomgroup[BOX_GROUP] = 0
            self._options.append(option)

    def render(self, angles_rad: FloatArray | None = None) -> list[Image]:
        """The raw pictures (uint8, (H, W, 3)), one per view, of the hand at
        ``angles_rad`` (20,) rad, or at its current pose."""
        if angles_rad is not None:
            self.world.set_pose(angles_rad)
        out = []
        for cam, option in zip(self._ids, self._options, strict=True):
            if option is None:
                self._renderer.update_scene(self.world.data, camera=cam)
            else:
                self._renderer.update_scene(self.world.data, camera=cam, scene_option=option)
            out.append(np.asarray(self._renderer.render()))
        return out

    def capture(
        self,
        angles_rad: FloatArray | None = None,
        settings: ImageModel = TUNED_SETTINGS,
        rng: np.random.Generator | None = None,
    ) -> list[Image]:
        """The pictures after the image model (default: the seed's tuned settings)."""
        return [settings.apply(image, rng) for image in self.render(angles_rad)]

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> HandCameras:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
