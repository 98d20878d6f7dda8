"""One sign for the relative orientation across samples and calls.

``q`` and ``-q`` are the same rotation; a tracker's output continues the sign of its last finite
output (the first output with ``w ≥ 0``), sample by sample and chunk by chunk alike, so that
the quaternion components can be plotted and filtered. Where a sensor's filter starts anew
(after a long dropout) the heading does too: :func:`stretches` cuts a chunk there.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from .. import quat
from ..inputs import dropouts

FloatArray = NDArray[np.float64]
Quat = tuple[float, float, float, float]


class SignContinuity:
    """The sign of the last finite output, and outputs made to continue it."""

    def __init__(self) -> None:
        self._last: Quat = (1.0, 0.0, 0.0, 0.0)  # last finite output
        self._started = False

    def one(self, q: Quat) -> Quat:
        """``q`` (w, x, y, z; finite) or ``-q``, whichever continues the last output."""
        lw, lx, ly, lz = self._last
        if self._started and q[0] * lw + q[1] * lx + q[2] * ly + q[3] * lz < 0:
            q = (-q[0], -q[1], -q[2], -q[3])
        elif not self._started and q[0] < 0:
            q = (-q[0], -q[1], -q[2], -q[3])
        self._started = True
        self._last = q
        return q

    def chunk(self, q_rel: FloatArray) -> FloatArray:
        """Signs of ``q_rel`` ``(n, 4)`` that continue the last output, in place.

        Rows that are not finite (dropouts, no estimate yet) are passed over: each run of
        finite rows continues the run before it.
        """
        finite = np.isfinite(q_rel[:, 0])
        if finite.all():
            runs: list[tuple[int, int]] = [(0, len(q_rel))]
        else:
            starts, stops = dropouts.runs(finite)
            runs = list(zip(starts.tolist(), stops.tolist(), strict=True))
        for a, b in runs:  # one step per run of finite rows: usually one
            part = q_rel[a:b]
            anchor = np.array(self._last) if self._started else quat.positive_w(part[0])
            flip = quat.sign_flips(part, anchor)
            if flip is not None:
                part[flip] = -part[flip]  # q_rel is the caller's own array
            self._started = True
            self._last = tuple(q_rel[b - 1].tolist())
        return q_rel


def stretches(resets: NDArray[np.bool_]) -> Iterator[tuple[int, int, bool]]:
    """The stretches ``[a, b)`` of a chunk between the samples where either sensor's filter
    started anew (``resets`` ``(n,)``; usually one stretch), each with whether the heading
    starts anew at ``a``."""
    cuts = [0, *np.flatnonzero(resets).tolist(), len(resets)]
    for a, b in itertools.pairwise(cuts):
        if b > a:
            yield a, b, bool(a > 0 or resets[0])
