"""The hinge axes from the kept chunks, in bounded steps.

Starting points (the lifted gyroscope constraint of Seel et al., inclination null vectors),
refinement of (A1), sign pairing (:mod:`~magfree.stages.axes_sign`), uncertainty and verdict
(:mod:`~magfree.stages.axes_verdict`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ._steps import Stepwise
from ._threads import one_blas_thread
from .axes_chunks import _Chunk
from .axes_problem import _Linearization, _Problem, _same_lines, _tangent_basis, _unit
from .axes_result import HingeAxes, _no_data
from .axes_sign import SignDecision, SignSteps
from .axes_sign import angle_deg as _angle_deg
from .axes_verdict import verdict
from .axis_settings import AxisSettings

FloatArray = NDArray[np.float64]


class _Solve(Stepwise[HingeAxes]):
    """The axes from the chunks (the shared core of the batch and online forms), in steps of
    one pass over the samples, each with one BLAS thread."""

    def __init__(self, chunks: list[_Chunk], rate_d: float, block: int, s: AxisSettings) -> None:
        super().__init__(one_blas_thread)
        self._chunks, self._rate_d, self._block, self._s = chunks, rate_d, block, s

    def start(self) -> bool:
        if not self._chunks:
            return self.finish(_no_data("no usable samples yet (not even half a chunk)"))
        self._prob = _Problem(self._chunks, self._rate_d)
        return self.pause(self._lift)

    def _lift(self) -> bool:
        # starting points: lifted gyroscope constraint and inclination null vectors, both pairings
        self._lifted = _lifted_gyro(self._prob.gyr1, self._prob.gyr2)
        return self.pause(self._inclined_start)

    def _inclined_start(self) -> bool:
        prob = self._prob
        self._starts = [] if self._lifted is None else [self._lifted]
        g1 = prob.R1[:, 2, :]  # vertical in S1
        g2 = prob.R2[:, 2, :]
        # g1·j1 − g2·j2 = 0: the right singular vector of [g1, −g2] of the least singular value
        v = np.linalg.svd(np.concatenate((g1, -g2), axis=1), full_matrices=False)[2][-1]
        if min(np.linalg.norm(v[:3]), np.linalg.norm(v[3:])) > 0.1:
            self._starts.append((_unit(v[:3]), _unit(v[3:])))
        return self.pause(self._horizontal_start)

    def _horizontal_start(self) -> bool:
        # axis horizontal throughout: the normals of the planes the verticals move in
        self._normals = (
            np.linalg.svd(self._prob.R1[:, 2, :], full_matrices=False)[2][-1],
            np.linalg.svd(self._prob.R2[:, 2, :], full_matrices=False)[2][-1],
        )
        return self.pause(self._start_costs)

    def _start_costs(self) -> bool:
        self._starts.append(self._normals)
        self._pairs = [(j1, sg * j2) for j1, j2 in self._starts for sg in (1.0, -1.0)]
        self._costs: list[tuple[float, FloatArray, FloatArray]] = []
        return self._next_cost()

    def _next_cost(self) -> bool:
        if len(self._costs) < len(self._pairs):
            j1, j2 = self._pairs[len(self._costs)]
            self._costs.append((self._prob.cost(j1, j2), j1, j2))
            return self.pause(self._next_cost)
        self._scored = sorted(self._costs, key=lambda t: t[0])
        self._refined: list[tuple[FloatArray, FloatArray]] = []
        self._best: tuple[FloatArray, FloatArray, float] | None = None
        return self._next_refine()

    def _next_refine(self) -> bool:
        """Refine the best starts, two at most, on different lines."""
        while self._scored and len(self._refined) < 2:
            _, j1, j2 = self._scored.pop(0)
            # a start on the lines of one already tried (either pairing) adds nothing
            if any(_same_lines((j1, j2), r, 3.0) for r in self._refined):
                continue
            self._refined.append((j1, j2))
            return self.call(self._prob.refine(j1, j2, self._s.max_iterations), self._refined_one)
        assert self._best is not None
        j1, j2, _ = self._best
        self._lin = self._prob.linearize(j1, j2)
        return self.pause(self._sign)

    def _refined_one(self, cand: tuple[FloatArray, FloatArray, float]) -> bool:
        if self._best is None or cand[2] < self._best[2]:
            self._best = cand
        return self._next_refine()

    def _sign(self) -> bool:
        # --- sign pairing (axes_sign.py) --------------------------------------------------------
        return self.call(SignSteps(self._prob, self._lin, self._s), self._signed)

    def _signed(self, sign: SignDecision) -> bool:
        assert self._best is not None
        self._sign_decision = sign
        self._j1, self._j2 = sign.axes
        if not np.allclose(sign.axes, self._best[:2]):
            self._lin = self._prob.linearize(self._j1, self._j2)
            return self.pause(self._uncertainty)
        return self._uncertainty()

    def _uncertainty(self) -> bool:
        prob, lin = self._prob, self._lin
        self._std, self._excitation, self._heading_std = _axis_std(lin, prob, self._s)
        a, b = lin.a, lin.b
        self._h_obs = float(np.mean(np.hypot(a[:, 0], a[:, 1]) * np.hypot(b[:, 0], b[:, 1])))
        self._resid = math.degrees(math.sqrt(max(float(lin.costs.sum()), 0.0) / prob.m))
        self._motion = prob.joint_motion_deg(lin)
        return self.pause(self._gyro)

    def _gyro(self) -> bool:
        """The largest angle (deg, signs ignored) between the axes and the gyroscope-only fit
        started from the lifted constraint (NaN without it)."""
        if self._lifted is None:
            return self._verdict(math.nan)
        j1, j2 = self._j1, self._j2

        def agreement(fit: tuple[FloatArray, FloatArray]) -> bool:
            return self._verdict(
                max(_angle_deg(j1, fit[0], signed=False), _angle_deg(j2, fit[1], signed=False))
            )

        return self.call(_SeelRefine(self._prob.gyr1, self._prob.gyr2, *self._lifted), agreement)

    def _verdict(self, gyro: float) -> bool:
        # --- verdict (axes_verdict.py) ----------------------------------------------------------
        prob, lin, s, sign = self._prob, self._lin, self._s, self._sign_decision
        j1, j2 = self._j1, self._j2
        fit = prob.hinge_fit(lin)
        rate_rms = math.sqrt(float(np.mean(np.sum(prob.gyr1**2 + prob.gyr2**2, axis=1))))
        v = verdict(
            rate_rms=rate_rms,
            motion_deg=self._motion,
            axis_std_deg=self._std,
            heading_observability=self._h_obs,
            residual_deg=self._resid,
            hinge_fit=fit,
            sign=sign,
            s=s,
        )
        if j1[int(np.argmax(np.abs(j1)))] < 0:
            j1, j2 = -j1, -j2
        return self.finish(
            HingeAxes(
                axis1=j1,
                axis2=j2,
                certainty=v.certainty,
                identifiable=not v.reasons,
                method=f"6d-chunks, sign by {sign.source}",
                samples_used=int(prob.m * self._block),
                chunks_used=prob.w,
                axis_std_deg=self._std,
                excitation=self._excitation,
                heading_observability=self._h_obs,
                joint_motion_deg=self._motion,
                residual_rms_deg=self._resid,
                sign_source=sign.source,
                sign_margin=float(sign.margin),
                flip_axis_angle_deg=float(sign.flip_axis_angle_deg),
                gyro_agreement_deg=gyro,
                message="; ".join(v.reasons),
                sign_evidence=sign.evidence,
                hinge_fit=fit,
                hinge_pair=v.hinge_pair,
                heading_std_deg=self._heading_std,
                imprecise_only=v.imprecise_only,
            )
        )


def _lifted_gyro(gyr1: FloatArray, gyr2: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """Seel's constraint as linear least squares in ``J_k = j_k j_kᵀ`` (leading eigenvectors).

    ``|ω × j|² = |ω|² − ωᵀ J ω`` for a unit ``j``, so ``|ω1 × j1|² = |ω2 × j2|²`` (Seel et al.
    2012) is linear in the six entries of each symmetric ``J_k``:
    ``ω1ᵀ J1 ω1 − ω2ᵀ J2 ω2 = |ω1|² − |ω2|²``. The pair ``(I − J1, I − J2)`` solves the
    homogeneous equation (it is the constraint itself), so ``tr J1 = tr J2 = 1`` fix the solution.
    Rows are weighted by ``1 / (|ω1|² + |ω2|² + (0.2 rad/s)²)``, so slow samples count little.
    """
    n1 = np.einsum("mi,mi->m", gyr1, gyr1)
    n2 = np.einsum("mi,mi->m", gyr2, gyr2)
    wt = 1.0 / (n1 + n2 + 0.04)
    if float(np.sum((n1 + n2) * wt)) < 3.0:  # fewer than a few moving samples
        return None
    A = np.concatenate((_quad_features(gyr1), -_quad_features(gyr2)), axis=1) * wt[:, None]
    y = (n1 - n2) * wt
    C = np.zeros((2, 12))
    C[0, :3] = 1.0
    C[1, 6:9] = 1.0
    kkt = np.block([[A.T @ A, C.T], [C, np.zeros((2, 2))]])
    rhs = np.concatenate((A.T @ y, [1.0, 1.0]))
    x = np.linalg.lstsq(kkt, rhs, rcond=None)[0][:12]
    axes = []
    for v in (x[:6], x[6:]):
        M = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
        axes.append(np.linalg.eigh(M)[1][:, -1])
    return axes[0], axes[1]


def _quad_features(w: FloatArray) -> FloatArray:
    """``(x², y², z², 2xy, 2xz, 2yz)`` of each row: ``ωᵀ J ω`` is their product with J's entries."""
    x, y, z = w[:, 0], w[:, 1], w[:, 2]
    return np.stack((x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z), axis=1)


