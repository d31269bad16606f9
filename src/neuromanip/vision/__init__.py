"""Camera feedback (seed 002, section 7): rendered 160 × 120 pictures of the SMA hand, red
marker segmentation, joint angles from the markers.

``estimate_joint_angles(image) -> dict`` takes a picture of the default scene and returns
the twelve flexion angles (rad) by joint name, ``None`` where a marker is missing;
``views.HandCameras`` renders the seed's camera and the added ones (``SIDE_VIEW``),
``angles.fusion.FusedEstimator`` fuses their readings.
Configs import light: ``vision.image`` (``ImageModel``), ``vision.segment_config``
(``SegmentConfig``), ``vision.angles.config`` (``EstimatorConfig``).
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=["angles", "camera", "feedback", "image", "segment", "segment_config", "views"],
    submod_attrs={
        "angles": [
            "ESTIMATED_JOINTS",
            "AngleEstimate",
            "JointAngleEstimator",
            "estimate_joint_angles",
            "estimator_for",
        ],
        "angles.config": ["EstimatorConfig"],
        "camera": [
            "HandCamera",
            "PinholeCamera",
            "RenderingUnavailable",
            "camera_from_mujoco",
        ],
        "feedback": ["CameraAngles", "CameraMeasure", "simulator_angles"],
        "image": [
            "DARKENED_SETTINGS",
            "NORMAL_SETTINGS",
            "TUNED_SETTINGS",
            "ImageModel",
            "check_image",
        ],
        "segment": ["Blobs", "MarkerSegmenter", "segment_markers"],
        "segment_config": ["SegmentConfig"],
        "views": ["DEFAULT_VIEWS", "HandCameras", "view_estimators", "views_by_name"],
    },
)
