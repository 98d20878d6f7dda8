"""Validation of what enters the library: one place, one-line messages naming the argument."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def vectors(
    value: ArrayLike,
    name: str,
    unit: str = "",
    allow_nan: bool = False,
    allow_all_nan: bool = False,
) -> FloatArray:
    """``value`` as a float64 ``(N, 3)`` array of numbers.

    NaN marks a missing sample (a dropout) and is accepted with ``allow_nan``; an infinite
    value is never a measurement. A whole recording of NaN is refused unless
    ``allow_all_nan`` (a chunk of a stream may fall entirely into a dropout).

    Raises
    ------
    ValueError
        ``"<name>: ..."`` when the shape is not ``(N, 3)``, the values are not numbers, N is 0,
        a value is infinite, or (unless ``allow_nan``) a value is NaN.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be an (N, 3) array of numbers{_unit(unit)}") from None
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: must have shape (N, 3){_unit(unit)}, got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: has no samples")
    if np.isfinite(arr.sum()):  # the usual case, checked by one sum (NaN and ±inf propagate)
        return np.ascontiguousarray(arr)
    _refuse_infinite_rows(arr, name)
    nan = np.isnan(arr).any(axis=1)
    if nan.all() and not allow_all_nan:
        raise ValueError(f"{name}: every sample is NaN ({len(arr)} samples)")
    if not allow_nan:
        if nan.any():
            raise ValueError(
                f"{name}: {int(nan.sum())} sample(s) are NaN (first at index {int(np.argmax(nan))})"
            )
    return np.ascontiguousarray(arr)


def rows(value: ArrayLike, width: int, name: str, unit: str = "") -> FloatArray:
    """``value`` as a float64 ``(n, width)`` array; one row may be given as ``(width,)``.

    NaN marks a missing sample (kept, skipped later); an infinite value is refused.
    """
    in_unit = f" in {unit}" if unit else ""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be an (n, {width}) array of numbers{in_unit}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name}: must have shape (n, {width}){in_unit}, got {arr.shape}")
    _refuse_infinite_rows(arr, name)
    return arr


def _refuse_infinite_rows(arr: FloatArray, name: str) -> None:
    """An infinite value is never a measurement (a missing sample is NaN): refuse it."""
    inf = np.isinf(arr).any(axis=1)
    if inf.any():
        raise ValueError(
            f"{name}: {int(inf.sum())} sample(s) are infinite (first at index "
            f"{int(np.argmax(inf))}); mark missing samples with NaN"
        )


def finite_rows_sum(arr: FloatArray) -> FloatArray:
    """Row sums ``(N,)`` of ``arr`` ``(N, K)``, by one matrix product: finite exactly where the
    row is (NaN and ±inf propagate; finite values large enough to overflow do not occur in
    sensor data)."""
    return arr @ np.ones(arr.shape[1])


def _unit_vector(value: ArrayLike, size: int, what: str, name: str, norm: str) -> FloatArray:
    """``value`` as ``size`` finite float64 numbers scaled to unit norm (messages name ``name``,
    ``what`` it must be and the word for its ``norm``)."""
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be {what}, got {value!r}") from None
    if v.shape != (size,):
        raise ValueError(f"{name}: must be {what}, got {v.size}: {v.tolist()}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: must be finite, got {v.tolist()}")
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise ValueError(f"{name}: has zero {norm}")
    return v / n


def quaternion(value: ArrayLike, name: str) -> FloatArray:
    """``value`` as a unit float64 quaternion ``(4,)`` (w, x, y, z).

    Raises
    ------
    ValueError
        Naming ``name``, when the value is not four finite numbers or has zero norm.
    """
    return _unit_vector(value, 4, "a quaternion of four numbers (w, x, y, z)", name, "norm")


def unit_axis(axis: ArrayLike, name: str = "axis") -> FloatArray:
    """``axis`` as a unit float64 vector ``(3,)``.

    Raises
    ------
    ValueError
        Naming ``name``, when the axis is not three finite numbers or has zero length.
    """
    return _unit_vector(axis, 3, "three numbers", name, "length")


def rate(value: object, name: str = "rate") -> float:
    """``value`` as a positive, finite sampling rate in Hz."""
    try:
        r = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number in Hz, got {value!r}") from None
    if not math.isfinite(r) or r <= 0:
        raise ValueError(f"{name}: must be positive and finite (Hz), got {value!r}")
    return r


def same_length(arrays: dict[str, FloatArray]) -> int:
    """The common number of samples of ``arrays``; ``ValueError`` naming them if they differ."""
    lengths = {k: len(v) for k, v in arrays.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ValueError(f"unequal numbers of samples: {listed}")
    return next(iter(lengths.values()))


def _unit(unit: str) -> str:
    return f" in {unit}" if unit else ""


SAMPLE_NAMES = ("gyr1", "acc1", "gyr2", "acc2")  # the four vectors of one sample of a pair


def one_sample(*samples: FloatArray) -> None:
    """Refuse one sample of a pair (``gyr1, acc1, gyr2, acc2``) unless each is 3 numbers.

    Raises
    ------
    ValueError
        Naming the vector and its shape.
    """
    for name, x in zip(SAMPLE_NAMES, samples, strict=True):
        if x.shape != (3,):
            raise ValueError(f"{name}: one sample must be 3 numbers, got shape {x.shape}")


def no_infinite(*samples: FloatArray) -> None:
    """Refuse one sample of a pair (``gyr1, acc1, gyr2, acc2``) with an infinite value (a
    missing sample is NaN, not ±inf).

    Raises
    ------
    ValueError
        Naming the vector and its values.
    """
    for name, x in zip(SAMPLE_NAMES, samples, strict=True):
        if np.isinf(x).any():
            raise ValueError(f"{name}: infinite value {x.tolist()}; mark missing samples with NaN")
