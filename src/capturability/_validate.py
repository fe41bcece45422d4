"""Validation helpers used at the API edge (pint style: check early, name the parameter)."""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidParameterError, InvalidTypeError, LimitError, NonFiniteError, OutOfRangeError, ShapeError

FloatArray = NDArray[np.float64]


#: The input-type rule of the whole library: a *number* is a Python ``int`` or ``float`` or a
#: NumPy integer/floating scalar (``bool`` is not a number); an *array* is a number or a
#: (nested) sequence / NumPy array of numbers. Strings (even ``"0.95"``), ``None`` where a value
#: is required, dicts, booleans and other objects raise :class:`~capturability.errors.InvalidTypeError`.
_NUMERIC_KINDS = "iuf"


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__}: {text}"


def scalar(name: str, value: Any, *, unit: str = "", positive: bool = False,
           nonnegative: bool = False, allow_inf: bool = False) -> float:
    """Return ``value`` as a finite float, or raise a typed error naming ``name``.

    Accepts numbers only (see the module's input-type rule): ``int``, ``float``, NumPy
    integer and floating scalars and 0-d numeric arrays; ``bool``, strings and ``None`` raise
    :class:`InvalidTypeError`. An integer too large for a float raises :class:`OutOfRangeError`.
    """
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in _NUMERIC_KINDS:
        value = value.item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Real, np.floating, np.integer)):
        raise InvalidTypeError(name, f"{name} must be a real number (got {_describe(value)})")
    try:
        v = float(value)
    except OverflowError as exc:
        digits = len(str(abs(int(value))))  # type: ignore[arg-type]
        raise OutOfRangeError(name, f"{name} must be finite and within the float range (got an integer of {digits} digits)") from exc
    u = f" {unit}" if unit else ""
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise NonFiniteError(name, f"{name} must be finite (got {v}{u})")
    if positive and not v > 0:
        raise InvalidParameterError(name, f"{name} must be > 0 (got {v}{u})")
    if nonnegative and not v >= 0:
        raise InvalidParameterError(name, f"{name} must be >= 0 (got {v}{u})")
    return v


def integer(name: str, value: Any, *, minimum: int = 0, maximum: int | None = None, what: str = "") -> int:
    """Return ``value`` as an ``int`` in ``[minimum, maximum]``, or raise a typed error naming ``name``.

    Integral floats (``3.0``) are accepted; ``bool`` is not. Above ``maximum`` raises
    :class:`LimitError` (a limit on the work asked for) whose message states the limit.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidTypeError(name, f"{name} must be an integer >= {minimum} (got {_describe(value)})")
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value) or not float(value).is_integer():
            raise InvalidParameterError(name, f"{name} must be an integer >= {minimum} (got {value})")
        value = int(value)
    n = int(value)
    if n < minimum:
        raise InvalidParameterError(name, f"{name} must be an integer >= {minimum} (got {n})")
    if maximum is not None and n > maximum:
        shown = str(n) if len(str(n)) <= 20 else f"an integer of {len(str(n))} digits"
        raise LimitError(name, f"{name} must be <= {maximum}{' ' + what if what else ''} (got {shown}): "
                               "larger requests are refused rather than left to run out of time or memory", maximum)
    return n


def array(name: str, value: Any, *, last: int | None = None, unit: str = "",
          nonnegative: bool = False, ndim_min: int = 0) -> FloatArray:
    """Return ``value`` as a finite float array; ``last`` fixes the size of the last axis.

    Accepts numbers and (nested) sequences or arrays of numbers (the module's input-type
    rule); strings, ``None``, dicts, booleans and ragged nestings raise :class:`InvalidTypeError`.
    """
    if value is None or isinstance(value, (str, bytes, dict, set, frozenset, bool, np.bool_)):
        raise InvalidTypeError(name, f"{name} must be a number or an array of real numbers (got {_describe(value)})")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InvalidTypeError(name, f"{name} must be an array of real numbers (got {_describe(value)})") from exc
    if raw.dtype.kind == "O":
        if not all(isinstance(x, (Real, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_)) for x in raw.flat):
            raise InvalidTypeError(name, f"{name} must be an array of real numbers (got {_describe(value)})")
        try:
            arr = raw.astype(float)
        except OverflowError as exc:
            raise OutOfRangeError(name, f"{name} must be finite and within the float range (an integer is too large)") from exc
    elif raw.dtype.kind in _NUMERIC_KINDS:
        arr = raw.astype(float)
    else:
        raise InvalidTypeError(name, f"{name} must be an array of real numbers (got {_describe(value)}, dtype {raw.dtype})")
    if last is not None and (arr.ndim < 1 or arr.shape[-1] != last):
        raise ShapeError(name, f"{name} must have shape (..., {last}) (got shape {arr.shape})")
    if arr.ndim < ndim_min:
        raise ShapeError(name, f"{name} must have at least {ndim_min} dimensions (got shape {arr.shape})")
    if not all_finite(arr):
        raise NonFiniteError(name, f"{name} must be finite everywhere (got NaN or inf{' in ' + unit if unit else ''})")
    if nonnegative and arr.size and not arr.min() >= 0:
        raise InvalidParameterError(name, f"{name} must be >= 0 (got min {arr.min()}{' ' + unit if unit else ''})")
    return arr


def all_finite(arr: FloatArray) -> bool:
    """Whether every entry of a float array is finite.

    A sum is finite only if every term is (NaN and inf propagate), and it needs no temporary
    array (the check of a 10^6-state batch costs a fraction of the kernel that follows); only
    when the sum overflows (finite entries of some 1e305) is each entry tested.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        total = float(np.add.reduce(arr, axis=None))
    return math.isfinite(total) or bool(np.all(np.isfinite(arr)))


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
