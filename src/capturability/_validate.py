"""Validation helpers used at the API edge (pint style: check early, name the parameter)."""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError, InvalidTypeError, NonFiniteError, ShapeError

FloatArray = NDArray[np.float64]


def scalar(name: str, value: Any, *, unit: str = "", positive: bool = False,
           nonnegative: bool = False, allow_inf: bool = False) -> float:
    """Return ``value`` as a finite float, or raise a typed error naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        if isinstance(value, np.ndarray) and value.shape == ():
            value = value.item()
            if isinstance(value, bool) or not isinstance(value, Real):
                raise InvalidTypeError(name, f"{name} must be a real number (got {type(value).__name__})")
        else:
            raise InvalidTypeError(name, f"{name} must be a real number (got {type(value).__name__}: {value!r})")
    v = float(value)
    u = f" {unit}" if unit else ""
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise NonFiniteError(name, f"{name} must be finite (got {v}{u})")
    if positive and not v > 0:
        raise InvalidParameterError(name, f"{name} must be > 0 (got {v}{u})")
    if nonnegative and not v >= 0:
        raise InvalidParameterError(name, f"{name} must be >= 0 (got {v}{u})")
    return v


def array(name: str, value: Any, *, last: int | None = None, unit: str = "",
          nonnegative: bool = False, ndim_min: int = 0) -> FloatArray:
    """Return ``value`` as a finite float array; ``last`` fixes the size of the last axis."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidTypeError(name, f"{name} must be an array of real numbers (got {value!r})") from exc
    if last is not None and (arr.ndim < 1 or arr.shape[-1] != last):
        raise ShapeError(name, f"{name} must have shape (..., {last}) (got shape {arr.shape})")
    if arr.ndim < ndim_min:
        raise ShapeError(name, f"{name} must have at least {ndim_min} dimensions (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, f"{name} must be finite everywhere (got NaN or inf{' in ' + unit if unit else ''})")
    if nonnegative and np.any(arr < 0):
        raise InvalidParameterError(name, f"{name} must be >= 0 (got min {arr.min()}{' ' + unit if unit else ''})")
    return arr


def broadcast(**arrays: tuple[FloatArray, int]) -> tuple[tuple[int, ...], dict[str, FloatArray]]:
    """Broadcast named arrays; each entry is ``(array, core_ndim)``.

    Returns the common batch shape and the arrays broadcast to ``batch + core``.
    """
    batches = {k: a.shape[: a.ndim - c] for k, (a, c) in arrays.items()}
    try:
        shape = np.broadcast_shapes(*batches.values())
    except ValueError as exc:
        desc = ", ".join(f"{k}{s}" for k, s in batches.items())
        raise ShapeError(next(iter(arrays)), f"batch shapes do not broadcast: {desc}") from exc
    out = {k: np.broadcast_to(a, shape + a.shape[a.ndim - c:]) for k, (a, c) in arrays.items()}
    return shape, out
