"""The cost (A1) of the hinge-axis estimation on the kept samples, its linearization with the
chunk heading offsets eliminated, and Levenberg-Marquardt on it (:mod:`magfree.stages.axes`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import quat
from ._steps import Stepwise
from .axes_chunks import _A1, _A2, _G1, _G2, _Q1, _Q2, _Chunk
from .axes_sign import angle_deg as _angle_deg
from .axes_verdict import MIN_RATE_RMS as _MIN_RATE_RMS
from .constraint import heading_measurement

FloatArray = NDArray[np.float64]


class _Problem:
    """The stacked decimated samples of the chunks used and the cost (A1) on them.

    Attributes
    ----------
    R1, R2 : (M, 3, 3) arrays
        ``R_E1_S1``, ``R_E2_S2`` of each sample.
    starts : (W,) int array
        First sample of each chunk (samples are ordered chunk by chunk).
    chunk : (M,) int array
        Chunk of each sample.
    """

    def __init__(
        self,
        chunks: list[_Chunk],
        rate_d: float,
        matrices: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        data = np.concatenate([c.data for c in chunks])
        self.index = np.concatenate([c.index for c in chunks])
        lengths = np.array([len(c.data) for c in chunks])
        self.starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))
        self.chunk = np.repeat(np.arange(len(chunks)), lengths)
        self.m = len(data)
        self.w = len(chunks)
        self.rate_d = rate_d
        if matrices is None:
            self.R1 = quat.to_matrix(data[:, _Q1])
            self.R2 = quat.to_matrix(data[:, _Q2])
        else:  # those of these samples, already made (subset)
            self.R1, self.R2 = matrices
        self._R1f = self.R1.reshape(-1, 3)
        self._R2f = self.R2.reshape(-1, 3)
        # sub-blocks of about 1 s within the chunks, for the slow part of the residual
        sub = max(1, round(rate_d))
        subs = [st + np.arange(0, n, sub) for st, n in zip(self.starts, lengths, strict=True)]
        self.sub_starts = np.concatenate(subs)
        self.gyr1, self.acc1 = data[:, _G1], data[:, _A1]
        self.gyr2, self.acc2 = data[:, _G2], data[:, _A2]

    def subset(self, chunks: list[_Chunk], part: NDArray[np.intp]) -> _Problem:
        """The problem on the chunks ``chunks[i]`` for ``i`` in ``part`` (``chunks``: this
        one's, in its order), its rotation matrices taken from this one's."""
        rows = np.concatenate([self.starts[i] + np.arange(len(chunks[i].data)) for i in part])
        return _Problem([chunks[i] for i in part], self.rate_d, (self.R1[rows], self.R2[rows]))

    def chunk_sum(self, x: FloatArray) -> FloatArray:
        """Sum of per-sample values ``(M, ...)`` over each chunk: ``(W, ...)``."""
        return np.add.reduceat(x, self.starts, axis=0)

    def axes_in_reference(self, j1: FloatArray, j2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``a = R_E1_S1 j1`` and ``b = R_E2_S2 j2``, each ``(M, 3)``."""
        return (self._R1f @ j1).reshape(-1, 3), (self._R2f @ j2).reshape(-1, 3)

    def chunk_costs(self, j1: FloatArray, j2: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Cost (A1) of each chunk with its best ``δ_c``, and those ``δ_c`` (rad), ``(W,)`` each.

        ``Σ |a − R_z(δ) b|² = Σ (2 − 2 a_z b_z) − 2 Re(e^{−iδ} Z)`` with ``Z = Σ a_h conj(b_h)``,
        least at ``δ = arg Z`` (``constraint.py``).
        """
        return self._evaluate(j1, j2)[2:]

    def _evaluate(
        self, j1: FloatArray, j2: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        a, b = self.axes_in_reference(j1, j2)
        z = heading_measurement(a, b)  # the constraint's z = a_h · conj(b_h) of each sample
        re = self.chunk_sum(z.real)
        im = self.chunk_sum(z.imag)
        base = self.chunk_sum(2.0 - 2.0 * a[:, 2] * b[:, 2])
        return a, b, np.maximum(base - 2.0 * np.hypot(re, im), 0.0), np.arctan2(im, re)

    def cost(self, j1: FloatArray, j2: FloatArray) -> float:
        """Total cost (A1) with the best ``δ_c``."""
        return float(self._evaluate(j1, j2)[2].sum())

    def linearize(self, j1: FloatArray, j2: FloatArray) -> _Linearization:
        """Gauss-Newton normal equations of (A1) in the axes' tangent coordinates, δ eliminated.

        Residual ``r = a − R_z(δ_c) b`` (3 per sample); ``∂r/∂u1 = R1 B1``,
        ``∂r/∂u2 = −R_z R2 B2``, ``∂r/∂δ_c = (c_y, −c_x, 0)`` with ``c = R_z(δ_c) b``. With
        ``H = [[Huu, Hud], [Hdu, Hdd]]`` (Hdd diagonal, one δ per chunk) the Schur complement
        ``S = Huu − Hud Hdd⁻¹ Hdu`` is the information on the axes with the δ_c profiled out.
        """
        a, b, costs, delta = self._evaluate(j1, j2)
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        P1 = (self._R1f @ B1).reshape(-1, 3, 2)
        P2 = (self._R2f @ B2).reshape(-1, 3, 2)
        cd = np.cos(delta)[self.chunk][:, None]
        sd = np.sin(delta)[self.chunk][:, None]
        cx = cd[:, 0] * b[:, 0] - sd[:, 0] * b[:, 1]
        cy = sd[:, 0] * b[:, 0] + cd[:, 0] * b[:, 1]
        rx, ry, rz = a[:, 0] - cx, a[:, 1] - cy, a[:, 2] - b[:, 2]
        # rows x, y, z of ∂r/∂u, each (M, 4)
        Jx = np.concatenate((P1[:, 0], -(cd * P2[:, 0] - sd * P2[:, 1])), axis=1)
        Jy = np.concatenate((P1[:, 1], -(sd * P2[:, 0] + cd * P2[:, 1])), axis=1)
        Jz = np.concatenate((P1[:, 2], -P2[:, 2]), axis=1)
        Huu = Jx.T @ Jx + Jy.T @ Jy + Jz.T @ Jz
        per_u = Jx * rx[:, None] + Jy * ry[:, None] + Jz * rz[:, None]
        Hud = self.chunk_sum(Jx * cy[:, None] - Jy * cx[:, None])  # (W, 4)
        Hdd = self.chunk_sum(cx * cx + cy * cy) + 1e-9  # (W,)
        gd = self.chunk_sum(cy * rx - cx * ry)  # (W,), ≈ 0 at the best δ_c
        # RMS of the residual averaged over ~1 s: the slow (systematic) part of the misfit
        r = np.stack((rx, ry, rz), axis=1)
        counts = np.diff(np.append(self.sub_starts, self.m))[:, None]
        slow = np.add.reduceat(r, self.sub_starts, axis=0) / counts
        blocks = (Huu, self.chunk_sum(per_u), Hud, Hdd, gd)
        return eliminated(j1, j2, B1, B2, costs, delta, blocks, slow, (a, b))

    def axis_covariance(
        self, lin: _Linearization, eps: float, sandwich: bool = True
    ) -> FloatArray | None:
        """Covariance ``(4, 4)`` of the axes' tangent coordinates (``lin.B1``, ``lin.B2``), rad²;
        None when the information matrix ``S`` is singular.

        The chunk-clustered sandwich ``S⁻¹ (Σ_c g_c g_cᵀ) S⁻¹`` (left out with
        ``sandwich=False``) plus the floor ``(ε² L / 3) S⁻¹`` of a systematic error ``eps`` (rad)
        per sample, correlated over a chunk of L samples (``_axis_std`` in ``axes_solve.py``).
        """
        ev, V = np.linalg.eigh(lin.S)
        if not ev[0] > 1e-12 * max(ev[-1], 1e-300):
            return None
        S_inv = (V / ev) @ V.T
        floor = (eps**2 * (self.m / self.w) / 3.0) * S_inv
        if not sandwich:
            return floor
        return S_inv @ (lin.chunk_grad.T @ lin.chunk_grad) @ S_inv + floor

    def refine(self, j1: FloatArray, j2: FloatArray, iterations: int) -> _Refine:
        """Levenberg-Marquardt on (A1) from ``(j1, j2)``, in steps of one pass over the samples;
        its result: the axes and their cost."""
        return _Refine(self, j1, j2, iterations)

    def joint_motion_deg(self, lin: _Linearization) -> float:
        """Circular standard deviation (deg) of the joint angle about ``lin``'s axes.

        The joint angle θ(t) is the angle, about ``j1``, of ``q_S1_S2(t) u`` for a fixed ``u ⊥ j2``,
        with ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ_c) ⊗ q_E2_S2`` (eq. 1).
        """
        u = lin.B2[:, 0]
        w, w_perp = lin.B1[:, 0], lin.B1[:, 1]
        cd = np.cos(lin.delta)[self.chunk]
        sd = np.sin(lin.delta)[self.chunk]
        v_e1 = _rot_z_rows((self._R2f @ u).reshape(-1, 3), cd, sd)  # u in E1
        v = np.einsum("mji,mj->mi", self.R1, v_e1)  # … and in S1
        theta = np.arctan2(v @ w_perp, v @ w)
        r = float(np.hypot(np.mean(np.cos(theta)), np.mean(np.sin(theta))))
        return math.degrees(math.sqrt(-2.0 * math.log(min(max(r, 1e-300), 1.0))))

    def hinge_fit(self, lin: _Linearization) -> float:
        """Share of the relative angular velocity along the axis, 0..1 (NaN without motion).

        ``ω_rel = R_z(δ_c) R_E2_S2 ω2 − R_E1_S1 ω1`` (in E1) lies along ``a = R_E1_S1 j1`` for a
        hinge; the result is ``Σ (ω_rel · a)² / Σ |ω_rel|²``.
        """
        cd = np.cos(lin.delta)[self.chunk]
        sd = np.sin(lin.delta)[self.chunk]
        w1 = np.einsum("mij,mj->mi", self.R1, self.gyr1)
        w2 = _rot_z_rows(np.einsum("mij,mj->mi", self.R2, self.gyr2), cd, sd)
        rel = w2 - w1
        total = float(np.sum(rel * rel))
        if not total > (_MIN_RATE_RMS**2) * self.m * 1e-2:
            return float("nan")
        along = np.einsum("mi,mi->m", rel, lin.a)
        return float(np.sum(along * along) / total)

    def joint_centre_residuals(self, j1: FloatArray, j2: FloatArray) -> FloatArray:
        """Residual energy per sample ``(M,)`` of the least-squares fit of (A2) for this pairing.

        Unknowns: the lever arms ``r1`` (S1), ``r2`` (S2), m; ``δ_c`` from (A1). The gravity in
        both accelerometers cancels (same vertical). ``ω̇`` by central differences within runs of
        consecutive decimated samples.
        """
        _, delta = self.chunk_costs(j1, j2)
        cd = np.cos(delta)[self.chunk]
        sd = np.sin(delta)[self.chunk]
        dw1, dw2 = self._angular_acceleration()
        K1 = _lever_matrix(self.gyr1, dw1)
        K2 = _lever_matrix(self.gyr2, dw2)
        A1 = self.R1 @ K1
        A2 = self.R2 @ K2
        A2r = np.stack([_rot_z_rows(A2[:, :, k], cd, sd) for k in range(3)], axis=2)
        y = np.einsum("mij,mj->mi", self.R1, self.acc1) - _rot_z_rows(
            np.einsum("mij,mj->mi", self.R2, self.acc2), cd, sd
        )
        A = np.concatenate((A1, -A2r), axis=2).reshape(-1, 6)
        lever, *_ = np.linalg.lstsq(A, y.reshape(-1), rcond=None)
        e = (y.reshape(-1) - A @ lever).reshape(-1, 3)
        return np.einsum("mi,mi->m", e, e)

    def _angular_acceleration(self) -> tuple[FloatArray, FloatArray]:
        idx, ch = self.index, self.chunk
        prev = np.concatenate(([False], (idx[1:] == idx[:-1] + 1) & (ch[1:] == ch[:-1])))
        nxt = np.concatenate((prev[1:], [False]))
        i = np.arange(self.m)
        lo = np.where(prev, i - 1, i)
        hi = np.where(nxt, i + 1, i)
        span = (hi - lo) / self.rate_d
        ok = span > 0
        safe = np.where(ok, span, 1.0)[:, None]
        out = []
        for g in (self.gyr1, self.gyr2):
            out.append(np.where(ok[:, None], (g[hi] - g[lo]) / safe, 0.0))
        return out[0], out[1]


class _Refine(Stepwise[tuple[FloatArray, FloatArray, float]]):
    """:meth:`_Problem.refine`: Levenberg-Marquardt on (A1), one pass over the samples a step
    (a linearization, or the cost of a trial step)."""

    def __init__(self, prob: _Problem, j1: FloatArray, j2: FloatArray, iterations: int) -> None:
        super().__init__()
        self._prob = prob
        self._j1 = j1 / np.linalg.norm(j1)
        self._j2 = j2 / np.linalg.norm(j2)
        self._iterations = iterations
        self.final_lin: _Linearization | None = None  # set when it ends

    def start(self) -> bool:
        self._lin = self._prob.linearize(self._j1, self._j2)
        return self.pause(self._first)

    def _first(self) -> bool:
        self._f = float(self._lin.costs.sum())
        self._mu = 1e-4
        self._done_iterations = 0
        return self._trial()

    def _trial(self) -> bool:
        if self._done_iterations == self._iterations:
            return self._end()
        self._done_iterations += 1
        lin = self._lin
        A = lin.S + self._mu * np.diag(np.diag(lin.S)) + 1e-12 * np.eye(4)
        try:
            self._u = -np.linalg.solve(A, lin.grad)
        except np.linalg.LinAlgError:
            return self._end()
        self._n1 = _unit(self._j1 + lin.B1 @ self._u[:2])
        self._n2 = _unit(self._j2 + lin.B2 @ self._u[2:])
        self._f_new = self._prob.cost(self._n1, self._n2)
        return self.pause(self._judge)

    def _judge(self) -> bool:
        f, f_new, u = self._f, self._f_new, self._u
        if f_new <= f:
            small = f - f_new <= 1e-10 * max(f, 1e-12) or float(np.abs(u).max()) < 1e-9
            self._j1, self._j2, self._f = self._n1, self._n2, f_new
            if small:
                return self._end()
            self._lin = self._prob.linearize(self._j1, self._j2)
            return self.pause(self._accepted)
        self._mu *= 10.0
        if self._mu > 1e6:
            return self._end()
        return self._trial()

    def _accepted(self) -> bool:
        self._mu = max(0.1 * self._mu, 1e-10)
        return self._trial()

    def _end(self) -> bool:
        lin = self._lin
        # the linearization at the result, when the last one was made there (else None)
        self.final_lin = lin if lin.j1 is self._j1 and lin.j2 is self._j2 else None
        return self.finish((self._j1, self._j2, self._f))


def eliminated(
    j1: FloatArray,
    j2: FloatArray,
    B1: FloatArray,
    B2: FloatArray,
    costs: FloatArray,
    delta: FloatArray,
    blocks: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    slow: FloatArray,
    ab: tuple[FloatArray, FloatArray],
) -> _Linearization:
    """The linearization at ``j1``, ``j2`` (tangent bases ``B1``, ``B2``) with the chunks' δ_c
    eliminated, from the normal equations' ``blocks`` ``(Huu (4, 4), chunk gradients (W, 4),
    Hud (W, 4), Hdd (W,), gd (W,))`` and the 1-s means of the residual ``slow`` ``(B, 3)``;
    ``ab``: ``a``, ``b`` of each sample (:meth:`_Problem.linearize`)."""
    Huu, chunk_u, Hud, Hdd, gd = blocks
    S = Huu - (Hud / Hdd[:, None]).T @ Hud
    chunk_grad = chunk_u - Hud * (gd / Hdd)[:, None]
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
        a=ab[0],
        b=ab[1],
    )


@dataclass(frozen=True)
class _Linearization:
    """(A1) at the axes ``j1``, ``j2``: the slow residual (rad, RMS of 1-s means), chunk costs,
    ``δ_c``, information ``S`` (4×4, δ eliminated), gradient, per-chunk gradients ``(W, 4)``,
    the sensitivity ``∂δ_c/∂u`` of each chunk's best heading offset to the axes ``(W, 4)``,
    tangent bases, ``a`` and ``b``."""

    j1: FloatArray
    j2: FloatArray
    slow_residual: float
    costs: FloatArray
    delta: FloatArray
    S: FloatArray
    grad: FloatArray
    chunk_grad: FloatArray
    delta_sens: FloatArray
    B1: FloatArray
    B2: FloatArray
    a: FloatArray
    b: FloatArray


# --- small vector helpers (quaternion algebra lives in quat.py) ---------------------------------


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v)


def _tangent_basis(j: FloatArray) -> FloatArray:
    """Two orthonormal vectors ``(3, 2)`` perpendicular to the unit vector ``j``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(j[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _unit(_cross3(j, helper))
    return np.stack((e1, _cross3(j, e1)), axis=1)


def _cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` of two 3-vectors: ``np.cross``'s products and differences without its
    overhead (a dozen µs a call; the same bits)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def _rot_z_rows(v: FloatArray, cos: FloatArray, sin: FloatArray) -> FloatArray:
    """Each row of ``v (M, 3)`` rotated about z by its angle (given by cos, sin)."""
    return np.stack((cos * v[:, 0] - sin * v[:, 1], sin * v[:, 0] + cos * v[:, 1], v[:, 2]), 1)


def _lever_matrix(w: FloatArray, dw: FloatArray) -> FloatArray:
    """``K (M, 3, 3)`` with ``K r = ω̇ × r + ω × (ω × r)``: ``[ω̇]× + ω ωᵀ − |ω|² I``."""
    K = np.einsum("mi,mj->mij", w, w)
    K -= np.einsum("mi,mi->m", w, w)[:, None, None] * np.eye(3)
    K[:, 0, 1] -= dw[:, 2]
    K[:, 0, 2] += dw[:, 1]
    K[:, 1, 0] += dw[:, 2]
    K[:, 1, 2] -= dw[:, 0]
    K[:, 2, 0] -= dw[:, 1]
    K[:, 2, 1] += dw[:, 0]
    return K


def _same_lines(
    p: tuple[FloatArray, FloatArray], q: tuple[FloatArray, FloatArray], tol_deg: float
) -> bool:
    """Whether both axes of ``p`` lie within ``tol_deg`` of the lines of those of ``q``."""
    return max(_angle_deg(p[0], q[0], False), _angle_deg(p[1], q[1], False)) <= tol_deg
