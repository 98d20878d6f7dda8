"""First-order recurrences with time-varying coefficients, solved without a per-step loop.

The heading filter (``heading_filter.py``: ``kalman_filter``, ``rts_smoother``) is a scalar
Kalman filter whose gains vary from step to step. Its covariance follows a Möbius
(linear-fractional) recurrence and its state an affine one; both compose associatively, so the
whole sequence is a prefix "product". The sequence is cut into blocks of ``BLOCK`` steps; a
doubling scan (Hillis–Steele) composes the steps inside all blocks at once in ``log2(BLOCK)``
vectorised passes, and the block-to-block carries (one per block) are chained after. The work
is linear in the length. The per-step twins used by the streaming tracker are plain Python and
give the same numbers up to rounding.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# steps per block of the doubling scan: log2(BLOCK) passes inside the blocks against one carry
# per block chained after; between the two costs (benchmarks/tuning.py)
BLOCK = 128


def _block_size(n: int) -> int:
    """Steps per block: ``BLOCK``, or the power of two ≥ n for short sequences."""
    return min(BLOCK, 1 << max(0, n - 1).bit_length())


def _blocks(x: FloatArray, fill: float, size: int) -> FloatArray:
    """``x`` ``(n,)`` padded with ``fill`` (an identity step) and shaped ``(nb, size)``."""
    n = len(x)
    nb = max(1, -(-n // size))
    out = np.full(nb * size, fill, dtype=np.float64)
    out[:n] = x
    return out.reshape(nb, size)


def affine_scan(a: FloatArray, b: FloatArray, x0: float) -> FloatArray:
    """Solve ``x[k] = a[k]·x[k-1] + b[k]`` for ``k = 0..n-1`` with ``x[-1] = x0``.

    Parameters
    ----------
    a, b : (n,) arrays
    x0 : float

    Returns
    -------
    (n,) array
        ``x``.
    """
    n = len(a)
    if n == 0:
        return np.empty(0)
    size = _block_size(n)
    A = _blocks(a, 1.0, size)
    B = _blocks(b, 0.0, size)
    shift = 1
    while shift < size:
        # compose step k with the prefix ending at k - shift: x -> A_k (A_j x + B_j) + B_k
        B[:, shift:] = A[:, shift:] * B[:, :-shift] + B[:, shift:]
        A[:, shift:] = A[:, shift:] * A[:, :-shift]
        shift *= 2
    # state entering each block, chained over the blocks
    start = np.empty(len(A))
    x = x0
    for i in range(len(A)):  # one step per block
        start[i] = x
        x = A[i, -1] * x + B[i, -1]
    return (A * start[:, None] + B).reshape(-1)[:n]


def mobius_scan(
    m11: FloatArray, m12: FloatArray, m21: FloatArray, m22: FloatArray, p0: float
) -> FloatArray:
    """Solve ``p[k] = (m11[k]·p[k-1] + m12[k]) / (m21[k]·p[k-1] + m22[k])`` with ``p[-1] = p0``.

    The 2×2 matrices ``[[m11, m12], [m21, m22]]`` are multiplied as prefix products. The
    coefficients must be ≥ 0 with ``m22 > 0``, as in a Kalman covariance recursion: every
    product then has a lower-right entry ≥ 1 after the previous normalisation, and dividing by
    it at each pass keeps long sequences from overflowing or underflowing.
    """
    n = len(m11)
    if n == 0:
        return np.empty(0)
    size = _block_size(n)
    d = np.asarray(m22, dtype=np.float64)
    # matrices with lower-right entry 1: [[a, b], [c, 1]]
    M = [_blocks(m / d, fill, size) for m, fill in ((m11, 1.0), (m12, 0.0), (m21, 0.0))]
    shift = 1
    while shift < size:
        a1, b1, c1 = (m[:, shift:] for m in M)
        a2, b2, c2 = (m[:, :-shift] for m in M)
        # [[a1, b1], [c1, 1]] @ [[a2, b2], [c2, 1]], divided by its lower-right entry
        inv = 1.0 / (c1 * b2 + 1.0)
        a = (a1 * a2 + b1 * c2) * inv
        b = (a1 * b2 + b1) * inv
        c = (c1 * a2 + c2) * inv
        M[0][:, shift:], M[1][:, shift:], M[2][:, shift:] = a, b, c
        shift *= 2
    A, B, C = M
    start = np.empty(len(A))
    p = p0
    for i in range(len(start)):  # one step per block
        start[i] = p
        p = (A[i, -1] * p + B[i, -1]) / (C[i, -1] * p + 1.0)
    s = start[:, None]
    return ((A * s + B) / (C * s + 1.0)).reshape(-1)[:n]