class _SeelRefine(Stepwise[tuple[FloatArray, FloatArray]]):
    """Gauss-Newton on the residual ``|ω1 × j1| − |ω2 × j2|`` (Seel et al. 2012, 2014) from
    ``(j1, j2)``, one iteration a step; its result: the axes."""

    def __init__(
        self,
        gyr1: FloatArray,
        gyr2: FloatArray,
        j1: FloatArray,
        j2: FloatArray,
        iterations: int = 20,
    ) -> None:
        super().__init__()
        self._gyr1, self._gyr2 = gyr1, gyr2
        self._j1, self._j2 = j1, j2
        self._iterations = iterations

    def _residual(self, k1: FloatArray, k2: FloatArray) -> tuple[FloatArray, ...]:
        c1, c2 = np.cross(self._gyr1, k1), np.cross(self._gyr2, k2)
        m1 = np.linalg.norm(c1, axis=1) + 1e-9
        m2 = np.linalg.norm(c2, axis=1) + 1e-9
        return m1 - m2, c1, c2, m1, m2

    def start(self) -> bool:
        self._state = self._residual(self._j1, self._j2)
        e = self._state[0]
        self._f = float(e @ e)
        self._mu = 1e-3
        self._done_iterations = 0
        return self._iterate()

    def _iterate(self) -> bool:
        if self._done_iterations == self._iterations:
            return self.finish((self._j1, self._j2))
        self._done_iterations += 1
        e, c1, c2, m1, m2 = self._state
        j1, j2, mu = self._j1, self._j2, self._mu
        B1, B2 = _tangent_basis(j1), _tangent_basis(j2)
        # ∂|ω × j|/∂j = ((ω × j) × ω) / |ω × j|
        d1 = np.cross(c1, self._gyr1) / m1[:, None]
        d2 = -np.cross(c2, self._gyr2) / m2[:, None]
        J = np.concatenate((d1 @ B1, d2 @ B2), axis=1)
        H = J.T @ J
        u = -np.linalg.lstsq(H + mu * np.diag(np.diag(H)) + 1e-12 * np.eye(4), J.T @ e, None)[0]
        self._k = _unit(j1 + B1 @ u[:2]), _unit(j2 + B2 @ u[2:])
        self._trial = self._residual(*self._k)
        return self.pause(self._judge)

    def _judge(self) -> bool:
        e_new = self._trial[0]
        f, f_new = self._f, float(e_new @ e_new)
        if f_new <= f:
            done = f - f_new <= 1e-10 * max(f, 1e-12)
            (self._j1, self._j2), self._state, self._f = self._k, self._trial, f_new
            self._mu = max(0.1 * self._mu, 1e-10)
            if done:
                return self.finish((self._j1, self._j2))
        else:
            self._mu *= 10.0
            if self._mu > 1e6:
                return self.finish((self._j1, self._j2))
        return self._iterate()


