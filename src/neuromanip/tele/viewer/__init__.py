"""The browser viewer (seed 002, section 8 and Fig. 19): the hand drawn from its
Denavit–Hartenberg model in a three.js scene driven from Python by viser, with the
operator's panels. ``pip install 'neuromanip[viewer]'``.

``geometry`` (the DH hand as capsules, quaternions, meshes; no viser), ``drawn`` (one hand
in the scene), ``scene`` (``HandViewer``: the scene and panels; it only draws) and
``session`` (``ViewerSession``: connects a viewer to a slave server in a background
thread and reconnects when the connection drops). Importing this package needs no viser;
opening a ``HandViewer`` does.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "drawn": ["DrawnHand", "MARKER_RGB"],
        "geometry": ["HandSkeleton", "cylinder_mesh", "sphere_mesh", "wxyz_from_matrix"],
        "scene": [
            "ARM_OFFSET_M",
            "ARM_RGB",
            "GHOST_RGB",
            "GRASP_OFFSET_M",
            "HAND_RGB",
            "PLOT_SECONDS",
            "HandViewer",
            "ReferenceCallback",
        ],
        "session": ["ViewerSession"],
    },
)
