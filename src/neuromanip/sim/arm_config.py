"""The planar arm's configuration (``ArmConfig``): task, geometry and joint controller.

Kept apart from the simulator so that reading it (the CLI's help) imports no numpy;
``link_lengths_m`` and ``joint_limits_rad`` import numpy when called.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from neuromanip.config import Knobs, check_range, knob
from neuromanip.errors import UserError

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

MIN_JOINTS = 2
MAX_JOINTS = 7


@dataclasses.dataclass(frozen=True)
class ArmConfig(Knobs):
    """Planar arm, task and controller parameters. Paper values are marked (paper)."""

    n_joints: int = knob(3, "number of revolute joints (2-7; the paper uses 2-4)")
    reach_m: float = knob(
        1.0,
        "total arm length (m), split into equal links: homogeneous kinematics as in the "
        "paper; 1 m is the reach of common industrial arms (UR5 0.85 m, UR10 1.3 m)",
        range=(1e-3, 1e3),
    )
    step_rad: float = knob(0.05, "set-point change of one action (rad) (paper)", range=(1e-6, 1.0))
    control_dt_s: float = knob(0.05, "control cycle (s) (paper)")
    max_steps: int = knob(60, "control steps per episode (paper)", range=(1, 100_000))
    success_reward: float = knob(0.9, "final reward that counts as success (paper)")
    substeps: int = knob(10, "integration sub-steps per control cycle (5 ms each)", range=(1, 1000))
    joint_inertia_kgm2: float = knob(0.05, "rotor inertia seen by each joint (kg m^2)")
    kp_nm_per_rad: float = knob(45.0, "PID proportional gain (N m/rad): omega_n = 30 rad/s")
    ki_nm_per_rad_s: float = knob(20.0, "PID integral gain (N m/(rad s))")
    kd_nm_s_per_rad: float = knob(3.0, "PID derivative gain (N m s/rad): zeta = 1")
    shoulder_limit_rad: float = knob(math.pi, "shoulder joint limit, symmetric (rad)")
    joint_limit_rad: float = knob(
        2.7925268031909272,
        "limit of every other joint, symmetric (rad); 160 deg as on industrial elbows",
    )
    goal_radius_min: float = knob(
        0.2,
        "inner goal radius as a fraction of reach (the folded arm cannot go closer)",
        range=(0.0, 1.0),
    )
    goal_radius_max: float = knob(0.95, "outer goal radius as a fraction of reach")
    goal_angle_rad: float = knob(
        math.pi / 2,
        "goals lie within this angle of the vertical (rad): the half-plane above the base",
    )
    start_noise_rad: float = knob(
        0.1, "uniform noise on the home pose at reset (rad), as in Gymnasium's Reacher"
    )

    def check(self) -> None:
        """An integer joint count of 2-7 (named as the CLI option); outer goal radius at
        least the inner one."""
        if not (isinstance(self.n_joints, int) and MIN_JOINTS <= self.n_joints <= MAX_JOINTS):
            raise UserError(
                f"--joints: {self.n_joints!r} is not allowed; use an integer from "
                f"{MIN_JOINTS} to {MAX_JOINTS}"
            )
        check_range("ArmConfig", "goal_radius_max", self.goal_radius_max, self.goal_radius_min, 1.0)

    @property
    def link_lengths_m(self) -> NDArray[np.float64]:
        """Length of each link (m)."""
        import numpy as np

        return np.full(self.n_joints, self.reach_m / self.n_joints)

    @property
    def joint_limits_rad(self) -> NDArray[np.float64]:
        """Symmetric limit of each joint (rad)."""
        import numpy as np

        limits = np.full(self.n_joints, self.joint_limit_rad)
        limits[0] = self.shoulder_limit_rad
        return limits

    @property
    def success_distance_m(self) -> float:
        """Largest fingertip–goal distance whose reward reaches ``success_reward`` (m)."""
        return 1.0 / math.sqrt(self.success_reward) - 1.0

    @property
    def obs_dim(self) -> int:
        """Length of the Eq. 1 observation: sin and cos per joint, then the goal."""
        return 2 * self.n_joints + 2
