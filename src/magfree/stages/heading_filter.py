"""The heading filter written once: each step of the window flow, per window and vectorised.

One window of samples, summed to ``Z = Σ w z`` and ``W = Σ w |z|`` (``heading.window_sums``),
goes through three steps; each is written here twice, side by side — a scalar form in plain
Python (one window at a time, for :meth:`CausalHeading.update` and short chunks) and a
vectorised form over all windows at once (chunks of the causal filter, the offline estimate):

==========================  =======================  ===============================
step                        one window (floats)      all windows (arrays)
==========================  =======================  ===============================
unwrapping reference        :func:`reference_step`   :func:`reference`
eq. (3), closed form + GN   :func:`solve_window`     :func:`solve_windows`
Kalman step (random walk)   :func:`kalman_step`      :func:`kalman_filter` (scans)
smoothing (offline only)                             :func:`rts_smoother`
rating                      :func:`rating_from_variance` (floats or arrays)
==========================  =======================  ===============================

The drift model (δ a random walk with variance ``q`` per window) lives in :func:`kalman_step`,
:func:`kalman_filter` and :func:`rts_smoother` and its numbers in :class:`HeadingParams`
(``Settings.heading_params``); changing it means changing these and nothing else.
``tests/stages/test_heading_filter.py`` holds every pair of twins, and the per-sample, chunked and
offline forward passes of the whole flow, to each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from . import _scan, constraint

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


INITIAL_VARIANCE = 10.0  # rad², prior variance of δ before any information: "unknown"


@dataclass(frozen=True)
class HeadingParams:
    """Numbers of the heading estimator, in the units the recurrences use (from ``Settings``).

    Attributes
    ----------
    block : int
        Samples per window (≥ 1).
    dt_block : float
        Duration of a window, s.
    q : float
        Random-walk variance of δ per window, rad².
    info_scale : float
        Information per unit weight, 1/rad²: a sample of weight w adds ``w · info_scale``.
    weight_power : float
        Samples are weighted by ``|z|^weight_power`` (2: inverse variance under isotropic
        noise of the horizontal axis direction).
    ref_lambda : float
        Forgetting factor per window of the complex reference used to unwrap δ.
    rating_var : float
        σ_r², rad²; the rating is 0.5 when the variance of δ equals it.
    gauss_newton_steps : int
        Gauss-Newton steps on the Euler residuals of eq. (3) after the closed-form solution.
    rest_information : float
        Fraction of its information a sample counts while both sensors rest (0..1).
    """

    block: int
    dt_block: float
    q: float
    info_scale: float
    weight_power: float
    ref_lambda: float
    rating_var: float
    gauss_newton_steps: int
    rest_information: float


# --- unwrapping reference ------------------------------------------------------------------


def reference_step(S: complex, ref: float | None, Z: complex, lam: float) -> tuple[complex, float]:
    """One window of the forgetting complex sum ``S_k = Z_k + λ S_{k-1}`` and its unwrapped angle.

    ``ref``: the last window's unwrapped angle (None at a start: the angle itself). Twin of
    :func:`reference`.
    """
    S = Z + lam * S
    ang = math.atan2(S.imag, S.real)
    return S, ang if ref is None else ref + _wrap(ang - ref)


def reference(
    Z: ComplexArray, lam: float, S: complex = 0j, ref: float | None = None
) -> tuple[ComplexArray, FloatArray]:
    """:func:`reference_step` over the windows ``Z`` ``(M,)``: sums ``S`` and angles ``(M,)``."""
    S_all = lfilter([1.0], [1.0, -lam], Z, zi=[lam * S])[0]
    ang = np.angle(S_all)
    out = np.unwrap(ang) if ref is None else np.unwrap(np.concatenate(([ref], ang)))[1:]
    return S_all, out


# --- eq. (3) in each window ---------------------------------------------------------------


def solve_window(
    Z: complex,
    W: float,
    ref: float,
    params: HeadingParams,
    parts: tuple[FloatArray, FloatArray] | None = None,
) -> tuple[float, float]:
    """:func:`solve_windows` for one window: solution (rad, near ``ref``) and information.

    ``parts``: ``cos_part, sin_part`` of the window's samples for the Gauss-Newton steps (None:
    the closed form only, in plain floats).
    """
    if parts is None:
        rot = Z * complex(math.cos(ref), -math.sin(ref))
        return ref + math.atan2(rot.imag, rot.real), W * params.info_scale
    cos_part, sin_part = parts
    ys, infos = solve_windows(
        np.array([Z]), np.array([W]), np.array([ref]), cos_part, sin_part, params
    )
    return float(ys[0]), float(infos[0])


def solve_windows(
    Z: ComplexArray,
    W: FloatArray,
    ref: FloatArray,
    cos_part: FloatArray | None,
    sin_part: FloatArray | None,
    params: HeadingParams,
) -> tuple[FloatArray, FloatArray]:
    """Minimise eq. (3) in every window at once.

    Parameters
    ----------
    Z, W : (M,) arrays
        Window sums from :func:`window_sums`.
    ref : (M,) array
        Unwrapped reference (rad); each solution is taken on the branch nearest to it.
    cos_part, sin_part : (M·block, 4) arrays or None
        The δ-free parts of ``q_H1_H2(δ) = cos(δ/2)·cos_part + sin(δ/2)·sin_part`` of the
        windows' samples (:meth:`magfree.stages.hinge.Hinge.quat_parts`), for the Gauss-Newton
        steps on the Euler residuals; None skips them.
    params : HeadingParams

    Returns
    -------
    delta, info : (M,) arrays
        Solution (rad, unwrapped near ``ref``) and information (1/rad²) of each window.
    """
    # closed-form global minimum of the chord form of eq. (3)
    delta = ref + np.angle(Z * np.exp(-1j * ref))
    info = W * params.info_scale
    if cos_part is None or sin_part is None or params.gauss_newton_steps <= 0 or len(Z) == 0:
        return delta, info
    m = len(Z)
    # samples without orientation (dropouts) contribute nothing: both parts 0 give β = γ = 0
    cos_w = np.nan_to_num(cos_part).reshape(m, params.block, 4)  # (M, block, 4): per window
    sin_w = np.nan_to_num(sin_part).reshape(m, params.block, 4)
    H = np.zeros(m)
    for step in range(params.gauss_newton_steps + 1):
        # eq. (3): e(δ) = Σ β² + γ²; Gauss-Newton: δ ← δ − Σ(β β' + γ γ') / Σ(β'² + γ'²)
        beta, gamma, dbeta, dgamma = constraint.residuals(cos_w, sin_w, delta[:, None])
        H = np.sum(dbeta * dbeta + dgamma * dgamma, axis=1)
        if step == params.gauss_newton_steps:
            break
        g = np.sum(beta * dbeta + gamma * dgamma, axis=1)
        ok = H > 1e-9
        delta = delta - np.clip(np.where(ok, g / np.where(ok, H, 1.0), 0.0), -0.2, 0.2)
    # information: curvature of the Euler cost at the solution, per unit constraint noise
    return delta, H * params.info_scale


# --- Kalman filter of the random walk, smoother, rating ------------------------------------


def kalman_step(x: float, P: float, y: float, info: float, q: float) -> tuple[float, float]:
    """One step of :func:`kalman_filter`: predict (``P + q``), then update with ``y``, ``info``."""
    Pp = P + q
    P = Pp / (info * Pp + 1.0)
    K = P * info
    return (1.0 - K) * x + K * y, P


def kalman_filter(
    y: FloatArray, info: FloatArray, params: HeadingParams, x0: float, p0: float
) -> tuple[FloatArray, FloatArray]:
    """Causal Kalman filter of a random walk observed by ``y`` with information ``info``.

    ``P_k = (P_{k-1} + q) / (info_k (P_{k-1} + q) + 1)``, ``K_k = P_k info_k``,
    ``x_k = (1 - K_k) x_{k-1} + K_k y_k``, from ``x_{-1} = x0``, ``P_{-1} = p0``.

    Returns
    -------
    x, P : (M,) arrays
        Filtered state (rad) and variance (rad²) after each window.
    """
    q = params.q
    one = np.ones_like(info)
    P = _scan.mobius_scan(one, q * one, info, 1.0 + info * q, p0)
    K = P * info
    x = _scan.affine_scan(1.0 - K, K * y, x0)
    return x, P


def rts_smoother(
    x: FloatArray, P: FloatArray, params: HeadingParams
) -> tuple[FloatArray, FloatArray]:
    """Rauch–Tung–Striebel smoothing of :func:`kalman_filter`'s output (offline).

    ``C_k = P_k / (P_k + q)``, ``xs_k = C_k xs_{k+1} + (1 - C_k) x_k``,
    ``Ps_k = C_k² Ps_{k+1} + P_k - C_k² (P_k + q)``.
    """
    if len(x) < 2:
        return x, P
    C = P / (P + params.q)
    Cr = C[-2::-1]
    xs = _scan.affine_scan(Cr, ((1.0 - C) * x)[-2::-1], x[-1])[::-1]
    Ps = _scan.affine_scan(Cr**2, (P - C**2 * (P + params.q))[-2::-1], P[-1])[::-1]
    return np.append(xs, x[-1]), np.append(Ps, P[-1])


def rating_from_variance(var: FloatArray, params: HeadingParams) -> FloatArray:
    """Certainty 0..1 from the variance of δ: ``1 / (1 + var / σ_r²)``."""
    return 1.0 / (1.0 + var / params.rating_var)


def _wrap(a: float) -> float:
    """Angle wrapped to [-π, π) the way :func:`numpy.unwrap` does (+π kept for positive steps)."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    if w == -math.pi and a > 0:
        w = math.pi
    return w
