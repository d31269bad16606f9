"""The tendon-driven four-finger hand of Matsuoka 1995 in MuJoCo: curling experiments and
grasp trials with 36 force sensors at 7 Hz.

The model (frames, fingers and cables, motors, contacts) is described in
``neuromanip.sim.grasp.mjcf``, its constants in ``GraspHandConfig``
(``neuromanip.sim.grasp.config``), the readings and slip labels in
``neuromanip.sim.grasp.signals``; the names of those modules stay importable from here.

Time
    Physics steps of 1/350 s (implicit-fast integrator): 50 steps per 1/7 s sample, read
    every ``50 / reads_per_sample`` steps and averaged into one sample (``sim.grasp.tactile``).
    1/700 s gives the same features and outcomes (checked while choosing) at half speed.
    MuJoCo is deterministic, so a seed fixes a run on one machine: the seeded generator
    draws the object's placement offset and the sensor noise. Another CPU (or libm) may
    round differently in the last bits, and contacts amplify that: a reading at the
    turn-on force can differ by a count, so results elsewhere agree within a spread, not
    bit for bit.

Protocols
    ``curl``: section 2.1 exactly: one finger (finger2 by default) curls around the held
    object at constant motor speed for 3 s (21 samples), holds 2 s (14), straightens over
    3 s (21). ``grasp``: all four motors go to the set-points of one of the 8 actions
    (``GraspHand.actions``: the cable travel at first contact plus ``SQUEEZE_M[j]``) for
    3 s with the object held, then the fixture releases it and the hand holds for
    ``hold_samples`` (10 samples, 1.43 s); the ground-truth slip ("visual feedback") is
    the object's fall relative to the palm (> 5 mm for a slipped trial, > 1 mm within a
    2-sample window for a slipping window).
"""

from __future__ import annotations

import dataclasses
import functools
import os

import numpy as np
from numpy.typing import NDArray

from neuromanip.errors import UserError
from neuromanip.sim.grasp.config import (
    CURL_SAMPLES,
    HOLD_SAMPLES,
    N_ACTIONS,
    SQUEEZE_M,
    STRAIGHTEN_SAMPLES,
    GraspHandConfig,
)
from neuromanip.sim.grasp.mjcf import (
    ASSET_PATH,
    MOTOR_NAMES,
    PHALANX_NAMES,
    REQUIRED_NAMES,
    hand_mjcf,
    load_model,
)
from neuromanip.sim.grasp.objects import ObjectSpec, direct_solref
from neuromanip.sim.grasp.signals import (
    CurlFeatures,
    RawTrace,
    Sensed,
    curl_features,
    sense,
    slip_displacement_m,
    trial_slipped,
    window_slip_labels,
)
from neuromanip.sim.grasp.tactile import (
    FINGER_NAMES,
    N_FINGERS,
    N_SENSORS,
    SENSOR_NAMES,
    SENSORS_PER_FINGER,
    TactileConfig,
)

import mujoco  # isort: skip  (after the EGL choice made by neuromanip.sim.grasp.mjcf)

__all__ = [
    "ASSET_PATH",
    "CURL_SAMPLES",
    "HOLD_SAMPLES",
    "MOTOR_NAMES",
    "N_ACTIONS",
    "PHALANX_NAMES",
    "REQUIRED_NAMES",
    "SQUEEZE_M",
    "STRAIGHTEN_SAMPLES",
    "CurlFeatures",
    "GraspAction",
    "GraspHand",
    "GraspHandConfig",
    "RawTrace",
    "Sensed",
    "check_action",
    "curl_features",
    "hand_mjcf",
    "load_model",
    "sense",
    "slip_displacement_m",
    "trial_slipped",
    "window_slip_labels",
]

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class GraspAction:
    """A grasp action: the four motors' set-points as fractions of their cable travel."""

    index: int
    squeeze_m: float
    setpoints: tuple[float, float, float, float]


