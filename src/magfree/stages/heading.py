"""The heading offset δ(t) from the hinge constraint: windows, solver, filter, rating.

The flow, with the paper's equations:

1. **Samples** (``constraint.py``): each sample gives ``z_k = a_h · conj(b_h)``, whose argument
   is the δ that aligns the two joint axes and whose magnitude says how well it observes δ.
2. **Windows** (eq. 3): the samples are cut into consecutive windows of ``B`` samples
   (``B = round(rate / estimation_rate)``). In each window the cost ``e(δ) = Σ β² + γ²`` is
   minimised: the chord form of the constraint gives its global minimum in closed form
   (``δ = arg Σ w_k z_k``), which settles the start-up ambiguity of eq. (3) (it has several local
   minima), and Gauss-Newton steps on the exact Euler residuals refine it. All windows are
   solved at once, vectorised. Each window's curvature ``Σ β'² + γ'²`` is its information
   about δ: near zero when the hinge axis is vertical or nothing moves the axis.
3. **Filter**: δ follows a random walk (the two 6D filters' heading drift) and each window is a
   measurement of it with that information. A scalar Kalman filter fuses them (causal) and a
   Rauch–Tung–Striebel pass smooths them (offline). Where windows carry no information the
   estimate is held (causal) or interpolated (offline) and its variance grows, so δ never jumps
   and the rating falls. Both passes are linear recurrences solved as vectorised scans.
4. **Samples again**: offline, δ is interpolated between window centres; causal, each sample
   takes the filter state after the last window that has ended at or before it.

The rating is ``1 / (1 + σ²/σ_r²)`` with σ the filter's standard deviation of δ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import heading_filter as hf
from .heading_filter import INITIAL_VARIANCE, HeadingParams, rating_from_variance
from .hinge import Hinge

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]
ComplexArray = NDArray[np.complex128]

_LOOP_WINDOWS = 64  # up to this many windows in a chunk, update_batch_steps loops in Python


@dataclass(frozen=True)
class HeadingEstimate:
    """Heading offset at every sample and the window-level numbers behind it.

    Attributes
    ----------
    delta : (N,) array
        δ(t), rad, wrapped to (-π, π].
    variance : (N,) array
        Variance of δ, rad².
    rating : (N,) array
        Certainty 0..1.
    window_delta, window_info : (M,) arrays
        Each window's solution of eq. (3) (rad, unwrapped) and its information (1/rad²).
    observability : (N,) array
        ``|z|`` of each sample: product of the horizontal projections of the two joint axes
        (0 for a vertical hinge axis, 1 for a horizontal one).
    """

    delta: FloatArray
    variance: FloatArray
    rating: FloatArray
    window_delta: FloatArray
    window_info: FloatArray
    observability: FloatArray


def sample_measurements(q_E1_S1: FloatArray, q_E2_S2: FloatArray, hinge: Hinge) -> ComplexArray:
    """Per-sample heading measurements ``z`` ``(N,)`` (:meth:`Hinge.measurements`).

    Samples whose orientation is not finite measure nothing (``z = 0``).
    """
    return zero_unmeasured(hinge.measurements(q_E1_S1, q_E2_S2))


def zero_unmeasured(z: ComplexArray) -> ComplexArray:
    """``z`` with the samples that are not finite (no orientation) set to 0.

    ``z`` itself when all are finite (checked by one sum), else a new array.
    """
    if np.isfinite(z.sum()):
        return z
    return np.where(np.isfinite(z), z, 0.0)


def window_sums(
    z: ComplexArray, params: HeadingParams, rest: BoolArray | None = None
) -> tuple[ComplexArray, FloatArray]:
    """Weighted complex sums and total weights of the complete windows ``(M,)``.

    ``Z = Σ f |z|^(p-1) z`` and ``W = Σ f |z|^p`` over each window's samples, with p the weight
    power and ``f = rest_information`` for samples where both sensors rest (``rest``), 1
    otherwise. A trailing partial window is left out (it has not ended yet).
    """
    B = params.block
    m = len(z) // B
    mag = np.abs(z[: m * B])
    w = _weights(mag, params, None if rest is None else rest[: m * B])
    return _row_sums((w * z[: m * B]).reshape(m, B)), _row_sums((w * mag).reshape(m, B))


def _row_sums(x: NDArray) -> NDArray:
    """Sums of the short rows of ``x`` ``(m, B)``: B strided additions, faster than
    ``sum(axis=1)`` and, unlike a matrix-vector product, free of BLAS threads."""
    out = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        out += x[:, j]
    return out


def _weights(mag: FloatArray, params: HeadingParams, rest: BoolArray | None) -> FloatArray:
    """``f |z|^(p-1)`` (see :func:`window_sums`), without a power for p = 2 and p = 1."""
    power = params.weight_power
    if power == 2.0:
        w = mag
    elif power == 1.0:
        w = np.ones_like(mag)
    else:
        w = mag ** (power - 1.0)
    if rest is not None and rest.any():
        w = np.where(rest, params.rest_information * w, w)
    return w


class CausalHeading:
    """The causal heading estimator as a state machine: one window at a time, bounded memory.

    :meth:`update_batch` takes any number of samples at once and is vectorised over them
    (windows, reference, Kalman filter as scans; :meth:`update_batch_steps` gives its output as
    steps); :meth:`update` is its per-sample twin in plain Python. The verbs are those of
    :class:`magfree.HingeTracker`, which calls :meth:`update` and :meth:`update_batch_steps`.
    Both run the same recurrences on the same state, so feeding a recording in one piece, in
    chunks, or sample by sample gives the same numbers up to rounding. Memory is one window of
    samples (only when Gauss-Newton steps are on).

    Each sample's output is the filter state after the last window that ended at or before it;
    before the first window (after a start or a reset) has ended, δ is NaN with the prior
    variance (rating 0).
    """

    def __init__(self, params: HeadingParams, hinge: Hinge) -> None:
        self.params = params
        self.hinge = hinge  # the constraint whose measurement z the filter takes
        self.S = 0j  # forgetting complex sum behind the unwrapping reference
        self.ref: float | None = None  # unwrapped reference of the last window, rad
        self.x = 0.0  # δ after the last window, rad (unwrapped)
        self.P = INITIAL_VARIANCE  # its variance, rad²
        self._Z = 0j  # partial window: weighted sum, total weight, sample count
        self._W = 0.0
        self._count = 0
        self._buf1: list[FloatArray] = []  # partial window's orientations (Gauss-Newton only)
        self._buf2: list[FloatArray] = []
        self.last_observability = np.empty(0)  # |z| of the samples of the last update_batch

    # --- vectorised -------------------------------------------------------------------------

    def set_hinge(self, hinge: Hinge) -> None:
        """Use a refined hinge (new axes) from the next sample on; δ and its variance carry
        over."""
        self.hinge = hinge

    def reset(self) -> None:
        """Forget δ (after a long dropout the sensors' headings start anew).

        The window count goes on, so windows stay aligned with the samples; what the partial
        window had gathered is dropped.
        """
        self.S = 0j
        self.ref = None
        self.x = 0.0
        self.P = INITIAL_VARIANCE
        self._Z, self._W = 0j, 0.0
        self._buf1 = [_NAN4] * len(self._buf1)
        self._buf2 = [_NAN4] * len(self._buf2)

    def update_batch(
        self, q_E1_S1: FloatArray, q_E2_S2: FloatArray, rest: BoolArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Feed ``n`` samples ``(n, 4)``; δ (rad, unwrapped) and its variance at each, ``(n,)``.

        ``rest`` ``(n,)``: both sensors rest at the sample (its information is scaled by
        ``rest_information``).
        """
        x, P, counts = self.update_batch_steps(q_E1_S1, q_E2_S2, rest)
        return np.repeat(x, counts), np.repeat(P, counts)

    def update_batch_steps(
        self,
        q_E1_S1: FloatArray,
        q_E2_S2: FloatArray,
        rest: BoolArray | None = None,
        z: ComplexArray | None = None,
    ) -> tuple[FloatArray, FloatArray, IntArray]:
        """:meth:`update_batch` as steps: δ and variance ``(s,)``, each held for ``counts[i]``
        samples.

        The output is constant between window ends, so callers can compute what depends on δ
        once per step and spread it with ``np.repeat(values, counts)``; the counts sum to n.
        ``z`` ``(n,)``: the samples' heading measurements when the caller has them already
        (:meth:`Hinge.measurements_of_pairs`); not finite ones count as 0.
        """
        n = len(q_E1_S1)
        p = self.params
        B = p.block
        if n == 0:
            self.last_observability = np.empty(0)
            return np.empty(0), np.empty(0), np.empty(0, dtype=np.intp)
        if z is None:
            z = sample_measurements(q_E1_S1, q_E2_S2, self.hinge)
        else:
            z = zero_unmeasured(z)
        head = min(n, B - self._count)  # samples that complete the partial window
        mag = np.abs(z)
        self.last_observability = mag
        w = _weights(mag, p, rest)
        Zh = self._Z + (w[:head] * z[:head]).sum()
        Wh = self._W + (w[:head] * mag[:head]).sum()
        gn = p.gauss_newton_steps > 0
        if gn:
            self._buf1.extend(q_E1_S1[:head])
            self._buf2.extend(q_E2_S2[:head])
        before = self.x if self.ref is not None else np.nan  # no estimate before a window
        P_before = self.P
        if self._count + head < B:  # no window ends in this chunk
            self._Z, self._W, self._count = Zh, Wh, self._count + head
            return np.array([before]), np.array([P_before]), np.array([n])
        Zf, Wf = window_sums(z[head:], p, None if rest is None else rest[head:])
        Z = np.concatenate(([Zh], Zf))
        W = np.concatenate(([Wh], Wf))
        m = len(Z)
        if gn or m > _LOOP_WINDOWS:
            x, P = self._windows_vectorised(Z, W, q_E1_S1, q_E2_S2, head)
        else:  # a few windows: a plain loop costs less than the scans' set-up
            x, P = np.empty(m), np.empty(m)
            for i, (Zi, Wi) in enumerate(zip(Z.tolist(), W.tolist(), strict=True)):
                self._end_window(Zi, Wi)
                x[i], P[i] = self.x, self.P
        # each sample takes the state after the last window ended at or before it: window i
        # ends at chunk sample head - 1 + i·B, so the state before the chunk holds for head - 1
        # samples, each window's for B, the last one's to the end of the chunk
        tail = n - head - (m - 1) * B  # samples of the new partial window
        counts = np.full(m + 1, B)
        counts[0] = head - 1
        counts[-1] = tail + 1
        xs = np.concatenate(([before], x))
        Ps = np.concatenate(([P_before], P))
        # carry the state and the new partial window
        self._Z = (w[n - tail :] * z[n - tail :]).sum() if tail else 0j
        self._W = float((w[n - tail :] * mag[n - tail :]).sum()) if tail else 0.0
        self._count = tail
        if gn:
            self._buf1 = list(q_E1_S1[n - tail :])
            self._buf2 = list(q_E2_S2[n - tail :])
        return xs, Ps, counts

    def _windows_vectorised(
        self, Z: ComplexArray, W: FloatArray, q_E1_S1: FloatArray, q_E2_S2: FloatArray, head: int
    ) -> tuple[FloatArray, FloatArray]:
        """δ and variance after each of the ``m`` windows ending in a chunk, vectorised.

        ``Z``, ``W``: the windows' sums; the orientations and ``head`` (samples of the first
        window in the chunk) are needed only for the Gauss-Newton steps.
        """
        p = self.params
        B = p.block
        m = len(Z)
        cos_part = sin_part = None  # of q_H1_H2 = cos(δ/2)·cos_part + sin(δ/2)·sin_part
        if p.gauss_newton_steps > 0:
            q1w = np.concatenate((_stack(self._buf1), q_E1_S1[head : head + (m - 1) * B]))
            q2w = np.concatenate((_stack(self._buf2), q_E2_S2[head : head + (m - 1) * B]))
            cos_part, sin_part = self.hinge.quat_parts(q1w, q2w)
        # causal unwrapping reference: S_k = Z_k + λ S_{k-1}, unwrapped against the last one
        first = self.ref is None
        S, ref = hf.reference(Z, p.ref_lambda, self.S, self.ref)
        y, info = hf.solve_windows(Z, W, ref, cos_part, sin_part, p)
        x0 = float(ref[0]) if first else self.x
        x, P = hf.kalman_filter(y, info, p, x0, self.P)
        self.S, self.ref = complex(S[-1]), float(ref[-1])
        self.x, self.P = float(x[-1]), float(P[-1])
        return x, P

    # --- per sample -------------------------------------------------------------------------

    def update(
        self, zr: float, zi: float, q1: FloatArray, q2: FloatArray, rest: bool = False
    ) -> None:
        """Feed one sample's measurement ``z = zr + i·zi``; the state is in ``x``, ``P``.

        ``q1``, ``q2`` (the sample's orientations) are kept only for Gauss-Newton steps;
        ``rest``: both sensors rest.
        """
        p = self.params
        if not (math.isfinite(zr) and math.isfinite(zi)):
            zr = zi = 0.0
        mag = math.hypot(zr, zi)
        w = mag ** (p.weight_power - 1.0)
        if rest:
            w *= p.rest_information
        self._Z += complex(w * zr, w * zi)
        self._W += w * mag
        self._count += 1
        if p.gauss_newton_steps > 0:
            self._buf1.append(q1)
            self._buf2.append(q2)
        if self._count < p.block:
            return
        parts = None
        if p.gauss_newton_steps > 0:
            parts = self.hinge.quat_parts(_stack(self._buf1), _stack(self._buf2))
            self._buf1, self._buf2 = [], []
        self._end_window(self._Z, self._W, parts)
        self._Z, self._W, self._count = 0j, 0.0, 0

    def _end_window(
        self, Z: complex, W: float, parts: tuple[FloatArray, FloatArray] | None = None
    ) -> None:
        """Close one window of sums ``Z``, ``W`` in plain Python: reference, eq. (3), one
        Kalman step; the twin of one step of :meth:`update_batch_steps`' vectorised flow.

        ``parts``: :meth:`Hinge.quat_parts` of the window's samples, for the
        Gauss-Newton steps (None: the closed form only).
        """
        p = self.params
        if self.ref is None:
            self.S, self.ref = hf.reference_step(self.S, None, Z, p.ref_lambda)
            self.x = self.ref  # a start: the filter begins at the first window's reference
        else:
            self.S, self.ref = hf.reference_step(self.S, self.ref, Z, p.ref_lambda)
        y, g = hf.solve_window(Z, W, self.ref, p, parts)
        self.x, self.P = hf.kalman_step(self.x, self.P, y, g, p.q)


_NAN4 = np.full(4, np.nan)


def _stack(rows: list[FloatArray]) -> FloatArray:
    """Buffered quaternions as an ``(k, 4)`` array (``(0, 4)`` when empty)."""
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def estimate_heading(
    q_E1_S1: FloatArray,
    q_E2_S2: FloatArray,
    hinge: Hinge,
    params: HeadingParams,
    rest: BoolArray | None = None,
) -> HeadingEstimate:
    """Offline heading offset δ(t) of two 6D orientations from the hinge constraint.

    Windows are solved, filtered and smoothed over the whole recording, and δ is interpolated
    between window centres. The causal estimate is :class:`CausalHeading`.

    Parameters
    ----------
    q_E1_S1, q_E2_S2 : (N, 4) arrays
        6D orientations of the two sensors.
    hinge : Hinge
        The hinge constraint of the two axes (``Hinge(axis1, axis2)``, unit axes in S1 and S2).
    params : HeadingParams
    rest : (N,) bool array, optional
        Both sensors rest at the sample: at rest the measurement errors do not average out
        (the same inclination errors repeat), so such samples count ``rest_information`` of
        their information.

    Returns
    -------
    HeadingEstimate
    """
    n = len(q_E1_S1)
    z = sample_measurements(q_E1_S1, q_E2_S2, hinge)
    Z, W = window_sums(z, params, rest)
    m = len(Z)
    if m == 0:
        return _estimate(np.zeros(n), np.full(n, INITIAL_VARIANCE), params, z)
    ref = hf.reference(Z, params.ref_lambda)[1]
    cos_part = sin_part = None  # of q_H1_H2 = cos(δ/2)·cos_part + sin(δ/2)·sin_part
    if params.gauss_newton_steps > 0:
        k = m * params.block
        cos_part, sin_part = hinge.quat_parts(q_E1_S1[:k], q_E2_S2[:k])
    y, info = hf.solve_windows(Z, W, ref, cos_part, sin_part, params)
    x, P = hf.kalman_filter(y, info, params, float(ref[0]), INITIAL_VARIANCE)
    xs, Ps = hf.rts_smoother(x, P, params)
    delta, var = _interpolate(xs, Ps, n, params.block)
    return _estimate(delta, var, params, z, y, info)


def _estimate(
    delta: FloatArray,
    var: FloatArray,
    params: HeadingParams,
    z: ComplexArray,
    y: FloatArray | None = None,
    info: FloatArray | None = None,
) -> HeadingEstimate:
    return HeadingEstimate(
        delta=np.angle(np.exp(1j * delta)),
        variance=var,
        rating=rating_from_variance(var, params),
        window_delta=np.empty(0) if y is None else y,
        window_info=np.empty(0) if info is None else info,
        observability=np.abs(z),
    )


def _interpolate(
    xs: FloatArray, Ps: FloatArray, n: int, block: int
) -> tuple[FloatArray, FloatArray]:
    """Linear interpolation between window centres; held flat beyond the first/last centre."""
    centres = (np.arange(len(xs)) + 0.5) * block - 0.5
    k = np.arange(n, dtype=np.float64)
    return np.interp(k, centres, xs), np.interp(k, centres, Ps)
