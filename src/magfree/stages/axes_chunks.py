"""The samples the axis estimate keeps: decimated rows of both sensors, packed into chunks.

A row holds ``q1 (4), q2 (4), gyr1, acc1, gyr2, acc2 (3 each)``: the two 6D orientations and
the raw signals of one (decimated) sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import quat

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_NCOL = 20  # q1(4) q2(4) gyr1 acc1 gyr2 acc2 (3 each)
_RAW_BUFFER = 256  # raw samples update() buffers before passing them on (rounded to blocks)
_NAN4 = np.full(4, np.nan)
_FEW = 10  # decimation blocks shorter than this are averaged in a loop over the block
_Q1, _Q2 = slice(0, 4), slice(4, 8)
_G1, _A1, _G2, _A2 = slice(8, 11), slice(11, 14), slice(14, 17), slice(17, 20)


@dataclass(frozen=True)
class _Chunk:
    """Decimated samples ``data (L, 20)`` of one chunk, their indices, order and score."""

    data: FloatArray
    index: IntArray
    seq: int
    score: float

    @classmethod
    def make(cls, data: FloatArray, index: IntArray, seq: int) -> _Chunk:
        data = data.copy()
        return cls(data, index.copy(), seq, chunk_scores(data[None])[0])


def chunk_scores(blocks: FloatArray) -> list[float]:
    """The tilt variation of chunks ``(K, L, 20)``: 1 − |mean vertical| in each sensor frame,
    summed over the two (0 when the tilt is constant)."""
    means = [_vertical(blocks[:, :, q]).mean(axis=1) for q in (_Q1, _Q2)]
    return [
        0.0
        + (1.0 - float(np.linalg.norm(means[0][k])))
        + (1.0 - float(np.linalg.norm(means[1][k])))
        for k in range(len(blocks))
    ]


def _decimate(rows: FloatArray, d: int) -> FloatArray:
    """Block means of ``(m·d, 20)`` raw rows: ``(m, 20)``; a block with a NaN gives NaN
    (``d = 1``: ``rows`` themselves, which the estimator only reads)."""
    if d == 1:
        return rows
    m = len(rows) // d
    blocks = rows[: m * d].reshape(m, d, _NCOL)
    if d >= _FEW:
        out = blocks.mean(axis=1)
        for sl in (_Q1, _Q2):
            out[:, sl] = quat.mean_blocks(rows[: m * d, sl], d)
        return out
    # a few samples a block: the same sums and products as above, in the same order, summed
    # over the block in a loop (numpy's reductions over a short axis cost more)
    out = blocks[:, 0] + blocks[:, 1]
    for i in range(2, d):
        out += blocks[:, i]
    out /= d
    q = blocks[:, :, :8].reshape(m, d, 2, 4)  # q1, q2 of each sample
    first = q[:, 0]
    s = first.copy()
    for i in range(1, d):  # each into the hemisphere of the block's first (quat.mean_blocks)
        qi = q[:, i]
        s += np.where(((qi * first).sum(axis=-1) < 0.0)[..., None], -qi, qi)
    out[:, :8] = (s / np.sqrt((s * s).sum(axis=-1, keepdims=True))).reshape(m, 8)
    return out


def _vertical(q: FloatArray) -> FloatArray:
    """The vertical (z of E) in the sensor frame for ``q = q_E_S``: third row of ``R_E_S``."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3,))  # filled by columns: np.stack's values, less overhead
    out[..., 0] = 2.0 * (x * z - w * y)
    out[..., 1] = 2.0 * (y * z + w * x)
    out[..., 2] = 1.0 - 2.0 * (x * x + y * y)
    return out