def _axis_std(
    lin: _Linearization, prob: _Problem, s: AxisSettings
) -> tuple[FloatArray, float, float]:
    """Standard deviation (deg) of each axis direction, the per-sample excitation, and the
    standard deviation (deg) of the heading offset that the axis uncertainty causes.

    Covariance of the tangent coordinates: the chunk-clustered sandwich
    ``S⁻¹ (Σ_c g_c g_cᵀ) S⁻¹`` (chunks as independent units; ``g_c`` the chunk's gradient with
    its δ profiled out) plus a floor ``(ε² L / 3) S⁻¹`` for a systematic error ε per sample,
    correlated over a chunk of L samples: ε is the RMS of the residual averaged over about 1 s
    (the slow misfit, e.g. inclination errors of the 6D filters), at least ``model_error_deg``.
    Chunks are few and their gradients fitted, so the sandwich alone runs low; the floor keeps a
    weakly excited direction from looking certain when errors of the orientations, not the
    motion, excite it.

    The output depends on the axes through the heading offset only (eq. 1): a direction of the
    axes that the motion does not excite may also leave δ unchanged. The heading standard
    deviation is ``√(Σ_c L_c h_c C h_cᵀ / Σ_c L_c)`` with ``h_c = ∂δ_c/∂u`` and ``C`` the
    covariance above.
    """
    ev, _ = np.linalg.eigh(lin.S)
    excitation = float(max(ev[0], 0.0) / prob.m)
    if not ev[0] > 1e-12 * max(ev[-1], 1e-300):
        return np.full(2, np.inf), excitation, math.inf
    cov = prob.axis_covariance(lin, max(math.radians(s.model_error_deg), lin.slow_residual))
    assert cov is not None  # S is regular here
    std = np.array(
        [
            math.degrees(math.sqrt(max(np.linalg.eigvalsh(cov[k : k + 2, k : k + 2])[-1], 0.0)))
            for k in (0, 2)
        ]
    )
    lengths = np.diff(np.append(prob.starts, prob.m))
    h = lin.delta_sens
    var_delta = np.einsum("ci,ij,cj->c", h, cov, h)
    heading_std = math.degrees(math.sqrt(max(float(lengths @ var_delta) / prob.m, 0.0)))
    return std, excitation, heading_std
