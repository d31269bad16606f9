"""What every SMA-hand controller needs to know about its actuators: the batch and count,
the joint limits and the names — set up and checked once here (``PWMController``,
``PIDController``) — and the checks of measured angles and references."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neuromanip.errors import UserError

FloatArray = NDArray[np.float64]


class ActuatorSetup(NamedTuple):
    """A controller's actuators: ``shape`` = (batch, n_actuators), ``limits_rad``
    (n_actuators, 2) lower/upper joint limit, ``names`` one per actuator."""

    shape: tuple[int, int]
    limits_rad: FloatArray
    names: tuple[str, ...]


def actuator_setup(
    batch: int,
    n_actuators: int,
    limits_rad: ArrayLike | None,
    actuator_names: Sequence[str] | None,
    *,
    default_upper_rad: float,
) -> ActuatorSetup:
    """Check ``batch`` and ``n_actuators`` (positive integers) and resolve the limits
    (default [0, ``default_upper_rad``] for every actuator) and the names (default
    ``actuator0``, ``actuator1``, …); a wrong value raises ``UserError`` naming it."""
    if not (isinstance(batch, int) and batch >= 1):
        raise UserError(f"batch={batch!r} must be a positive integer")
    if not (isinstance(n_actuators, int) and n_actuators >= 1):
        raise UserError(f"n_actuators={n_actuators!r} must be a positive integer")
    lim = (
        np.array([[0.0, default_upper_rad]] * n_actuators)
        if limits_rad is None
        else np.asarray(limits_rad, dtype=np.float64)
    )
    if lim.shape != (n_actuators, 2):
        raise UserError(f"limits_rad must have shape ({n_actuators}, 2), got {lim.shape}")
    names = (
        tuple(actuator_names)
        if actuator_names
        else tuple(f"actuator{a}" for a in range(n_actuators))
    )
    if len(names) != n_actuators:
        raise UserError(f"actuator_names has {len(names)} names for {n_actuators} actuators")
    return ActuatorSetup((batch, n_actuators), lim, names)


def check_angles(name: str, value: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    """``value`` broadcast to ``shape`` as float (a copy); NaN or infinite entries raise
    ``UserError``."""
    if type(value) is np.ndarray and value.shape == shape and value.dtype == np.float64:
        if not bool(np.isfinite(value).all()):
            raise UserError(f"{name} contains NaN or infinite values")
        return value.copy()
    arr = np.asarray(value, dtype=np.float64)
    try:
        arr = np.broadcast_to(arr, shape)
    except ValueError:
        raise UserError(f"{name} must broadcast to shape {shape}, got {arr.shape}") from None
    if not bool(np.isfinite(arr).all()):
        raise UserError(f"{name} contains NaN or infinite values")
    return np.array(arr)


def check_reference(
    reference_rad: ArrayLike, limits_rad: FloatArray, shape: tuple[int, int], names: Sequence[str]
) -> FloatArray:
    """References inside each actuator's joint limits, else ``UserError`` naming it."""
    ref = check_angles("reference", reference_rad, shape)
    lo, hi = limits_rad[:, 0], limits_rad[:, 1]
    ok = (ref >= lo) & (ref <= hi)
    if not bool(ok.all()):
        b, a = np.argwhere(~ok)[0]
        raise UserError(
            f"reference {math.degrees(float(ref[b, a])):.6g} deg for actuator {names[a]!r} is "
            f"outside its joint limits [{math.degrees(lo[a]):.6g}, {math.degrees(hi[a]):.6g}] deg"
        )
    return ref
