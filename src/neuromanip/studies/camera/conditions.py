"""What the camera is shown: the scene and card settings of each condition, the seeded
random poses, and the pose of the Figure 13-18 pictures.

Conditions (``config.CONDITIONS``; each over the same seeded random poses)
    box             green hand in the green box, the seed's tuned card settings
                    (brightness 16, saturation 255): the headline numbers
    no_box          the laboratory behind the hand, no red objects, tuned settings
    red_objects     the laboratory with ``red_objects`` red things scattered in view,
                    moved at every pose, tuned settings
    copper          the bare copper hand (red joints) in the green box, tuned settings
    normal_settings the green box with the card's defaults (128 / 128 / 128)
    noise           the green box, tuned settings, sensor noise sigma = ``noise_std`` levels
    one_finger      the green box, tuned settings, one random finger flexed, the others
                    straight (the seed's Figure 11 experiment moves one joint at a time)
    alike           the green box, tuned settings, all four fingers flexed alike (one
                    random MCP, PIP, DIP triple for every finger, within the index's limits):
                    the closed loop's all-fingers staircase, where one view's markers merge

Random poses: every flexion joint of the four fingers uniform within its limits,
independently (``alike``: one triple for all four); the undriven joints at
``passive_pose_rad()``. Every condition is seen by the seed's camera and the added views
(``config.views``); the study reports the fused readings and the seed's view alone.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from neuromanip.sim.sma.hand import HandConfig
from neuromanip.sim.sma.mjcf import SceneConfig, passive_pose_rad
from neuromanip.studies.camera.config import CameraStudyConfig
from neuromanip.vision.angles.result import ESTIMATED_INDEX
from neuromanip.vision.camera import NORMAL_SETTINGS, TUNED_SETTINGS, ImageModel

FloatArray = NDArray[np.float64]

#: The pose of the Figure 13-18 pictures (flexion, deg: MCP, PIP, DIP of index, middle,
#: ring, little): the fingers curled less towards the little finger, none hidden.
DEMO_FLEXION_DEG: tuple[float, ...] = (60, 40, 20, 40, 30, 20, 20, 20, 20, 5, 10, 10)


def demo_pose() -> FloatArray:
    """The 20-DOF pose (rad) of the figures."""
    pose = passive_pose_rad()
    pose[ESTIMATED_INDEX] = np.radians(DEMO_FLEXION_DEG)
    return pose


def condition_setup(name: str, config: CameraStudyConfig) -> tuple[SceneConfig, ImageModel]:
    """The scene and the card settings of a condition."""
    if name in ("box", "one_finger", "alike"):
        return SceneConfig(), TUNED_SETTINGS
    if name == "no_box":
        return SceneConfig(green_box=False), TUNED_SETTINGS
    if name == "red_objects":
        return SceneConfig(green_box=False, red_objects=config.red_objects), TUNED_SETTINGS
    if name == "copper":
        return SceneConfig(hand_colour="copper"), TUNED_SETTINGS
    if name == "normal_settings":
        return SceneConfig(), NORMAL_SETTINGS
    if name == "noise":
        return SceneConfig(), dataclasses.replace(TUNED_SETTINGS, noise_std=config.noise_std)
    raise KeyError(name)


def random_poses(
    n: int, rng: np.random.Generator, *, one_finger: bool = False, alike: bool = False
) -> FloatArray:
    """``n`` 20-DOF poses (rad): flexion uniform within the limits (all four fingers, one
    random finger with the others straight, or with ``alike`` one triple within the common
    limits for all four), the undriven joints at the passive pose."""
    limits = HandConfig().limits_rad()[ESTIMATED_INDEX]
    poses = np.tile(passive_pose_rad(), (n, 1))
    if alike:
        lo, hi = limits[:, 0].reshape(4, 3).max(0), limits[:, 1].reshape(4, 3).min(0)
        poses[:, ESTIMATED_INDEX] = np.tile(rng.uniform(lo, hi, size=(n, 3)), (1, 4))
        return poses
    flex = rng.uniform(limits[:, 0], limits[:, 1], size=(n, 12))
    if one_finger:
        keep = np.zeros((n, 12), dtype=bool)
        finger = rng.integers(0, 4, size=n)
        for j in range(3):
            keep[np.arange(n), 3 * finger + j] = True
        flex = np.where(keep, flex, 0.0)
    poses[:, ESTIMATED_INDEX] = flex
    return poses


def study_poses(config: CameraStudyConfig) -> tuple[FloatArray, FloatArray]:
    """The study's random poses (seed ``config.seed``) and its one-finger poses (seed
    ``config.seed + 1``), ``config.poses`` of each."""
    poses = random_poses(config.poses, np.random.default_rng(config.seed))
    single = random_poses(config.poses, np.random.default_rng(config.seed + 1), one_finger=True)
    return poses, single


def alike_poses(config: CameraStudyConfig) -> FloatArray:
    """The ``alike`` condition's poses (seed ``[config.seed, 2]``), ``config.poses``."""
    return random_poses(config.poses, np.random.default_rng([config.seed, 2]), alike=True)
