"""Joint angles from the red markers (seed 002, section 7): blob centroids → marker image
positions → flexion angles, through the calibrated camera and the hand's kinematics.

What is measured
    The twelve flexion joints of the four long fingers (``ESTIMATED_JOINTS``: ``mcp``,
    ``pip``, ``dip`` of index, middle, ring and little), the joints the SMA wires move. The
    sideways joints and the thumb are not driven: they hold the pose they were set to
    (``passive_pose_rad``), which the estimator is given, like the camera and the link
    lengths. Nothing is tuned by hand: the camera's intrinsics and pose are read from the
    simulator's camera (``camera.camera_from_mujoco``), the geometry from ``HandGeometry``.

Method
    1. Plane homographies. A finger flexes in a plane through its knuckle (MCP) spanned by
       the straight finger's direction e1 and the flexion direction e2
       (``flexion_planes``): a joint at chain heading φ_k = θ_1 + … + θ_k lies at
       Σ L_k (cos φ_k, sin φ_k) in that plane. The camera maps the plane to the image by
       the homography H = K [R e1, R e2, R (o − c)], so H⁻¹ takes a blob centroid to the
       plane point it shows (and H's third row gives that point's depth).
    2. Matching, per finger, proximal to distal: the PIP marker is a blob at the proximal
       link's length from the knuckle (image residual ≤ ``residual_px``) at a flexion
       within the joint's limits (± ``limit_margin_deg``); the DIP marker a blob at the
       middle link's length from the fitted PIP joint, the fingertip one at the distal
       link's length from the DIP joint. Every branch is followed; the longest chains win
       and a marker is accepted only where they all agree on its blob. A stage is not
       accepted if a misshapen blob (merged or part hidden) lies near where the marker
       should be: that blob may be the marker, displaced. Blobs on the markers that never
       move (thumb, knuckles) are theirs. Fingers are settled together: a blob one finger
       takes for certain leaves the others' chains, and a blob that another finger's
       chains of two or more markers could take is not used (``exclusive``). A lone PIP
       marker is not enough (it may be the DIP or the tip with the PIP hidden: at a PIP
       angle near 106° the DIP lies at the proximal link's length from the knuckle).
    3. Fit. First each marker's direction from the fitted previous joint; then
       Gauss–Newton on the image residuals of all of a finger's matched markers, which
       also uses their distances along the links. Each marker's own links hide part of its
       sphere and pull the blob's centroid off the joint centre; that offset is modelled
       (``calibration._bias_table``, ray casting) and removed from the centroids before
       the fit.
    4. Checks, so that an occluded or merged marker makes its angles missing, never wrong:
       a blob claimed twice; a disc not wholly inside the picture; a blob area outside
       [``area_ratio_min``, ``area_ratio_max``] × the visible disc area π (f r / Z)² (less
       what the marker's own links hide), or a bounding box wider than ``size_ratio_max`` ×
       the diameter; and, from the fitted pose, another marker's disc within
       ``clearance_px`` of its disc (the blobs touch) or a link in front of it that close.
       A rejected marker drops the angles that depend on it (MCP needs PIP and DIP; PIP
       needs PIP and DIP; DIP needs PIP, DIP and tip).

Modules
    ``config`` the tolerances (``EstimatorConfig``, light); ``result`` the measured joints
    and one picture's ``AngleEstimate``; ``calibration`` what is computed once per camera
    and hand (step 1, plane geometry, the self-occlusion table); ``matching`` step 2;
    ``fit`` step 3; ``occlusion`` the self-occlusion offsets and the checks of step 4;
    ``estimator`` the ``JointAngleEstimator`` that runs them and the one-call helpers;
    ``fusion`` the ``FusedEstimator`` that combines the readings of several views.
    Per picture the work is a dozen blobs and at most twelve markers, so steps 2-4 run as
    plain Python on floats (numpy's per-call cost on arrays this small is larger than the
    arithmetic).
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=[
        "calibration",
        "config",
        "estimator",
        "fit",
        "fusion",
        "matching",
        "occlusion",
        "result",
    ],
    submod_attrs={
        "config": ["EstimatorConfig"],
        "fusion": ["FUSION_RULES", "FusedEstimate", "FusedEstimator"],
        "result": [
            "ESTIMATED_INDEX",
            "ESTIMATED_JOINTS",
            "FLEXIONS",
            "MISSING_REASONS",
            "AngleEstimate",
        ],
        "estimator": [
            "JointAngleEstimator",
            "default_estimator",
            "estimate_joint_angles",
            "estimator_for",
        ],
    },
)
