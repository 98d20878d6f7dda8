"""The cost (A1) of the hinge-axis estimation from per-chunk moments: the refinement's fits
without a pass over the samples per step (:mod:`magfree.stages.axes_refine`).

With ``a = R1 j1`` and ``b = R2 j2`` (``R1 = R_E1_S1``, ``R2 = R_E2_S2`` of each sample) every
sum over a chunk's samples that (A1) and its Gauss-Newton linearization need is bilinear in the
axes: ``Σ a_h · conj(b_h) = j1ᵀ (M_P + i M_K) j2`` and ``Σ a_z b_z = j1ᵀ M_E j2`` with the
chunk's 3×3 moments ``M_P = Σ R1ᵀ P R2``, ``M_K = Σ R1ᵀ K R2``, ``M_E = Σ R1ᵀ E R2``
(``P = diag(1, 1, 0)``, ``E = diag(0, 0, 1)``, ``K`` the derivative of ``R_z`` at 0). The
Jacobian products follow from these and from ``Σ R1ᵀ R1``, ``Σ R2ᵀ R2``, ``Σ R2ᵀ P R2``,
``Σ R2ᵀ K R2``; the slow part of the residual from the sums of ``R1`` and ``R2`` over its 1-s
sub-blocks. The moments are made once (one pass over the samples); a cost or a linearization
then costs ``O(chunks)``, and a part of the chunks (the quarter check) is their subset — the
same quantities as :class:`~magfree.stages.axes_problem._Problem` computes sample by sample,
up to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import quat
from .axes_chunks import _Q1, _Q2, _Chunk
from .axes_problem import _Linearization, _Problem, _Refine, _tangent_basis, eliminated

FloatArray = NDArray[np.float64]

_EMPTY3 = np.empty((0, 3))


@dataclass(frozen=True)
class ChunkParts:
    """A chunk's part of the problem: ``R_E1_S1``, ``R_E2_S2`` of its samples ``(L, 3, 3)``,
    its moments ``(7, 3, 3)`` (``M_P, M_K, M_E, Σ R1ᵀR1, Σ R2ᵀR2, Σ R2ᵀPR2, Σ R2ᵀKR2``) and
    the sums of ``R1``, ``R2`` over its 1-s sub-blocks ``(B, 3, 3)`` each and their lengths
    ``(B,)``."""

    R1: FloatArray
    R2: FloatArray
    moments: FloatArray
    sub1: FloatArray
    sub2: FloatArray
    counts: FloatArray


def chunk_parts(chunks: list[_Chunk], sub: int) -> list[ChunkParts]:
    """The parts of ``chunks``, their sub-blocks ``sub`` samples long (``_Problem``'s)."""
    data = np.concatenate([c.data for c in chunks])
    R1, R2 = quat.to_matrix(data[:, _Q1]), quat.to_matrix(data[:, _Q2])
    X = np.concatenate((R1.reshape(-1, 9), R2.reshape(-1, 9)), axis=1)
    lengths = [len(c.data) for c in chunks]
    ends = np.cumsum(lengths)
    starts = ends - lengths
    g = np.stack([X[a:b].T @ X[a:b] for a, b in zip(starts, ends, strict=True)])

    def block(r: int, s: int) -> FloatArray:  # Σ (row r of R_k)ᵀ (row s of R_l), (K, 3, 3)
        return g[:, r : r + 3, s : s + 3]

    x1, y1, z1, x2, y2, z2 = 0, 3, 6, 9, 12, 15  # the rows' columns in X
    moments = np.stack(
        (
            block(x1, x2) + block(y1, y2),  # M_P
            block(y1, x2) - block(x1, y2),  # M_K
            block(z1, z2),  # M_E
            block(x1, x1) + block(y1, y1) + block(z1, z1),  # Σ R1ᵀ R1
            block(x2, x2) + block(y2, y2) + block(z2, z2),  # Σ R2ᵀ R2
            block(x2, x2) + block(y2, y2),  # Σ R2ᵀ P R2
            block(y2, x2) - block(x2, y2),  # Σ R2ᵀ K R2
        ),
        axis=1,
    )
    subs = [a + np.arange(0, n, sub) for a, n in zip(starts, lengths, strict=True)]
    sub_starts = np.concatenate(subs)
    sub1 = np.add.reduceat(R1, sub_starts, axis=0)
    sub2 = np.add.reduceat(R2, sub_starts, axis=0)
    counts = np.diff(np.append(sub_starts, len(data))).astype(float)
    cut = np.cumsum([len(x) for x in subs])
    out = []
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        s_ = slice(cut[k] - len(subs[k]), cut[k])
        # copies: a view would keep the whole batch alive in a cache that holds some of it
        pieces = (R1[a:b], R2[a:b], moments[k], sub1[s_], sub2[s_], counts[s_])
        out.append(ChunkParts(*(x.copy() for x in pieces)))
    return out


def problems(
    chunks: list[_Chunk], rate_d: float, cache: dict[tuple[int, int], ChunkParts] | None = None
) -> tuple[_Problem, MomentProblem]:
    """The problem (A1) on ``chunks`` sample by sample and from its moments.

    ``cache``: a dict kept between calls on the chunks of one estimator (an online tracker's
    checks): each chunk's parts (:func:`chunk_parts`) are made once, the dict then holds those
    of ``chunks`` only. A chunk is known by its order and length (the chunk being filled grows).
    """
    keys = [(c.seq, len(c.data)) for c in chunks]
    known = dict(cache or {})
    new = [i for i, k in enumerate(keys) if k not in known]
    if new:
        made = chunk_parts([chunks[i] for i in new], max(1, round(rate_d)))
        known.update((keys[i], p) for i, p in zip(new, made, strict=True))
    parts = [known[k] for k in keys]
    if cache is not None:
        cache.clear()
        cache.update(zip(keys, parts, strict=True))
    R1 = np.concatenate([p.R1 for p in parts])
    R2 = np.concatenate([p.R2 for p in parts])
    prob = _Problem(chunks, rate_d, (R1, R2))
    return prob, MomentProblem(parts)


class MomentProblem:
    """(A1) on chunks from their moments (module docstring): :meth:`cost`, :meth:`linearize`
    and :meth:`refine` as :class:`~magfree.stages.axes_problem._Problem`'s, :meth:`subset`
    for a part of the chunks.

    Parameters
    ----------
    parts : list of ChunkParts
        The chunks' parts, in time order.
    """

    def __init__(self, parts: list[ChunkParts]) -> None:
        self._parts = parts
        mom = np.stack([p.moments for p in parts])  # (W, 7, 3, 3)
        self._A = mom[:, :3]  # M_P, M_K, M_E: the bilinear forms
        self._A27 = self._A.reshape(-1, 9)  # their rows, for Σ_c of a combination of them
        self._AT = np.ascontiguousarray(self._A.transpose(0, 1, 3, 2))
        self._T1 = mom[:, 3]
        self._B = np.ascontiguousarray(mom[:, 4:])  # Σ R2ᵀR2, Σ R2ᵀPR2, Σ R2ᵀKR2
        self._T1sum, self._T2sum = self._T1.sum(axis=0), mom[:, 4].sum(axis=0)
        self.lengths = np.array([len(p.R1) for p in parts], dtype=float)
        self._S1 = np.concatenate([p.sub1 for p in parts])
        self._S2 = np.concatenate([p.sub2 for p in parts])
        self._counts = np.concatenate([p.counts for p in parts])[:, None]
        self._sub_chunk = np.repeat(np.arange(len(parts)), [len(p.sub1) for p in parts])

    def subset(self, part: NDArray[np.intp]) -> MomentProblem:
        """The problem on the chunks ``part`` (indices into this one's, in time order)."""
        return MomentProblem([self._parts[i] for i in part])

    def _evaluate(
        self, j1: FloatArray, j2: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``M j2`` of the three bilinear forms ``(W, 3, 3)``, the costs (A1) with the best
        ``δ_c`` and those ``(W,)`` (``Re Z = j1ᵀ M_P j2``, ``Im Z = j1ᵀ M_K j2``)."""
        v = self._A @ j2
        re, im, ez = (v @ j1).T
        base = 2.0 * self.lengths - 2.0 * ez
        return v, np.maximum(base - 2.0 * np.hypot(re, im), 0.0), np.arctan2(im, re)

    def cost(self, j1: FloatArray, j2: FloatArray) -> float:
        """Total cost (A1) with the best ``δ_c``."""
        return float(self._evaluate(j1, j2)[1].sum())

    def linearize(self, j1: FloatArray, j2: FloatArray) -> _Linearization:
        """:meth:`_Problem.linearize <magfree.stages.axes_problem._Problem.linearize>` from the
        moments (``a``, ``b`` left empty: no per-sample values here).

        With ``G_c = Σ R1ᵀ R_z(δ_c) R2 = cos δ_c M_P + sin δ_c M_K + M_E`` and its derivative
        ``G'_c``: ``Huu = [[B1ᵀ T1 B1, −B1ᵀ G B2], [·, B2ᵀ T2 B2]]``, the chunk gradient
        ``[B1ᵀ (T1 j1 − G j2), −B2ᵀ (Gᵀ j1 − T2 j2)]``, ``Hud = [−B1ᵀ G' j2, B2ᵀ N2 j2]``,
        ``Hdd = j2ᵀ Q2 j2`` and ``∂cost/∂δ_c = −j1ᵀ G' j2`` (0 at the best δ_c), with
        ``T1 = Σ R1ᵀR1``, ``T2 = Σ R2ᵀR2``, ``Q2 = Σ R2ᵀPR2``, ``N2 = Σ R2ᵀKR2``.
        """
        v, costs, delta = self._evaluate(j1, j2)
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        cd, sd = np.cos(delta), np.sin(delta)
        c, s = cd[:, None], sd[:, None]
        Gj2 = c * v[:, 0] + s * v[:, 1] + v[:, 2]
        Gdj2 = c * v[:, 1] - s * v[:, 0]
        u = self._AT @ j1  # M_P ᵀ j1, M_K ᵀ j1, M_E ᵀ j1
        Gtj1 = c * u[:, 0] + s * u[:, 1] + u[:, 2]
        w = self._B @ j2  # T2 j2, Q2 j2, N2 j2
        per_u = np.concatenate(((self._T1 @ j1 - Gj2) @ B1, (w[:, 0] - Gtj1) @ B2), axis=1)
        Hud = np.concatenate((-(Gdj2 @ B1), w[:, 2] @ B2), axis=1)  # (W, 4)
        Hdd = w[:, 1] @ j2 + 1e-9
        gd = -(Gdj2 @ j1)
        coef = np.stack((cd, sd, np.ones_like(cd)), axis=1)
        G = (coef.ravel() @ self._A27).reshape(3, 3)  # Σ_c G_c
        Huu = np.empty((4, 4))
        Huu[:2, :2] = B1.T @ self._T1sum @ B1
        Huu[2:, 2:] = B2.T @ self._T2sum @ B2
        Huu[:2, 2:] = -(B1.T @ G @ B2)
        Huu[2:, :2] = Huu[:2, 2:].T
        # the residual summed over each 1-s sub-block: S1 j1 − R_z(δ_c) S2 j2
        cs, ss = cd[self._sub_chunk], sd[self._sub_chunk]
        b = self._S2 @ j2
        slow = self._S1 @ j1
        slow[:, 0] -= cs * b[:, 0] - ss * b[:, 1]
        slow[:, 1] -= ss * b[:, 0] + cs * b[:, 1]
        slow[:, 2] -= b[:, 2]
        slow /= self._counts
        blocks = (Huu, per_u, Hud, Hdd, gd)
        return eliminated(j1, j2, B1, B2, costs, delta, blocks, slow, (_EMPTY3, _EMPTY3))

    def refine(self, j1: FloatArray, j2: FloatArray, iterations: int) -> _Refine:
        """Levenberg-Marquardt on (A1) from ``(j1, j2)`` (``_Problem.refine``'s, each step a
        cost or a linearization from the moments)."""
        return _Refine(self, j1, j2, iterations)  # type: ignore[arg-type]
