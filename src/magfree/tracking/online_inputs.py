"""The input rule of :class:`magfree.HingeTracker` applied to one sample or one chunk.

What the tracker's :class:`~magfree.inputs.stream_watch.StreamWatch` (``HingeTracker.screen``)
judges, before the flow: the values checked (shapes, units named in the error), the first
seconds handed to the watch while it still judges them (units, dead sensors, pairing), and
the samples no real IMU gives turned into dropouts — beyond any real IMU's full scale
(:data:`magfree.inputs.plausibility.FULL_SCALE`), and the repeats of a frozen run once it has
lasted 0.25 s. Per sample in plain floats (:func:`sample`, :func:`usable`), per chunk
vectorised (:func:`chunk`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..inputs import plausibility, validate
from ..inputs.stream_watch import StreamWatch

FloatArray = NDArray[np.float64]
Four = tuple[FloatArray, FloatArray, FloatArray, FloatArray]

_NAN3 = np.full(3, np.nan)
_GYR_FULL_SCALE = plausibility.FULL_SCALE["gyr"]
_ACC_FULL_SCALE = plausibility.FULL_SCALE["acc"]


def sample(
    screen: StreamWatch, gyr1: ArrayLike, acc1: ArrayLike, gyr2: ArrayLike, acc2: ArrayLike
) -> Four:
    """One sample of each sensor, checked, as ``(3,)`` float arrays (rad/s, m/s²): a sensor's
    repeats of a frozen run are NaN (a dropout)."""
    f64 = np.float64
    # contiguous: VQF's step takes no strided row (a row of a Fortran-ordered array,
    # e.g. pandas' .values, is one)
    g1 = np.ascontiguousarray(gyr1, f64)
    a1 = np.ascontiguousarray(acc1, f64)
    g2 = np.ascontiguousarray(gyr2, f64)
    a2 = np.ascontiguousarray(acc2, f64)
    if not (g1.shape == a1.shape == g2.shape == a2.shape == (3,)):
        validate.one_sample(g1, a1, g2, a2)
    if screen.pending:
        screen.add(g1, a1, g2, a2)
    if screen.inputs:  # the repeats of a frozen run that has lasted 0.25 s: dropouts
        if screen.frozen_one(1, g1, a1):
            g1 = a1 = _NAN3
        if screen.frozen_one(2, g2, a2):
            g2 = a2 = _NAN3
    return g1, a1, g2, a2


def usable(
    screen: StreamWatch, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
) -> tuple[bool, bool]:
    """Whether each sensor's sample ``(3,)`` (from :func:`sample`) is one to track with: all
    finite and within full scale; ``ValueError`` for an infinite value."""
    # one sum of a sensor's 6 values is finite only if all are (NaN and ±inf propagate)
    l1, m1, l2, m2 = g1.tolist(), a1.tolist(), g2.tolist(), a2.tolist()
    ok1 = math.isfinite(sum(l1) + sum(m1))
    ok2 = math.isfinite(sum(l2) + sum(m2))
    if not (ok1 and ok2):
        validate.no_infinite(g1, a1, g2, a2)
    if ok1 and (max(map(abs, l1)) > _GYR_FULL_SCALE or max(map(abs, m1)) > _ACC_FULL_SCALE):
        ok1 = not screen.beyond_full_scale(g1[None], a1[None])[0]  # a dropout
    if ok2 and (max(map(abs, l2)) > _GYR_FULL_SCALE or max(map(abs, m2)) > _ACC_FULL_SCALE):
        ok2 = not screen.beyond_full_scale(g2[None], a2[None])[0]
    return ok1, ok2


def chunk(
    screen: StreamWatch, gyr1: ArrayLike, acc1: ArrayLike, gyr2: ArrayLike, acc2: ArrayLike
) -> Four:
    """``n`` samples of each sensor, checked (equal lengths), as ``(n, 3)`` float arrays: rows
    beyond full scale and a frozen run's repeats NaN (dropouts)."""
    arrays = {
        "gyr1": validate.vectors(gyr1, "gyr1", "rad/s", allow_nan=True, allow_all_nan=True),
        "acc1": validate.vectors(acc1, "acc1", "m/s²", allow_nan=True, allow_all_nan=True),
        "gyr2": validate.vectors(gyr2, "gyr2", "rad/s", allow_nan=True, allow_all_nan=True),
        "acc2": validate.vectors(acc2, "acc2", "m/s²", allow_nan=True, allow_all_nan=True),
    }
    validate.same_length(arrays)
    g1, a1, g2, a2 = arrays.values()
    if screen.pending:
        screen.add(g1, a1, g2, a2)
    # samples beyond any real IMU's full scale, and frozen runs: dropouts
    bad1 = screen.beyond_full_scale(g1, a1)
    bad2 = screen.beyond_full_scale(g2, a2)
    if screen.inputs:
        bad1 |= screen.frozen(1, g1, a1)
        bad2 |= screen.frozen(2, g2, a2)
    g1, a1 = plausibility.as_dropouts(g1, a1, bad1)
    g2, a2 = plausibility.as_dropouts(g2, a2, bad2)
    return g1, a1, g2, a2
