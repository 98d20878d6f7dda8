"""What the live tracker says once while it runs: whether the given axes fit the motion (the
twin of ``notes.axes_fit``), and a two-axis joint's angle between the axes taken over,
contradicted, or estimated too far from the given one (:func:`angle_note`).

Offline (and ``track(causal=True)``) the median constraint residual of the whole recording
says whether the axes the user gave fit the joint (:func:`magfree.tracking.notes.axes_fit`).
Live there is no whole recording: :class:`FitWatch` keeps a histogram of ``|residual|``
(``BIN_DEG`` bins, fixed memory) of the outputs so far and checks its median every
``EVERY_SECONDS`` of output, the first time after ``FIRST_SECONDS``; above the limit (the
hinge's ``Settings.axes.max_hinge_residual_deg``, at most 4° for a two-axis joint,
:func:`magfree.tracking.notes.fit_limit`) it says so once, with the time. The checks fall at
counts of finite outputs, so sample by sample and chunk by chunk they fall on the same sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..stages.heading_two_axis import CausalTwoAxisHeading
from . import notes

FloatArray = NDArray[np.float64]

BIN_DEG = 0.1  # histogram bin of |residual|, deg (the limits are 4° and 12°)
BINS = 600  # to 60° (larger in the last bin)
FIRST_SECONDS = 30.0  # the first check after this much output, s
EVERY_SECONDS = 10.0  # then every this much, s
_PER_BIN = 180.0 / math.pi / BIN_DEG  # rad to bins


class FitWatch:
    """The median ``|residual|`` of the outputs so far, checked at intervals; said once.

    Parameters
    ----------
    rate : float
        Sampling rate, Hz.
    limit_deg : float
        The median above which the axes do not fit (:func:`magfree.tracking.notes.fit_limit`).
    what : str
        The axes' name in the message ("hinge axes", "joint axes").

    Attributes
    ----------
    message : str
        The note, once said ('' before).
    """

    def __init__(self, rate: float, limit_deg: float, what: str) -> None:
        self.rate = rate
        self.limit_deg = limit_deg
        self.what = what
        self.message = ""
        self._hist = np.zeros(BINS, dtype=np.int64)
        self._pending: list[int] = []  # bins of add_one's residuals not in _hist yet
        self._count = 0  # finite outputs so far
        self._next = max(1, round(FIRST_SECONDS * rate))
        self._every = max(1, round(EVERY_SECONDS * rate))

    def add_one(self, residual: float, n: int) -> str:
        """One output's residual (rad; NaN: none) at sample count ``n``; the note when it is
        said now, else ''."""
        if residual != residual or self.message:
            return ""
        self._pending.append(min(BINS - 1, int(abs(residual) * _PER_BIN)))  # cheaper than +=
        self._count += 1
        return self._check(n) if self._count == self._next else ""

    def add(self, residual: FloatArray, n0: int) -> str:
        """The residuals ``(m,)`` of samples ``n0 + 1 ... n0 + m`` (rad; NaN: none); as
        :meth:`add_one` for each, at once."""
        if self.message:
            return ""
        idx = np.flatnonzero(np.isfinite(residual))
        scaled = np.abs(residual[idx]) * _PER_BIN
        bins = np.minimum(BINS - 1, scaled.astype(int))
        done = 0
        while self._count + len(idx) - done >= self._next:  # a check falls in this chunk
            k = done + self._next - self._count  # finite outputs up to and with the check's
            self._hist += np.bincount(bins[done:k], minlength=BINS)
            self._count, done = self._next, k
            said = self._check(n0 + int(idx[k - 1]) + 1)
            if said:
                return said
        self._hist += np.bincount(bins[done:], minlength=BINS)
        self._count += len(idx) - done
        return ""

    def _check(self, n: int) -> str:
        self._next += self._every
        if self._pending:
            self._hist += np.bincount(self._pending, minlength=BINS)
            self._pending = []
        cum = np.cumsum(self._hist)
        median = (int(np.searchsorted(cum, 0.5 * cum[-1])) + 0.5) * BIN_DEG
        if median <= self.limit_deg:
            return ""
        note = notes.fit_message(median, self.limit_deg, self.what)
        self.message = f"{note} (the median of the output up to t = {n / self.rate:.1f} s)"
        return self.message


def angle_note(heading: object) -> str | None:
    """What a two-axis joint's causal angle estimate has to say when it has news
    (``CausalAngle.news``): taken over (when, the estimate), contradicted by the motion (the
    output is not to be trusted), or identified but too far from the given angle (kept, with
    the estimate); None without news, or for a hinge."""
    if not isinstance(heading, CausalTwoAxisHeading) or heading.angle is None:
        return None
    if not heading.angle.news:
        return None
    a = heading.angle.angle
    if a.contradicted:
        return f"{a.refusal().removesuffix('; no output')}: the output is not to be trusted"
    return a.message()
