"""Is the sampling rate right? The gyroscope's turns of gravity against the accelerometer's.

A time column at the wrong rate (it says 50 Hz, the data were sampled at 100 Hz; ``--rate``
off by a factor; milliseconds read as seconds) integrates every gyroscope sample over the
wrong interval, so every orientation and joint angle is wrong while the data look plausible.
The accelerometer tells, without any time: the gravity direction it sees must turn as the
gyroscope, integrated at the claimed rate, says.

The test (one sensor, at the claimed rate ``r``, for a time scale ``s``: the gyroscope
integrated over ``s / r`` per sample; ``s = 1`` the claim):

- the gyroscope is integrated (strapdown, ``s``-scaled) into ``R_s(t)``, sensor → a frame
  fixed but for the gyroscope's bias, and the accelerometer is turned into it,
  ``b_s(t) = R_s(t) a(t)``. With the right ``s`` that is gravity plus the linear
  acceleration, ``b = g + R (ω̇ × p + ω × (ω × p))`` for a sensor at ``p`` (fixed in the
  sensor's frame) from a point about which its segment turns — the centripetal and tangential
  acceleration, which the gyroscope gives (``ω`` in 0.25-s means, ``ω̇`` by differences at the
  claimed rate, so ``ω̇/s`` in true time). Without that term a pendulum's accelerometer, which
  sees gravity along the rod whatever the swing, would say the gyroscope turns too much: the
  scale fit of ``da/dt ≈ −s·ω × a`` measured 0.57–0.81 on simulated hinges at the right rate.
- the cost ``J(s)`` is the least-squares residual of ``b_s`` against a constant per 8-s
  window plus that lever term (``p`` fitted over the recording: three unknowns, linear), per
  sample. Gravity turned by the wrong angle leaves the tilt's change in the residual, so
  ``J`` is smallest near the true scale; turns about the vertical do not move gravity and
  leave ``J`` flat (no evidence, nothing said).
- both sensors share the rate: ``J`` of each is divided by its value at ``s = 1`` and the two
  are averaged. A sensor whose gravity direction turns slower than 0.1 rad/s (RMS of
  ``ω × a/|a|``, ``ω`` in 0.5-s means: soft tissue's wobble is no tilting) is left out: there
  only the gyroscope's bias (and wobble) turns gravity in the integrated frame, less the
  smaller ``s``, so a still sensor would say ``s → 0`` (a simulated 30-s rest: ``s* = 1/64``).
  ``J`` is evaluated on a grid of scales (``2^(k/3)``, extended while it falls at an end, up
  to ×64) and the best scale ``s*`` refined by a parabola in ``log s``; the
  evidence is ``ρ = J(1) / J(s*)``.

Rates: ``r_true = r / s*``. The gyroscope at the claimed rate turns gravity by ``1/s*`` of
what the accelerometer shows.

Cost: the gyroscope is summed into blocks at about 50 Hz (exact to first order in the block's
angle); recordings longer than five minutes are judged on the five 60-s pieces with the most
tilting (``Σ |ω × a|²``): 0.2–0.7 s for a 1-h recording at 100 Hz (a loaded machine), about
0.08 s per minute below five minutes. Windows are cut at dropouts and at the ends of the pieces.

Measured (``benchmarks/rate_check.py``; 33 hinge recordings: DIODEM trial1 rigid and soft
tissue, the OpenAXES circles, simulated default, soft tissue, robot-like, 40/100/1000 Hz, 15 s,
dropouts, a still thigh with a swinging, wobbling shank; three seeds): at the right rate
``ρ = 1.00``, ``s*`` 0.94–1.01 — nothing said; a constant gyroscope bias of 0.05 rad/s moves
``s*`` to about 0.9, ``ρ`` stays 1.00. Off ×0.5: ``s*`` 0.46–0.51, ``ρ`` 1.7–251, all refused;
×2: ``s*`` 1.88–1.96, ``ρ`` 1.3–137, 29 refused, 1 warned, the 15-s ones (7.5 s as claimed) not
judged; ×1.25: 19 warned, 14 not (``ρ`` from 1.07); ×0.8: 9 refused, 18 warned, 6 not.
OpenAXES circle-200, whose radius file matches neither the robot nor the carpus file at any
lag, is refused at its stated 125 Hz: its radius sensor's gyroscope and accelerometer agree at
about 65 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from .. import quat
from .quality import warn

FloatArray = NDArray[np.float64]

BLOCK_RATE = 50.0  # Hz: the gyroscope is summed into blocks of about this rate
WINDOW_S = 8.0  # s: gravity is taken as constant (in the integrated frame) over this window
LEVER_SMOOTH = 0.25  # s: moving mean of ω for the lever-arm terms
PIECE_S = 60.0  # s: recordings longer than PIECES pieces are judged on the most tilting ones
PIECES = 5
MIN_S = 10.0  # s: shorter recordings are not judged
MIN_TILT = 0.1  # rad/s: a sensor whose gravity direction turns slower (RMS) is left out
MIN_COST = 1e-8  # m²/s⁴: J(1) below this (far below any accelerometer's noise): nothing to judge
GRID_STEP = 2.0 ** (1.0 / 3.0)  # ratio between the scales of the grid
GRID_MAX = 64.0  # the grid extends at most to 1/64 .. 64


def _strapdown(rotvec: FloatArray) -> FloatArray:
    """Rotation matrices ``(C, L, 3, 3)`` of the gyroscope integrated along axis 1 of the
    per-block rotation vectors ``rotvec`` ``(C, L, 3)`` (rad; body frame): the product of the
    blocks' quaternions by a prefix scan (``log2 L`` vectorised passes)."""
    q = quat.from_rotvec(rotvec)
    k = 1
    while k < q.shape[1]:
        q[:, k:] = quat.multiply(q[:, :-k], q[:, k:])
        k *= 2
    return quat.to_matrix(quat.normalize(q))


