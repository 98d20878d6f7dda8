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

import itertools

import numpy as np
from numpy.typing import NDArray

from .axes_problem import _Linearization, _Problem, _Refine, _tangent_basis

FloatArray = NDArray[np.float64]

_EMPTY3 = np.empty((0, 3))


class MomentProblem:
    """(A1) on the chunks of a :class:`~magfree.stages.axes_problem._Problem` from their
    moments (module docstring): :meth:`cost`, :meth:`linearize` and :meth:`refine` as
    ``_Problem``'s, :meth:`subset` for a part of the chunks.

    Attributes
    ----------
    lengths : (W,) array
        Samples of each chunk.
    """

    def __init__(self, moments: dict[str, FloatArray]) -> None:
        self._m = moments
        self.lengths = moments["L"]

    @classmethod
    def of(cls, prob: _Problem) -> MomentProblem:
        """The moments of ``prob``'s chunks (one pass over its samples: the Gram matrix of the
        rows of ``R1`` and ``R2`` over each chunk, whose blocks they are)."""
        m = prob.m
        X = np.concatenate((prob.R1.reshape(m, 9), prob.R2.reshape(m, 9)), axis=1)
        bounds = np.append(prob.starts, m)
        gram = np.stack([X[a:b].T @ X[a:b] for a, b in itertools.pairwise(bounds)])

        def block(r: int, s: int) -> FloatArray:  # Σ (row r of R_k)ᵀ (row s of R_l), (W, 3, 3)
            return gram[:, r : r + 3, s : s + 3]

        x1, y1, z1, x2, y2, z2 = 0, 3, 6, 9, 12, 15  # the rows' columns in X
        sub = prob.sub_starts
        return cls(
            {
                "L": np.diff(bounds).astype(float),
                "MP": block(x1, x2) + block(y1, y2),
                "MK": block(y1, x2) - block(x1, y2),
                "ME": block(z1, z2).copy(),
                "T1": block(x1, x1) + block(y1, y1) + block(z1, z1),
                "T2": block(x2, x2) + block(y2, y2) + block(z2, z2),
                "Q2": block(x2, x2) + block(y2, y2),
                "N2": block(y2, x2) - block(x2, y2),
                "S1": np.add.reduceat(prob.R1, sub, axis=0),  # per 1-s sub-block
                "S2": np.add.reduceat(prob.R2, sub, axis=0),
                "counts": np.diff(np.append(sub, m)).astype(float),
                "sub_chunk": prob.chunk[sub],
            }
        )

    def subset(self, part: NDArray[np.intp]) -> MomentProblem:
        """The problem on the chunks ``part`` (indices in time order, ascending)."""
        m = self._m
        keep = np.isin(m["sub_chunk"], part)
        out = {k: m[k][part] for k in ("L", "MP", "MK", "ME", "T1", "T2", "Q2", "N2")}
        out.update({k: m[k][keep] for k in ("S1", "S2", "counts")})
        out["sub_chunk"] = np.searchsorted(part, m["sub_chunk"][keep])
        return MomentProblem(out)

    def _evaluate(
        self, j1: FloatArray, j2: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``Re Z``, ``Im Z`` per chunk, the costs (A1) with the best ``δ_c`` and those."""
        m = self._m
        re = (m["MP"] @ j2) @ j1
        im = (m["MK"] @ j2) @ j1
        base = 2.0 * m["L"] - 2.0 * ((m["ME"] @ j2) @ j1)
        return re, im, np.maximum(base - 2.0 * np.hypot(re, im), 0.0), np.arctan2(im, re)

    def cost(self, j1: FloatArray, j2: FloatArray) -> float:
        """Total cost (A1) with the best ``δ_c``."""
        return float(self._evaluate(j1, j2)[2].sum())

    def linearize(self, j1: FloatArray, j2: FloatArray) -> _Linearization:
        """:meth:`_Problem.linearize <magfree.stages.axes_problem._Problem.linearize>` from the
        moments (``a``, ``b`` left empty: no per-sample values here).

        With ``G_c = Σ R1ᵀ R_z(δ_c) R2 = cos δ_c M_P + sin δ_c M_K + M_E`` and its derivative
        ``G'_c``: ``Huu = [[B1ᵀ T1 B1, −B1ᵀ G B2], [·, B2ᵀ T2 B2]]``, the chunk gradient
        ``[B1ᵀ (T1 j1 − G j2), −B2ᵀ (Gᵀ j1 − T2 j2)]``, ``Hud = [−B1ᵀ G' j2, B2ᵀ N2 j2]``,
        ``Hdd = j2ᵀ Q2 j2`` and ``∂cost/∂δ_c = −j1ᵀ G' j2`` (0 at the best δ_c).
        """
        m = self._m
        _, _, costs, delta = self._evaluate(j1, j2)
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        cd = np.cos(delta)[:, None, None]
        sd = np.sin(delta)[:, None, None]
        G = cd * m["MP"] + sd * m["MK"] + m["ME"]  # (W, 3, 3)
        Gd = cd * m["MK"] - sd * m["MP"]
        T1j1, T2j2 = m["T1"] @ j1, m["T2"] @ j2
        Gj2 = G @ j2
        per_u = np.concatenate(((T1j1 - Gj2) @ B1, -(j1 @ G - T2j2) @ B2), axis=1)  # (W, 4)
        Gdj2 = Gd @ j2
        Hud = np.concatenate((-(Gdj2 @ B1), (m["N2"] @ j2) @ B2), axis=1)  # (W, 4)
        Hdd = (m["Q2"] @ j2) @ j2 + 1e-9
        gd = -(Gdj2 @ j1)
        Huu = np.empty((4, 4))
        Huu[:2, :2] = B1.T @ m["T1"].sum(axis=0) @ B1
        Huu[2:, 2:] = B2.T @ m["T2"].sum(axis=0) @ B2
        Huu[:2, 2:] = -(B1.T @ G.sum(axis=0) @ B2)
        Huu[2:, :2] = Huu[:2, 2:].T
        S = Huu - (Hud / Hdd[:, None]).T @ Hud
        chunk_grad = per_u - Hud * (gd / Hdd)[:, None]
        # the residual summed over each 1-s sub-block: S1 j1 − R_z(δ_c) S2 j2
        c, s = np.cos(delta)[m["sub_chunk"]], np.sin(delta)[m["sub_chunk"]]
        v = m["S2"] @ j2
        rot = np.stack((c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]), axis=1)
        slow = (m["S1"] @ j1 - rot) / m["counts"][:, None]
        return _Linearization(
            slow_residual=float(np.sqrt(np.mean(np.sum(slow * slow, axis=1)))),
            j1=j1,
            j2=j2,
            costs=costs,
            delta=delta,
            S=0.5 * (S + S.T),
            grad=chunk_grad.sum(axis=0),
            chunk_grad=chunk_grad,
            delta_sens=-Hud / Hdd[:, None],
            B1=B1,
            B2=B2,
            a=_EMPTY3,
            b=_EMPTY3,
        )

    def refine(self, j1: FloatArray, j2: FloatArray, iterations: int) -> _Refine:
        """Levenberg-Marquardt on (A1) from ``(j1, j2)`` (``_Problem.refine``'s, each step a
        cost or a linearization from the moments)."""
        return _Refine(self, j1, j2, iterations)  # type: ignore[arg-type]