class GraspHand:
    """The hand, one object and its fixture in MuJoCo; runs curling and grasp protocols."""

    def __init__(
        self,
        config: GraspHandConfig | None = None,
        tactile: TactileConfig | None = None,
        *,
        mjcf_path: str | os.PathLike[str] | None = None,
    ) -> None:
        self.config = config or GraspHandConfig()
        self.tactile = tactile or TactileConfig()
        steps = self.config.steps_per_sample
        if steps % self.tactile.reads_per_sample:
            raise UserError(
                f"TactileConfig: reads_per_sample={self.tactile.reads_per_sample} must divide "
                f"the {steps} physics steps of one sample"
            )
        self.model = load_model(self.config, mjcf_path)
        self.data = mujoco.MjData(self.model)
        m = self.model
        name = functools.partial(mujoco.mj_name2id, m)
        self._object_body = name(mujoco.mjtObj.mjOBJ_BODY, "object")
        self._object_geom = name(mujoco.mjtObj.mjOBJ_GEOM, "object")
        self._fixture = m.body_mocapid[name(mujoco.mjtObj.mjOBJ_BODY, "fixture")]
        self._weld = name(mujoco.mjtObj.mjOBJ_EQUALITY, "fixture")
        self._motors = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in MOTOR_NAMES])
        self._tendons = np.array(
            [name(mujoco.mjtObj.mjOBJ_TENDON, f"{f}_cable") for f in FINGER_NAMES]
        )
        sensor_ids = [name(mujoco.mjtObj.mjOBJ_SENSOR, n) for n in SENSOR_NAMES]
        self._touch_adr = np.array([m.sensor_adr[i] for i in sensor_ids])
        finger_geoms = [name(mujoco.mjtObj.mjOBJ_GEOM, g) for g in PHALANX_NAMES]
        self._finger_geoms = np.array(finger_geoms)
        self._pairs = {
            g: name(mujoco.mjtObj.mjOBJ_PAIR, f"object_{g}") for g in (*PHALANX_NAMES, "palm")
        }
        self._qpos_adr = m.jnt_qposadr[m.body_jntadr[self._object_body]]
        self.home_m = np.array(m.body_pos[self._object_body], dtype=np.float64)
        self._travel_m = float(self.config.cable_travel_m)
        self.object: ObjectSpec | None = None
        self._contact_travel: FloatArray | None = None

    # --- objects ---------------------------------------------------------------------
    def set_object(self, spec: ObjectSpec) -> None:
        """Give the object ``spec``'s compliance and friction (per contact pair)."""
        if not isinstance(spec, ObjectSpec):
            raise UserError(f"object: {spec!r} is not an ObjectSpec")
        m = self.model
        d = self.config.contact_impedance
        mass = float(m.body_mass[self._object_body])
        damping = spec.damping_n_s_per_m(mass)
        w_object = float(m.body_invweight0[self._object_body, 0])
        for geom, pair in self._pairs.items():
            body = m.geom_bodyid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, geom)]
            inv_weight = w_object + float(m.body_invweight0[body, 0])
            m.pair_solref[pair] = direct_solref(
                spec.stiffness_n_per_m, damping, inv_weight=inv_weight, impedance=d
            )
            m.pair_solimp[pair] = (d, d, 0.001, 0.5, 2.0)
            m.pair_friction[pair] = (spec.friction, spec.friction, 0.005, 0.0001, 0.0001)
            m.pair_margin[pair] = 0.0
            m.pair_gap[pair] = 0.0
        self.object = spec

    def _require_object(self) -> ObjectSpec:
        if self.object is None:
            raise UserError("GraspHand: call set_object(spec) before running a protocol")
        return self.object

    # --- state -----------------------------------------------------------------------
    def reset(self, offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Fingers open and at rest; the object held by its fixture at home + ``offset_m``."""
        mujoco.mj_resetData(self.model, self.data)
        pos = self.home_m + np.asarray(offset_m, dtype=np.float64)
        self.data.qpos[self._qpos_adr : self._qpos_adr + 3] = pos
        self.data.mocap_pos[self._fixture] = pos
        self.data.eq_active[self._weld] = 1
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def draw_offset(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """A placement offset (m) along x and z with std ``placement_jitter_m``."""
        jitter = self.config.placement_jitter_m
        dx, dz = rng.normal(0.0, jitter, size=2) if jitter > 0 else (0.0, 0.0)
        return (float(dx), 0.0, float(dz))

    def travel(self) -> FloatArray:
        """Cable travel of the four motors as fractions of the full travel."""
        return np.array(self.data.ten_length[self._tendons]) / self._travel_m

    def _compression_m(self) -> float:
        """Deepest compression (penetration) of the object by any contact now (m)."""
        d = self.data
        n = d.ncon
        if n == 0:
            return 0.0
        contact = d.contact
        mine = (contact.geom1[:n] == self._object_geom) | (contact.geom2[:n] == self._object_geom)
        if not mine.any():
            return 0.0
        return float(max(0.0, -np.min(contact.dist[:n][mine])))

    def run(
        self,
        phases: list[tuple[int, FloatArray, bool]],
    ) -> RawTrace:
        """Run phases of (samples, motor set-points as travel fractions (4,), fixture on).

        Returns the 7 Hz trace; ``release_sample`` is the first sample of the first phase
        with the fixture off.
        """
        cfg = self.config
        reads = self.tactile.reads_per_sample
        chunk = cfg.steps_per_sample // reads
        total = sum(p[0] for p in phases)
        touch = np.zeros((total + 1, N_SENSORS))
        travel = np.zeros((total + 1, N_FINGERS))
        obj = np.zeros((total + 1, 3))
        compression = np.zeros(total + 1)
        grip = np.zeros(total + 1)
        d = self.data
        n_finger = N_FINGERS * SENSORS_PER_FINGER
        travel[0] = self.travel()
        obj[0] = d.xpos[self._object_body]
        touch[0] = d.sensordata[self._touch_adr]
        compression[0] = self._compression_m()
        grip[0] = touch[0, :n_finger].sum()
        k = 0
        release: int | None = None
        for samples, setpoints, fixture in phases:
            d.ctrl[self._motors] = np.asarray(setpoints, dtype=np.float64) * self._travel_m
            if not fixture and release is None:
                release = k
            d.eq_active[self._weld] = 1 if fixture else 0
            for _ in range(samples):
                k += 1
                acc = np.zeros(N_SENSORS)
                for _ in range(reads):
                    mujoco.mj_step(self.model, d, nstep=chunk)
                    now = d.sensordata[self._touch_adr]
                    acc += now
                    compression[k] = max(compression[k], self._compression_m())
                    grip[k] = max(grip[k], float(now[:n_finger].sum()))
                touch[k] = acc / reads
                travel[k] = self.travel()
                obj[k] = d.xpos[self._object_body]
        return RawTrace(touch, travel, obj, compression, grip, release)

    # --- protocols -------------------------------------------------------------------
    def curl(
        self,
        spec: ObjectSpec,
        *,
        finger: int = 1,
        offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> RawTrace:
        """Section 2.1's curling experiment: curl 3 s, hold 2 s, straighten 3 s.

        ``finger`` indexes ``FINGER_NAMES`` (default 1, the middle finger). The motor is
        driven saturated (constant no-load speed) towards a set-point past full flexion;
        the joint limit ends the free fold at 3 s. To straighten, the set-point goes past
        the open end. The other motors stay open.
        """
        if not 0 <= finger < N_FINGERS:
            raise UserError(f"curl: finger={finger!r} must be 0–{N_FINGERS - 1}")
        self.set_object(spec)
        self.reset(offset_m)
        band = 2 * self.config.saturation_fraction
        close = np.zeros(N_FINGERS)
        close[finger] = 1.0 + band
        opened = np.zeros(N_FINGERS)
        opened[finger] = -band
        return self.run(
            [
                (CURL_SAMPLES, close, True),
                (HOLD_SAMPLES, close, True),
                (STRAIGHTEN_SAMPLES, opened, True),
            ]
        )

    def contact_travel(self) -> FloatArray:
        """Cable travel (fraction) at which each finger first touches a stiff object.

        Found once per hand by closing all fingers on a stiff reference object (K = 1e5
        N/m) and interpolating the travel at the first nonzero touch.
        """
        if self._contact_travel is not None:
            return self._contact_travel
        previous = self.object
        self.set_object(ObjectSpec(name="reference", stiffness_n_per_m=1e5))
        self.reset()
        d = self.data
        d.ctrl[self._motors] = (1.0 + 2 * self.config.saturation_fraction) * self._travel_m
        found = np.full(N_FINGERS, np.nan)
        last = self.travel()
        for _ in range(round(2 * self.config.fold_time_s / self.model.opt.timestep)):
            mujoco.mj_step(self.model, d)
            forces = d.sensordata[self._touch_adr][: N_FINGERS * SENSORS_PER_FINGER]
            touched = forces.reshape(N_FINGERS, SENSORS_PER_FINGER).sum(axis=1) > 0
            now = self.travel()
            new = touched & np.isnan(found)
            found[new] = 0.5 * (now[new] + last[new])
            last = now
            if not np.isnan(found).any():
                break
        if np.isnan(found).any():
            raise UserError("GraspHand: a finger never touches the object; check the geometry")
        self._contact_travel = found
        if previous is not None:
            self.set_object(previous)
        return found

    def actions(self) -> tuple[GraspAction, ...]:
        """The 8 grasp actions: set-points = contact travel + ``SQUEEZE_M[j]`` per motor."""
        contact = self.contact_travel()
        out = []
        for j, squeeze in enumerate(SQUEEZE_M):
            points = np.minimum(contact + squeeze / self._travel_m, 1.0)
            out.append(GraspAction(j, squeeze, tuple(float(p) for p in points)))  # type: ignore[arg-type]
        return tuple(out)

    def grasp(
        self,
        spec: ObjectSpec,
        action: int,
        *,
        offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> RawTrace:
        """A grasp trial: close on the held object with ``action`` for 3 s, release, hold."""
        check_action(action)
        points = np.array(self.actions()[action].setpoints)
        self.set_object(spec)
        self.reset(offset_m)
        return self.run([(CURL_SAMPLES, points, True), (self.config.hold_samples, points, False)])


def check_action(action: object) -> int:
    """The action index as an int; ``UserError`` unless it is 0–7."""
    if isinstance(action, bool) or not isinstance(action, int | np.integer):
        raise UserError(f"grasp action {action!r} must be an integer 0–{N_ACTIONS - 1}")
    if not 0 <= int(action) < N_ACTIONS:
        raise UserError(
            f"grasp action {int(action)} is out of range; allowed are 0–{N_ACTIONS - 1}"
        )
    return int(action)