def _skew(v: FloatArray) -> FloatArray:
    """Cross-product matrices ``(..., 3, 3)`` of ``v`` ``(..., 3)``."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        (np.stack((z, -w, y), -1), np.stack((w, z, -x), -1), np.stack((-y, x, z), -1)), -2
    )


@dataclass(frozen=True)
class _Blocks:
    """One sensor's data summed into blocks, in pieces ``(C, L, ...)``."""

    rotvec: FloatArray  # (C, L, 3) rad at s = 1
    acc: FloatArray  # (C, L, 3) m/s², block means
    centripetal: FloatArray  # (C, L, 3, 3) [ω]×²
    tangential: FloatArray  # (C, L, 3, 3) [ω̇]× at the claimed rate
    ok: NDArray[np.bool_]  # (C, L) blocks judged: no dropout, at least half a window
    lo: NDArray[np.intp]  # (C, L) first block of each block's window (within its stretch)
    hi: NDArray[np.intp]  # (C, L) one past its last
    tilt: float  # rad/s, RMS of the rate at which the gravity direction turns (ω × a/|a|, ω
    # in 0.5-s means)


def _windows(bad: NDArray[np.bool_], width: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``lo``, ``hi`` ``(C, L)``: each block's window of ``width`` blocks centred on it, cut at
    the ends of its piece and at dropouts (``bad`` ``(C, L)``), so that no window reaches over
    a gap in the integrated gyroscope."""
    length = bad.shape[1]
    idx = np.broadcast_to(np.arange(length), bad.shape)
    start = np.maximum.accumulate(np.where(bad, idx, -1), axis=1) + 1
    end = np.minimum.accumulate(np.where(bad, idx, length)[:, ::-1], axis=1)[:, ::-1]
    half = width // 2
    return np.maximum(idx - half, start), np.minimum(idx + half + 1, end)


def _window_mean(x: FloatArray, lo: NDArray[np.intp], hi: NDArray[np.intp]) -> FloatArray:
    """Means of ``x`` ``(C, L, ...)`` over each block's window ``[lo, hi)`` (by cumulative
    sums along the blocks)."""
    c = np.concatenate((np.zeros_like(x[:, :1]), np.cumsum(x, axis=1)), axis=1)
    rows = np.arange(x.shape[0])[:, None]
    count = (hi - lo).reshape(hi.shape + (1,) * (x.ndim - 2))
    return (c[rows, hi] - c[rows, lo]) / np.maximum(count, 1)


def _blocks(gyr: FloatArray, acc: FloatArray, rate: float, pieces: list[slice]) -> _Blocks:
    m = max(1, int(rate // BLOCK_RATE))
    r = rate / m
    width = max(3, round(WINDOW_S * r))
    length = min(p.stop - p.start for p in pieces) // m
    rv, ac, bad = [], [], []
    for p in pieces:
        g = gyr[p.start : p.start + length * m].reshape(length, m, 3)
        a = acc[p.start : p.start + length * m].reshape(length, m, 3)
        bad.append(~np.isfinite(g.sum(axis=(1, 2)) + a.sum(axis=(1, 2))))
        rv.append(np.nan_to_num(g.mean(axis=1)))
        ac.append(np.nan_to_num(a.mean(axis=1)))
    w = np.stack(rv)  # (C, L, 3) rad/s
    # the lever terms from the segment's motion: ω in 0.25-s means (the wobble of soft tissue
    # turns the sensor about itself, its ω̇ is no lever-arm acceleration: with it a still thigh
    # and a wobbling shank gave s* 0.77–0.95 at the right rate, 2 of 20 warned; now 0.86–0.96)
    slow = uniform_filter1d(w, max(1, round(LEVER_SMOOTH * r)), axis=1, mode="nearest")
    wdot = np.gradient(uniform_filter1d(slow, 3, axis=1, mode="nearest"), axis=1) * r
    skew = _skew(slow)
    dropped = np.stack(bad)
    lo, hi = _windows(dropped, width)
    ok = ~dropped & (hi - lo >= width // 2)
    a = np.stack(ac)[ok]
    # the segment's tilting: 0.5-s means of ω (the wobble of soft tissue averages out)
    mean = uniform_filter1d(w, max(1, round(0.5 * r)), axis=1, mode="nearest")[ok]
    turn = np.cross(mean, a / np.maximum(np.sqrt(np.einsum("ni,ni->n", a, a)), 1e-9)[:, None])
    tilt = float(np.sqrt(np.einsum("ni,ni->", turn, turn) / max(len(a), 1)))
    return _Blocks(w * (m / rate), np.stack(ac), skew @ skew, _skew(wdot), ok, lo, hi, tilt)


def _cost(b: _Blocks, s: float) -> float:
    """``J(s)`` (m²/s⁴ per block) of the module docstring; NaN without usable windows."""
    if not b.ok.any():
        return math.nan
    rot = _strapdown(b.rotvec * s)
    y = np.einsum("clij,clj->cli", rot, b.acc)
    y = y - _window_mean(y, b.lo, b.hi)
    x = rot @ (b.centripetal + b.tangential / s)  # (C, L, 3, 3): R (ω̇/s × · + ω × (ω × ·))
    x = x - _window_mean(x, b.lo, b.hi)
    y, x = y[b.ok], x[b.ok]
    normal = np.einsum("nki,nkj->ij", x, x)
    rhs = np.einsum("nki,nk->i", x, y)
    try:
        p = np.linalg.solve(normal, rhs)
    except np.linalg.LinAlgError:
        p = np.zeros(3)
    e = y - np.einsum("nij,j->ni", x, p)
    return float(np.einsum("ni,ni->", e, e)) / len(y)


def _pieces(gyr1: FloatArray, acc1: FloatArray, gyr2: FloatArray, acc2: FloatArray,
            rate: float) -> list[slice]:  # fmt: skip
    """The pieces of the recording judged: all of it, or the PIECES 60-s pieces in which the
    two sensors tilt most (``Σ |ω × a|²``)."""
    n = len(gyr1)
    size = round(PIECE_S * rate)
    if n <= PIECES * size:
        return [slice(0, n)]
    count = n // size
    step = max(1, size // 600)  # every 0.1 s is enough to rank the pieces
    tilt = np.zeros(count)
    for g, a in ((gyr1, acc1), (gyr2, acc2)):
        c = np.nan_to_num(np.cross(g[: count * size : step], a[: count * size : step]))
        tilt += np.einsum("ni,ni->n", c, c).reshape(count, -1).sum(axis=1)
    best = np.sort(np.argsort(tilt)[-PIECES:])
    return [slice(int(k) * size, (int(k) + 1) * size) for k in best]


@dataclass(frozen=True)
class RateFit:
    """What :func:`rate_scale` found.

    Attributes
    ----------
    scale : float
        ``s*``: the time scale at which the gyroscopes turn gravity as the accelerometers show
        (1: the claimed rate is right; the true rate is ``rate / scale``).
    evidence : float
        ``ρ = J(1) / J(s*)`` (1: no better scale than the claimed one).
    per_sensor : tuple of two floats
        ``J(s*) / J(1)`` of each sensor alone at the common ``s*`` (≤ 1 where it agrees); NaN
        for a sensor left out (its gravity direction turning slower than 0.1 rad/s RMS).
    """

    scale: float
    evidence: float
    per_sensor: tuple[float, float]


def rate_scale(
    gyr1: FloatArray,
    acc1: FloatArray,
    gyr2: FloatArray,
    acc2: FloatArray,
    rate: float,
) -> RateFit | None:
    """The time scale of the two sensors' data ``(N, 3)`` (rad/s, m/s², NaN for dropouts) at
    the claimed ``rate`` (Hz) by the module's test; None for recordings under 10 s or without
    tilting (``J`` not defined)."""
    if len(gyr1) < MIN_S * rate:
        return None
    pieces = _pieces(gyr1, acc1, gyr2, acc2, rate)
    blocks = [_blocks(g, a, rate, pieces) for g, a in ((gyr1, acc1), (gyr2, acc2))]
    # a sensor that hardly tilts shows nothing but its gyroscope's bias (which turns gravity
    # less, the smaller s: a still sensor would say s → 0): left out
    base = [_cost(b, 1.0) if b.tilt >= MIN_TILT else math.nan for b in blocks]
    used = [i for i in (0, 1) if math.isfinite(base[i]) and base[i] > MIN_COST]
    if not used:
        return None
    cache: dict[int, tuple[float, float]] = {
        0: (1.0 if 0 in used else math.nan, 1.0 if 1 in used else math.nan)
    }

    def cost(k: int) -> float:  # mean of the normalised costs at s = GRID_STEP**k
        if k not in cache:
            s = GRID_STEP**k
            c = [_cost(blocks[i], s) / base[i] if i in used else math.nan for i in (0, 1)]
            cache[k] = (c[0], c[1])
        return float(np.mean([cache[k][i] for i in used]))

    kmax = round(math.log(GRID_MAX) / math.log(GRID_STEP))
    lo, hi = -3, 3  # 0.5 .. 2 first
    for k in range(lo, hi + 1):
        cost(k)
    while True:
        k = min(cache, key=cost)
        if k == lo and lo > -kmax:
            lo -= 1
            cost(lo)
        elif k == hi and hi < kmax:
            hi += 1
            cost(hi)
        else:
            break
    shift = 0.0
    if lo < k < hi:  # parabola through the minimum and its neighbours, in log s
        c0, cm, cp = cost(k), cost(k - 1), cost(k + 1)
        den = cm - 2.0 * c0 + cp
        if den > 0:
            shift = 0.5 * (cm - cp) / den
    scale = GRID_STEP ** (k + shift)
    best = min(cost(k), 1.0)
    return RateFit(float(scale), 1.0 / best if best > 0 else math.inf, cache[k])


REFUSE_EVIDENCE = 1.5  # ρ at least this, with s* outside REFUSE_BAND: refused ...
REFUSE_BAND = (0.8, 1.25)
FAR_EVIDENCE = 1.3  # ... and so is ρ at least this with s* outside FAR_BAND (far off)
FAR_BAND = (0.6, 1.6)
WARN_EVIDENCE = 1.15  # ρ at least this, with s* outside WARN_BAND: warned
WARN_BAND = (0.85, 1.18)
SHOWS = 1.0 / WARN_EVIDENCE  # a sensor whose own J(s*)/J(1) is at most this shows the scale


def judge(fit: RateFit) -> str:
    """``"refuse"``, ``"warn"`` or ``"ok"`` for ``fit`` (the thresholds above)."""
    if fit.evidence >= REFUSE_EVIDENCE and not REFUSE_BAND[0] <= fit.scale <= REFUSE_BAND[1]:
        return "refuse"
    if fit.evidence >= FAR_EVIDENCE and not FAR_BAND[0] <= fit.scale <= FAR_BAND[1]:
        return "refuse"
    if fit.evidence >= WARN_EVIDENCE and not WARN_BAND[0] <= fit.scale <= WARN_BAND[1]:
        return "warn"
    return "ok"


def rate_message(fit: RateFit, rate: float, names: tuple[str, str], refused: bool) -> str:
    """The one line on a claimed ``rate`` (Hz) that ``fit`` contradicts (``names``: the two
    sensors; those whose own data show the scale are named)."""
    shown = [n for n, c in zip(names, fit.per_sensor, strict=True) if c <= SHOWS]
    who = " and ".join(shown or names)
    # one sensor alone: its own file's rate, or its gyroscope's scale
    other = ", or the gyroscope's scale wrong" if len(shown) == 1 else ""
    also = ""
    if len(shown) == 1:  # and what the other one says (one rate was given for both)
        rest = names[1 - names.index(shown[0])]
        c = fit.per_sensor[1 - names.index(shown[0])]
        said = "hardly tilts: not judged" if not math.isfinite(c) else "does not show it"
        also = f"; {rest} {said}"
    return (
        f"{who}: the gyroscope, integrated at the rate given ({rate:g} Hz), turns gravity by "
        f"{1.0 / fit.scale:.2f}× what the accelerometer shows (they agree at about "
        f"{rate / fit.scale:.3g} Hz; J(1)/J(best) = {fit.evidence:.2f}{also}): is the time "
        "column / "
        f"the rate right? (data sampled at another rate, a time column in other units, --rate "
        f"wrong{other})"
        + (
            ": correct it (or --no-unit-check / Settings(check_units=False))"
            if refused
            else ": the evidence is thin, the output may be off"
        )
    )


def check_rate(
    gyr1: FloatArray,
    acc1: FloatArray,
    gyr2: FloatArray,
    acc2: FloatArray,
    rate: float,
    names: tuple[str, str] = ("sensor 1 (gyr1, acc1)", "sensor 2 (gyr2, acc2)"),
) -> RateFit | None:
    """Refuse (``ValueError``) or warn (:class:`~magfree.inputs.quality.MagfreeWarning`) when
    the two sensors' data ``(N, 3)`` (rad/s, m/s², NaN for dropouts) contradict the claimed
    ``rate`` (Hz) by :func:`judge`; returns the fit (None when not judged)."""
    fit = rate_scale(gyr1, acc1, gyr2, acc2, rate)
    if fit is None:
        return None
    verdict = judge(fit)
    if verdict == "refuse":
        raise ValueError(rate_message(fit, rate, names, True))
    if verdict == "warn":
        warn(rate_message(fit, rate, names, False))
    return fit
