"""Do the two sensors' files belong together? Identical data and files out of sync.

Two checks on a pair of sensors, before anything is tracked (``magfree.track``, offline and
causal, ``HingeTracker`` on its first seconds, and every command through them):

- **The same data twice** (:func:`same_data`): the gyroscopes and the accelerometers of both
  sensors agree to within 0.1 % (RMS of the difference against the RMS of the signal) — the
  same file given twice, or one sensor's data copied. Two real sensors never agree so well:
  even on one rigid body, sensor noise (≈ 0.005 rad/s) and bias (≈ 0.01 rad/s) alone are
  0.5–2 % of a moving gyroscope's RMS, and a hinge's relative rotation adds more. No joint
  angle can come from it.
- **Files out of sync** (:func:`estimate_lag`, hinge axes given): for a hinge, the parts of
  the two angular velocities perpendicular to the axis are the same vector seen from either
  side, so ``‖ω1 × j1‖ = ‖ω2 × j2‖`` at every instant (Seel et al. 2012, the gyroscope
  constraint of axis estimation), whatever the joint angle and the heading. It holds at zero
  lag only: the mismatch ``D(τ) = Σ (s1(t) − s2(t + τ))² / Σ (s1² + s2²)`` of the two
  (demeaned, 0.5 s moving-average) scalars ``s_k = ‖ω_k × j_k‖`` is computed for every lag
  ``|τ| ≤ min(30 s, N/3)`` by FFT cross-correlation. When ``D`` is clearly smallest at a lag
  beyond ``max(2 samples, 10 ms)`` — at most half of ``D(0)`` and at most 0.5 there — the files
  are not synchronised and tracking is refused, naming the lag. When ``D`` is flat (segment 1
  still, the axes wrong, soft tissue that shakes the sensors, files from different sessions)
  the lag is not identifiable and nothing is said (other checks speak then).

  Measured (``D(best)/D(0)`` as the ratio ``D(0)/D(best)``): on the real recordings (DIODEM
  trial1 rigid and soft tissue, three hinge pairs; OpenAXES circles with the estimated axes)
  the best lag is 0 or ±1 sample, ratio ≤ 1.04 beyond 2 samples; on simulated hinges (default,
  soft tissue with 0.03 rad wobble, robot-like motion; 40, 100, 1000 Hz; three seeds) the best
  lag away from 0 has a ratio ≤ 1.1. With imu2 shifted by 2 s the ratio is 16–3400 on the real
  recordings and 7–1450 simulated (2.2–2.6 with the strong simulated wobble); the lag found is
  the shift within one sample.

  Recordings of two minutes or more are judged in 60 s windows too: a lag that only part of
  the recording shows (samples lost in one file without time columns — 0.5 s lost mid-way in
  a 300 s simulated recording is caught in 10 of 12 cases, not with the strong wobble — or
  clocks drifting apart) is refused naming the window; clean 300 s simulated recordings
  (default, soft tissue, robot-like, 1000 Hz; three seeds each) pass.

  For a two-axis joint (``dof=2``) there is no such scalar: the middle segment's angular
  velocity is ``ω1 + α̇ j1`` seen from sensor 1 and ``ω2 − β̇ j2`` seen from sensor 2, and no
  function of one sensor's gyroscope and its axis alone is the same on both sides whatever
  ``α̇``, ``β̇`` and the angle between the axes; the lag is not checked there.

- **Not one hinge at all** (:mod:`magfree.inputs.hinge_match`, hinge axes given): no lag fits
  and the vectors ``ω_k × j_k``, averaged over 0.5 s before their norms, do not agree (files
  never recorded together, sensors not on the two segments): refused.
- **Files in the other order than the axes** (:func:`swapped_axes`): the same scalar at zero
  lag, with the axes swapped between the sensors, plainly fits (``D ≤ 0.25`` and at most half
  of the given assignment's ``D ≥ 0.3``): refused. Where both axes are the same vector in their
  frames (DIODEM) there is nothing to tell; simulated, the files swapped give ``D`` 0.6–1.1
  as given and 0.00–0.09 swapped (soft tissue 0.26–0.47: not caught).
- **The signs of the given axes** (:func:`sign_agreement`, hinge axes given): ``q_S1_S2`` must
  map ``axis2`` onto ``axis1``, and the gyroscopes tell whether the given pair does, without
  any heading (``stages.axes_sign``, eq. S1): with ``v_k`` the vertical in sensor ``k``'s frame
  (here: the accelerometer over 1 s) and ``n_k = v_k × j_k``, a hinge has ``ω1·n1 = ω2·n2``
  (both are the rate at which the axis leaves the horizontal), the flipped pair
  ``ω1·n1 = −ω2·n2``. The correlation of the two (2 s means removed) is +0.84…+1.00 on the
  DIODEM pairs, +0.45…+0.55 on the OpenAXES circles, +0.77…+0.91 on simulated hinges, near
  0 (+0.02…+0.22) where the axis hardly leaves the horizontal or soft tissue shakes the sensors,
  and exactly its negative with one axis flipped. At −0.3 or below the pair is refused: one
  axis's sign is wrong (the constraint alone can miss it: the demo's hinge with ``axis2``
  negated fits with a median residual of 8.8°, below the 12° limit).

All of them are part of the plausibility judgement: ``Settings(check_units=False)`` (the CLI's
``--no-unit-check``) leaves them out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from .hinge_match import fits_with_bias, hinge_match, hinge_message, perp_norm

FloatArray = NDArray[np.float64]

SANE = 1e5  # rad/s, m/s²: rows with a larger value (beyond any full scale) are left out
SAME_TOLERANCE = 1e-3  # RMS difference / RMS signal below which two sensors hold the same data
LAG_SMOOTH = 0.5  # s: moving average of the scalars before the lag is sought
LAG_MAX = 30.0  # s: the largest lag sought (and at most a third of the recording)
LAG_TOLERANCE_S = 0.01  # s: a lag up to max(2 samples, this) is "in sync"
LAG_TOLERANCE_SAMPLES = 2
LAG_RATIO = 2.0  # D(0) / D(best) at least this ...
LAG_MAX_MISMATCH = 0.5  # ... and D(best) at most this for a lag to count as identified
LAG_RATE = 50.0  # Hz: faster recordings are decimated (after the moving average) to about this
SENSOR_NAMES = ("sensor 1 (gyr1, acc1)", "sensor 2 (gyr2, acc2)")
SIGN_VERTICAL_S = 1.0  # s: the accelerometer's moving average taken as the vertical
SIGN_MEAN_S = 2.0  # s: moving means removed from ω·n (gyroscope biases, slow drifts)
SIGN_REFUSE = -0.3  # correlation at or below which the given pairing of signs is refused


def _rms(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def same_data(
    gyr1: FloatArray, acc1: FloatArray, gyr2: FloatArray, acc2: FloatArray
) -> float | None:
    """The relative RMS difference of the two sensors' data ``(N, 3)`` if it is below
    :data:`SAME_TOLERANCE` (both gyroscope and accelerometer), else None.

    Rows with a NaN in either sensor are left out; None without at least 10 common rows.
    """
    head = slice(0, 1000)  # the usual case, two different sensors, decided on the first rows
    with np.errstate(invalid="ignore", over="ignore"):
        d = np.abs(gyr1[head] - gyr2[head]) + np.abs(acc1[head] - acc2[head])
        if np.nanmax(d, initial=0.0) > 1.0:  # rad/s + m/s²: far beyond any tolerance
            return None
    rows = np.hstack((gyr1, acc1, gyr2, acc2))
    with np.errstate(invalid="ignore"):  # NaN rows compare False
        ok = np.all(np.abs(rows) < SANE, axis=1)  # no NaN, nothing beyond any full scale
    if int(ok.sum()) < 10:
        return None
    worst = 0.0
    for x, y in ((gyr1[ok], gyr2[ok]), (acc1[ok], acc2[ok])):
        scale = max(_rms(x), _rms(y))
        if scale == 0.0:
            return None  # a dead sensor: refused elsewhere
        worst = max(worst, _rms(x - y) / scale)
        if worst > SAME_TOLERANCE:
            return None
    return worst


@dataclass(frozen=True)
class LagEstimate:
    """The lag at which the hinge's gyroscope constraint fits best (:func:`estimate_lag`).

    Attributes
    ----------
    lag_s : float
        s; > 0: sensor 2 runs late (its sample at ``t + lag`` belongs with sensor 1's at t).
    mismatch_best, mismatch_zero : float
        ``D`` at that lag and at zero lag (0: a perfect fit; about 1: no relation).
    identified : bool
        Whether the data clearly fit best at ``lag_s`` (see the module).
    """

    lag_s: float
    mismatch_best: float
    mismatch_zero: float
    identified: bool

    def out_of_sync(self, rate: float) -> bool:
        """Whether an identified lag exceeds ``max(2 samples, 10 ms)`` at ``rate`` Hz."""
        tolerance = max(LAG_TOLERANCE_SAMPLES / rate, LAG_TOLERANCE_S)
        return self.identified and abs(self.lag_s) > tolerance


def _smooth(s: FloatArray, width: int) -> tuple[FloatArray, FloatArray]:
    """Demeaned moving average of ``s`` ``(N,)`` over ``width`` samples, NaN-aware, and the
    weight of each sample (0 where ``s`` is NaN)."""
    ok = np.isfinite(s)
    x = np.where(ok, s, 0.0)
    m = ok.astype(np.float64)
    if width > 1:
        x = uniform_filter1d(x, width, mode="nearest")
        m = uniform_filter1d(m, width, mode="nearest")
        x = np.divide(x, m, out=np.zeros_like(x), where=m > 0.5)
        m = (m > 0.5).astype(np.float64)
    mean = float((x * m).sum() / max(m.sum(), 1.0))
    return (x - mean) * m, m


def lag_curve(
    gyr1: FloatArray,
    gyr2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    rate: float,
    max_lag: float = LAG_MAX,
) -> tuple[FloatArray, float] | None:
    """The mismatch ``D(τ)`` of ``‖ω1 × j1‖ = ‖ω2 × j2‖`` (module docstring) for every lag
    ``τ = k / r``, ``k = −K … K`` (``K`` samples: ``min(max_lag s, N/3)``), and the rate ``r``
    (Hz) of the lags: ``(D (2K + 1,), r)``, ``D[K]`` at zero lag; None when the recording is
    too short (under 3 s) or one of the scalars does not vary. Gyroscopes ``(N, 3)``, rad/s;
    unit axes ``(3,)``.
    """
    width = max(1, round(LAG_SMOOTH * rate))
    x, mx = _smooth(perp_norm(gyr1, axis1), width)
    y, my = _smooth(perp_norm(gyr2, axis2), width)
    step = max(1, int(rate // LAG_RATE))  # decimate fast recordings: the average smoothed them
    x, mx, y, my = x[::step], mx[::step], y[::step], my[::step]
    r = rate / step
    n = len(x)
    maxlag = int(min(max_lag * r, n // 3))
    if n < 3 * r or maxlag < 1 or not (x.any() and y.any()):
        return None
    size = 1 << math.ceil(math.log2(2 * n))
    f = {k: np.fft.rfft(v, size) for k, v in (("x", x), ("y", y), ("mx", mx), ("my", my))}
    f["xx"], f["yy"] = np.fft.rfft(x * x, size), np.fft.rfft(y * y, size)

    def lags(spectrum: NDArray[np.complex128]) -> FloatArray:
        # c[τ] = Σ_t a[t] b[t + τ] for τ = -maxlag..maxlag, from conj(F a)·F b
        full = np.fft.irfft(spectrum, size)
        return np.concatenate((full[size - maxlag :], full[: maxlag + 1]))

    sxy = lags(np.conj(f["x"]) * f["y"])
    # Σ s1² + Σ s2² over each lag's overlap
    energy = lags(np.conj(f["xx"]) * f["my"] + np.conj(f["mx"]) * f["yy"])
    d = np.where(energy > 0, (energy - 2.0 * sxy) / np.where(energy > 0, energy, 1.0), 1.0)
    return d, r


def estimate_lag(
    gyr1: FloatArray,
    gyr2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    rate: float,
) -> LagEstimate | None:
    """The lag between two gyroscopes ``(N, 3)`` (rad/s) of a hinge with unit axes ``axis1``
    (S1), ``axis2`` (S2) at ``rate`` Hz, from ``‖ω1 × j1‖ = ‖ω2 × j2‖`` (module docstring);
    None when the recording is too short (under 3 s) or one of the scalars does not vary.
    """
    curve = lag_curve(gyr1, gyr2, axis1, axis2, rate)
    return None if curve is None else lag_of_curve(*curve)


def lag_of_curve(d: FloatArray, r: float) -> LagEstimate:
    """The lag at which the mismatch ``d`` of :func:`lag_curve` (lags at ``r`` Hz) is least."""
    maxlag = len(d) // 2
    k = int(np.argmin(d))
    shift = float(k - maxlag)
    if 0 < k < len(d) - 1:  # parabola through the minimum and its neighbours: sub-sample lag
        den = d[k - 1] - 2.0 * d[k] + d[k + 1]
        if den > 0:
            shift += 0.5 * (d[k - 1] - d[k + 1]) / den
    best, zero = float(d[k]), float(d[maxlag])
    identified = best <= LAG_MAX_MISMATCH and zero >= LAG_RATIO * best
    return LagEstimate(shift / r, best, zero, bool(identified))


def sign_agreement(
    gyr1: FloatArray,
    acc1: FloatArray,
    gyr2: FloatArray,
    acc2: FloatArray,
    axis1: FloatArray,
    axis2: FloatArray,
    rate: float,
) -> float:
    """Correlation of ``ω1·(v1 × axis1)`` and ``ω2·(v2 × axis2)`` (module docstring): about +1
    for a hinge with the right signs, −1 with one axis flipped, near 0 without evidence; NaN
    without usable samples. Arrays ``(N, 3)`` in rad/s and m/s², unit axes ``(3,)``."""
    width = max(1, round(SIGN_VERTICAL_S * rate))
    step = max(1, int(rate // LAG_RATE))  # a correlation: every step-th sample is enough
    mean = max(1, round(SIGN_MEAN_S * rate / step))
    p = []
    for gyr, acc, axis in ((gyr1, acc1, axis1), (gyr2, acc2, axis2)):
        v = uniform_filter1d(np.nan_to_num(acc), width, axis=0, mode="nearest")[::step]
        norm = np.sqrt(np.einsum("ij,ij->i", v, v))
        # ω·(v × j) = v·(j × ω): one product with the fixed j × ω, then normalised by |v|
        jw = np.cross(axis, np.nan_to_num(gyr[::step]))
        x = np.einsum("ij,ij->i", v, jw) / np.where(norm > 0, norm, 1.0)
        p.append(x - uniform_filter1d(x, mean, mode="nearest"))
    ok = np.isfinite((gyr1[::step] + gyr2[::step] + acc1[::step] + acc2[::step]) @ np.ones(3))
    p1, p2 = p[0][ok], p[1][ok]
    den = math.sqrt(float(p1 @ p1) * float(p2 @ p2))
    return float(p1 @ p2) / den if den > 0 else math.nan


def sign_message(r: float) -> str:
    """The one-line refusal for given axes whose signs do not pair (correlation ``r``)."""
    return (
        "axis1/axis2: the signs of the given axes do not pair: the gyroscopes turn the axis out "
        f"of the horizontal in opposite senses on the two sides (correlation {r:+.2f} of "
        "ω1·(v1 × axis1) and ω2·(v2 × axis2); near +1 for a hinge): negate one of them "
        "(q_S1_S2 must map axis2 onto axis1)"
    )


LAG_WINDOW = 60.0  # s: recordings of two windows or more are also judged window by window


def lag_in_windows(
    gyr1: FloatArray, gyr2: FloatArray, axis1: FloatArray, axis2: FloatArray, rate: float
) -> tuple[float, float, LagEstimate] | None:
    """The first 60 s window (start, end: s) in which the sensors are plainly out of sync, and
    its lag, for recordings of two windows or more (samples lost in one file without time
    columns, clocks that drift apart: the lag changes along the recording); else None."""
    n = round(LAG_WINDOW * rate)
    if len(gyr1) < 2 * n:
        return None
    for a in range(0, len(gyr1) - n + 1, n):
        b = a + n if a + 2 * n <= len(gyr1) else len(gyr1)  # the last window takes the rest
        lag = estimate_lag(gyr1[a:b], gyr2[a:b], axis1, axis2, rate)
        if lag is not None and lag.out_of_sync(rate):
            return a / rate, b / rate, lag
    return None


def window_message(start: float, end: float, lag: LagEstimate, names: tuple[str, str]) -> str:
    """The one-line refusal for a part of the recording out of sync (:func:`lag_in_windows`)."""
    late, early = (names[1], names[0]) if lag.lag_s > 0 else (names[0], names[1])
    return (
        f"{late} runs {abs(lag.lag_s):.2f} s late against {early} at t = {start:.0f}–{end:.0f} s "
        f"(the hinge's gyroscope constraint fits there at that lag, mismatch "
        f"{100 * lag.mismatch_best:.0f} %, not at zero lag, {100 * lag.mismatch_zero:.0f} %), "
        "while the recording as a whole fits at zero lag: samples lost in one file without "
        "time columns, or clocks that drift apart; align the times"
    )


def zero_lag_mismatch(
    gyr1: FloatArray, gyr2: FloatArray, axis1: FloatArray, axis2: FloatArray, rate: float
) -> float:
    """``D(0)`` of :func:`estimate_lag`: how far ``‖ω1 × j1‖ = ‖ω2 × j2‖`` is from holding
    (0: exactly, about 1: no relation); NaN without usable samples."""
    width = max(1, round(LAG_SMOOTH * rate))
    x = _smooth(perp_norm(gyr1, axis1), width)[0]
    y = _smooth(perp_norm(gyr2, axis2), width)[0]
    energy = float(x @ x + y @ y)
    return float(((x - y) ** 2).sum()) / energy if energy > 0 else math.nan


SWAP_MISMATCH = 0.3  # D(0) of the given axes at least this ...
SWAP_BETTER = 0.5  # ... and the swapped axes' D(0) at most this share of it (and ≤ 0.25)


def swapped_axes(
    gyr1: FloatArray, gyr2: FloatArray, axis1: FloatArray, axis2: FloatArray, rate: float
) -> tuple[float, float] | None:
    """``(D given, D swapped)`` when the gyroscopes plainly fit ``axis2`` on sensor 1 and
    ``axis1`` on sensor 2 rather than the given assignment (the files in the other order than
    the axes), else None."""
    given = zero_lag_mismatch(gyr1, gyr2, axis1, axis2, rate)
    if not given >= SWAP_MISMATCH:
        return None
    other = zero_lag_mismatch(gyr1, gyr2, axis2, axis1, rate)
    if other <= min(SWAP_BETTER * given, 0.25):
        return given, other
    return None


def swap_message(d: tuple[float, float], names: tuple[str, str]) -> str:
    """The one-line refusal for axes that fit the other sensors."""
    return (
        f"axis1/axis2 fit the other sensors: the gyroscopes of {names[0]} and {names[1]} match "
        f"the hinge with axis2 on the first and axis1 on the second (mismatch "
        f"{100 * d[1]:.0f} %, as given {100 * d[0]:.0f} %): the files are in the other order "
        "than the axes; swap the files or the axes"
    )


def lag_message(lag: LagEstimate, names: tuple[str, str]) -> str:
    """The one-line refusal for files out of sync by ``lag`` (``names``: the two sensors)."""
    late, early = (names[1], names[0]) if lag.lag_s > 0 else (names[0], names[1])
    return (
        f"{late} runs {abs(lag.lag_s):.2f} s late against {early}: the hinge's gyroscope "
        f"constraint |ω1 × axis1| = |ω2 × axis2| fits there (mismatch "
        f"{100 * lag.mismatch_best:.0f} %) and not at zero lag ({100 * lag.mismatch_zero:.0f} %), "
        "so the files are not synchronised: align their times (or, if the axes are wrong, "
        "correct them)"
    )


def same_message(difference: float, names: tuple[str, str]) -> str:
    """The one-line refusal for two sensors that hold the same data."""
    how = "identical" if difference == 0.0 else f"within {100 * difference:.2g} % of each other"
    return (
        f"{names[0]} and {names[1]} hold the same data (gyroscope and accelerometer {how}): the "
        "same file given twice, or one sensor's data copied; two sensors on the two segments "
        "are needed"
    )


def check_pair(
    gyr1: FloatArray,
    acc1: FloatArray,
    gyr2: FloatArray,
    acc2: FloatArray,
    rate: float,
    axis1: FloatArray | None = None,
    axis2: FloatArray | None = None,
    *,
    dof: int = 1,
    names: tuple[str, str] = SENSOR_NAMES,
) -> None:
    """Refuse a pair of sensors that hold the same data, or (hinge axes given, ``dof=1``)
    whose files are out of sync, that do not move like the two sides of the hinge at all
    (:mod:`magfree.inputs.hinge_match`) or whose given axes' signs do not pair. Arrays ``(N, 3)`` in
    rad/s and m/s², NaN for dropouts.

    Raises
    ------
    ValueError
        One line naming the two sensors (``names``) and the problem.
    """
    same = same_data(gyr1, acc1, gyr2, acc2)
    if same is not None:
        raise ValueError(same_message(same, names))
    if axis1 is None or axis2 is None or dof != 1:
        return
    lag = estimate_lag(gyr1, gyr2, axis1, axis2, rate)
    if lag is not None and lag.out_of_sync(rate):
        if not fits_with_bias(gyr1, gyr2, axis1, axis2, rate, lag.lag_s):  # (uncalibrated)
            raise ValueError(lag_message(lag, names))
    late = lag_in_windows(gyr1, gyr2, axis1, axis2, rate)
    if late is not None:
        raise ValueError(window_message(*late, names))
    swapped = swapped_axes(gyr1, gyr2, axis1, axis2, rate)
    if swapped is not None:
        raise ValueError(swap_message(swapped, names))
    match = hinge_match(gyr1, gyr2, axis1, axis2, rate)  # no lag fits: not one hinge at all?
    if match is not None and match.not_a_hinge:
        raise ValueError(hinge_message(match, names))
    r = sign_agreement(gyr1, acc1, gyr2, acc2, axis1, axis2, rate)
    if r <= SIGN_REFUSE:
        raise ValueError(sign_message(r))
