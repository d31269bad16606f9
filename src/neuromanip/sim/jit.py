"""``njit``: numba's no-python JIT compiler where numba is installed, else a no-op.

The SMA wire and hand kernels (``sim.sma.wire_kernels``, ``sim.sma.hand_kernels``) are
written as scalar loops over floats so that one code path serves every use; numba compiles
them (cached on disk beside the module, ``cache=True``) to run the 1 kHz thermal model
≥ 200x faster than real time.
Without numba the very same functions run as plain Python (same results, ~1000x slower).
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any, Literal, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_numba: ModuleType | None
try:
    import numba as _numba
except ImportError:  # pragma: no cover - exercised only where numba is absent
    _numba = None
HAVE_NUMBA = _numba is not None


ErrorModel = Literal["python", "numpy"]


def njit(*, cache: bool = True, error_model: ErrorModel = "python") -> Callable[[F], F]:
    """Decorator: ``numba.njit(cache=cache, error_model=error_model)`` (no fast-math: IEEE
    results, the same as the Python code's), or the function unchanged without numba.

    ``error_model="numpy"`` drops the zero-division checks (a division by zero gives inf or
    NaN, as in numpy, instead of raising); for kernels whose divisors are validated
    positive (the SMA wire and hand: every divisor is a checked config value)."""

    def wrap(func: F) -> F:
        if _numba is None:
            return func
        return cast("F", _numba.njit(cache=cache, error_model=error_model)(func))

    return wrap
