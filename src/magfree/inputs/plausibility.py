"""Plausibility of raw sensor signals: units, full scale, dead sensors — one rule for all callers.

The same rule serves :func:`magfree.track`, :class:`magfree.HingeTracker`, the file readers
behind ``magfree track``/``batch``/``evaluate`` and ``magfree stream``; only the consequence of a
unit contradiction differs (the CLI stops and names the flag, the library warns). For a stream
of samples, :class:`magfree.inputs.stream_watch.StreamWatch` applies it.

The rule, for one ``(N, 3)`` signal in its declared unit (judged in SI: rad/s, m/s²):

1. **Beyond full scale** — a sample with a component beyond ``FULL_SCALE`` (1000 rad/s ≈
   57 000 °/s, 10 000 m/s² ≈ 1000 g: generous bounds above the range of any IMU sold) is no
   measurement: it is a dropout (NaN), warned with its line or time. Components are compared,
   not norms, so no value (``1e300`` included) can overflow the check.
2. **Unit of the gyroscope** (declared rad/s), judged on the bulk: it is deg/s when the median
   ``|ω|`` exceeds 10 rad/s, or when more than ``max(5, 0.1 %)`` of the samples exceed 35 rad/s
   (2000 °/s, the range of common MEMS gyroscopes). Fewer samples beyond 35 rad/s are glitches:
   dropouts, warned.
3. **Unit of the accelerometer**, judged on the median norm: read as m/s², a median of 0.5..2
   is g and 500..2000 is mg; read as g or mg, 5..20 is m/s² (and, read as g, 500..2000 is mg).
   Another median far from gravity (outside 4..25 m/s²) is warned about. Samples beyond
   160 m/s² (16 g, the range of common IMU accelerometers), when as few as in step 2, are
   glitches: dropouts, warned; more are kept (a high-g accelerometer).
4. **Gyroscope against accelerometer** (a sensor, at a known rate): the gravity direction
   seen by the accelerometer turns as the gyroscope says, ``da/dt ≈ −ω × a``; the least-squares
   scale ``k`` of that fit is about 1 in rad/s (0.5–4.2 on the recordings we have) and about
   1/57 when deg/s are read as rad/s. ``k`` in 0.005..0.1 with a fit that explains at least 2 %
   of ``da/dt`` is deg/s — this catches slow motion recorded in deg/s, whose magnitudes look
   like rad/s (:func:`gyro_scale`); read as deg/s, ``k`` in 15..1000 is rad/s. ``k`` in
   −10..−0.2 over 10 s or more (fit ≥ 5 %) is a left-handed frame: two axes swapped, or one
   axis's sign flipped. An accelerometer turned against its gyroscope (a 3×3 fit explaining
   ``da/dt`` far better than ``k``) is refused (:mod:`magfree.inputs.frame`).
5. **Dead sensor** — an accelerometer whose median norm is below 0.5 m/s² (no gravity), or a
   channel constant in every sample (the sensor, its gyroscope, its accelerometer, one axis).
6. **Frozen runs** — identical rows (all six channels) for 0.25 s and 10 samples or more: the
   repeats are dropouts, warned with the spans (:mod:`magfree.inputs.frozen`).

Steps 2–4 and 6 are the *unit check* (``check=False`` leaves them out: ``--no-unit-check``);
steps 1 and 5 always apply. Step 4's frame test refuses (``ValueError``) in the library too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import quality
from .frame import FRAME_MIN_S, frame_message, gyro_frame
from .frozen import frozen_message, frozen_rows, frozen_runs
from .quality import warn

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Where = Callable[[NDArray[np.intp]], str]

GRAVITY = quality.GRAVITY  # m/s², the standard g used for the unit "g"
GYR_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
ACC_UNITS = {"m/s^2": 1.0, "g": GRAVITY, "mg": GRAVITY / 1000.0}
UNITS = {"gyr": GYR_UNITS, "acc": ACC_UNITS}
SI = {"gyr": "rad/s", "acc": "m/s^2"}
WHAT = {"gyr": "gyroscope", "acc": "accelerometer"}
FLAG = {"gyr": "--gyr-unit", "acc": "--acc-unit"}

FULL_SCALE = {"gyr": 1000.0, "acc": 10000.0}  # rad/s, m/s²: beyond any real IMU
GYR_PLAUSIBLE = 35.0  # rad/s: 2000 °/s
PLAUSIBLE = {"gyr": GYR_PLAUSIBLE, "acc": 160.0}  # rad/s, m/s²: common full scales (16 g)
PLAUSIBLE_TEXT = {"gyr": "35 rad/s (2000 °/s)", "acc": "160 m/s² (16 g)"}
GYR_MEDIAN_MAX = 10.0  # rad/s
GLITCH_COUNT = 5  # at most this many samples beyond GYR_PLAUSIBLE ...
GLITCH_FRACTION = 0.001  # ... or this fraction of them are glitches, more are a unit
ACC_GRAVITY_RANGE = (4.0, 25.0)  # m/s²: a median norm outside is warned about
DEAD_ACC = 0.5  # m/s²: a median accelerometer norm below this has no gravity


@dataclass(frozen=True)
class UnitCheck:
    """What :func:`judge_unit` found in one signal.

    Attributes
    ----------
    kind : {"gyr", "acc"}
    unit : str
        The declared unit.
    median : float
        Median norm of the trusted samples, in SI (rad/s, m/s²); NaN without any.
    likely : str or None
        The unit the bulk of the data is in, when it contradicts ``unit`` (else None).
    evidence : str
        Why ``likely`` (for messages), e.g. ``"have a median norm of 1"``.
    beyond_full_scale : (N,) bool array
        Samples with a component beyond ``FULL_SCALE``.
    glitches : (N,) bool array
        A few samples beyond the common full scale (35 rad/s, 160 m/s²) in data whose bulk
        is plausible.
    dead : str
        Why the signal cannot come from a working sensor, or "".
    """

    kind: str
    unit: str
    median: float
    likely: str | None
    evidence: str
    beyond_full_scale: BoolArray
    glitches: BoolArray
    dead: str

    @property
    def untrusted(self) -> BoolArray:
        """``(N,)`` samples that are no measurement: to be taken as dropouts."""
        return self.beyond_full_scale | self.glitches


def _likely_acc(unit: str, med: float) -> str | None:
    """The accelerometer unit a median norm ``med`` (in the declared ``unit``) plainly is."""
    if unit == "m/s^2":
        if 0.5 <= med <= 2.0:
            return "g"
        if 500.0 <= med <= 2000.0:
            return "mg"
    elif unit in ("g", "mg") and 5.0 <= med <= 20.0:
        return "m/s^2"
    elif unit == "g" and 500.0 <= med <= 2000.0:
        return "mg"
    elif unit == "mg" and 0.5 <= med <= 2.0:
        return "g"
    return None


def judge_unit(x: ArrayLike, kind: str, unit: str, check: bool = True) -> UnitCheck:
    """Judge one signal ``x`` ``(N, 3)``, in ``unit``, by the module's rule (no side effects).

    Parameters
    ----------
    x : (N, 3) array-like
        Gyroscope (``kind="gyr"``) or accelerometer (``kind="acc"``) samples in ``unit``;
        NaN marks a missing sample.
    kind : {"gyr", "acc"}
    unit : str
        ``"rad/s"``/``"deg/s"`` or ``"m/s^2"``/``"g"``/``"mg"``.
    check : bool
        Judge the unit (steps 2–3); False keeps only the full-scale and dead-sensor steps.
    """
    x = np.asarray(x, dtype=np.float64)
    factor = UNITS[kind][unit]
    n = len(x)
    peak = _peak(x)  # NaN rows stay NaN
    with np.errstate(invalid="ignore"):
        beyond = peak > FULL_SCALE[kind] / factor  # NaN compares False: no overflow anywhere
    ok = np.isfinite(peak) & ~beyond
    v = x if ok.all() else x[ok]
    # every component ≤ FULL_SCALE: the norms cannot overflow
    norms = np.sqrt(v[:, 0] ** 2 + v[:, 1] ** 2 + v[:, 2] ** 2) * factor
    med = float(np.median(norms)) if norms.size else math.nan
    likely, evidence = None, ""
    glitches = np.zeros(n, dtype=bool)
    over = norms > PLAUSIBLE[kind]
    count = int(over.sum())
    few = count <= max(GLITCH_COUNT, GLITCH_FRACTION * norms.size)
    if check and norms.size and kind == "acc":
        likely = _likely_acc(unit, med / factor)
        evidence = f"have a median norm of {med / factor:.3g}"
    elif check and norms.size and unit == "rad/s":
        if med > GYR_MEDIAN_MAX:
            likely, evidence = "deg/s", f"have a median |ω| of {med:.3g}"
        elif not few:
            likely = "deg/s"
            evidence = (
                f"exceed {GYR_PLAUSIBLE:g} rad/s in {count} of {norms.size} samples (up to "
                f"|ω| = {float(norms.max()):.4g})"
            )
    if check and likely is None and count and few:
        glitches[np.flatnonzero(ok)[over]] = True
    dead = ""
    if not norms.size and n:
        dead = (
            f"no sample within the full scale of any real {WHAT[kind]}"
            if beyond.any()
            else f"every sample is missing (NaN), {n} samples"
        )
    elif kind == "acc" and likely is None and med < DEAD_ACC:
        dead = (
            f"median norm {med:.3g} m/s², far below gravity (9.81 m/s²): the accelerometer is "
            "dead or not connected"
        )
    return UnitCheck(kind, unit, med, likely, evidence, beyond, glitches, dead)


def _peak(x: FloatArray) -> FloatArray:
    """``(N,)`` largest absolute component of each row of ``x`` ``(N, 3)`` (NaN if any is)."""
    if not len(x):
        return np.zeros(0)
    return np.maximum(np.maximum(np.abs(x[:, 0]), np.abs(x[:, 1])), np.abs(x[:, 2]))


def unit_message(j: UnitCheck, name: str, flags: bool, header: bool = False) -> str:
    """The one-line message on the unit contradiction ``j.likely`` of the signal ``name``
    (``header``: the unit was read from a file's header, which is then what to correct)."""
    if header:
        todo = f"the header says {j.unit}: correct it (or give --no-unit-check)"
    elif flags:
        # the flag applies to both sensors: where only one is off, its header says the unit
        field = "gyr_x" if j.kind == "gyr" else "acc_x"
        todo = (
            f"add {FLAG[j.kind]} {j.likely} (or --no-unit-check); the flag applies to both "
            f"sensors: if only this one is in {j.likely}, give the unit in its header instead "
            f"({field} [{j.likely}])"
        )
    else:
        f = UNITS[j.kind][str(j.likely)] / UNITS[j.kind][j.unit]
        todo = f"convert the {WHAT[j.kind]} to {j.unit} (multiply by {f:.6g})"
    return f"{name}: the values {j.evidence}, which is {j.likely}, not {j.unit}: {todo}"


def _rows_text(rows: NDArray[np.intp], rate: float | None) -> str:
    """``"sample 12 (t = 0.12 s)"``, ``"samples 12–40 (3 in all, first at t = 0.12 s)"``."""
    lo, hi = int(rows[0]), int(rows[-1])
    at = f"t = {lo / rate:.3f} s" if rate else ""
    if lo == hi:
        return f"sample {lo}" + (f" ({at})" if at else "")
    first = f", first at {at}" if at else ""
    return f"samples {lo}–{hi} ({rows.size} in all{first})"


def check_unit(
    x: ArrayLike,
    kind: str,
    unit: str,
    name: str,
    *,
    strict: bool = False,
    check: bool = True,
    flags: bool = False,
    where: Where | None = None,
    rate: float | None = None,
    header: bool = False,
    judged: UnitCheck | None = None,
) -> BoolArray:
    """Apply the rule to one signal: refuse, warn, and return the samples not to trust.

    Parameters
    ----------
    x : (N, 3) array-like
        Gyroscope or accelerometer samples in ``unit`` (see :func:`judge_unit`).
    kind : {"gyr", "acc"}
    unit : str
        The declared unit.
    name : str
        What ``x`` is, for messages: ``"gyr1"``, ``"imu1.csv: gyroscope columns gx..gz"``.
    strict : bool
        A unit contradiction raises ``ValueError`` (the CLI) instead of warning (the library).
    check : bool
        Judge the unit at all (False: ``--no-unit-check``).
    flags : bool
        Name the command-line flag to add in messages (else: the conversion to make).
    where : callable, optional
        Sorted sample indices → text (``"lines 12–40"``); default: indices and times.
    rate : float, optional
        Hz, for the times in the default ``where``.
    header : bool
        ``unit`` was read from a file's header (the message then says to correct it).
    judged : UnitCheck, optional
        :func:`judge_unit` of ``x`` if the caller has it already.

    Returns
    -------
    (N,) bool array
        Samples that are no measurement (beyond full scale, glitches): take them as dropouts.
        Each kind is warned about once (a :class:`~magfree.inputs.quality.MagfreeWarning`).

    Raises
    ------
    ValueError
        ``"<name>: ..."`` for a dead sensor, and with ``strict`` for a unit contradiction.
    """
    j = judged or judge_unit(x, kind, unit, check)
    if j.dead:
        raise ValueError(f"{name}: {j.dead}")
    describe = where or (lambda rows: _rows_text(rows, rate))
    if j.likely is not None:
        message = unit_message(j, name, flags, header)
        if strict:
            raise ValueError(message)
        warn(message)
    if j.beyond_full_scale.any():
        rows = np.flatnonzero(j.beyond_full_scale)
        peak = float(np.nanmax(np.abs(np.asarray(x, dtype=np.float64)[rows])))
        warn(
            f"{name}: {rows.size} sample(s) beyond the full scale of any real {WHAT[kind]} "
            f"(a value of {peak:.4g} {unit}; the bound is {FULL_SCALE[kind]:g} {SI[kind]}) at "
            f"{describe(rows)}: not measurements, taken as dropouts (NaN)"
        )
    if j.glitches.any():
        rows = np.flatnonzero(j.glitches)
        real = "turns this fast" if kind == "gyr" else "measures this much"
        off = "give --no-unit-check" if flags else "set Settings(check_units=False)"
        warn(
            f"{name}: {rows.size} isolated sample(s) beyond {PLAUSIBLE_TEXT[kind]} while the "
            f"bulk is plausible {SI[kind]} (median norm {j.median:.3g}) at {describe(rows)}: "
            f"glitches, taken as dropouts (NaN); if the {WHAT[kind]} really {real}, {off}"
        )
    far = not ACC_GRAVITY_RANGE[0] <= j.median <= ACC_GRAVITY_RANGE[1]
    if check and kind == "acc" and j.likely is None and far:
        warn(
            f"{name}: median norm {j.median:.3g} m/s², far from gravity (9.81 m/s²): check the "
            f"accelerometer's unit"
        )
    return j.untrusted


def check_alive(gyr: ArrayLike, acc: ArrayLike, name: str, min_samples: int = 10) -> None:
    """Refuse a sensor with a channel of its gyroscope or accelerometer ``(N, 3)`` constant in
    every (finite) sample: a frozen or disconnected sensor, a dead gyroscope or accelerometer
    next to a live one, or a dead axis (a column of zeros). Real sensors always show noise.

    Raises
    ------
    ValueError
        ``"<name>: ... constant in all ... samples"``, naming the channels.
    """
    g = np.asarray(gyr, dtype=np.float64)
    a = np.asarray(acc, dtype=np.float64)
    head = np.hstack((g[:64], a[:64]))
    head = head[np.isfinite(head).all(axis=1)]
    if len(head) > 1 and (head != head[0]).any(axis=0).all():  # the usual case: every channel
        return  # varies in the first rows
    with np.errstate(invalid="ignore"):  # NaN rows compare False: left out
        ok = (_peak(g) <= FULL_SCALE["gyr"]) & (_peak(a) <= FULL_SCALE["acc"])  # (step 1's)
    if int(ok.sum()) < min_samples:
        return
    x = np.hstack((g[ok], a[ok]))
    constant = np.all(x == x[0], axis=0)  # (6,) channels with one value throughout
    if not constant.any():
        return
    n = len(x)
    if constant.all():
        raise ValueError(
            f"{name}: gyroscope and accelerometer are constant in all {n} samples "
            f"(gyr {x[0, :3].tolist()}, acc {x[0, 3:].tolist()}): a dead or disconnected sensor"
        )
    for part, other, cols in (("gyroscope", "accelerometer", slice(0, 3)),
                              ("accelerometer", "gyroscope", slice(3, 6))):  # fmt: skip
        if constant[cols].all():
            raise ValueError(
                f"{name}: the {part} is constant in all {n} samples ({x[0, cols].tolist()}) "
                f"while the {other} changes: a dead {part}"
            )
    c = int(np.flatnonzero(constant)[0])
    part = "gyroscope" if c < 3 else "accelerometer"
    raise ValueError(
        f"{name}: the {part}'s {'xyz'[c % 3]} axis is {x[0, c]:g} in all {n} samples while its "
        "other axes change: a dead axis or a column not filled"
    )


DEG_AS_RAD_SCALE = (0.005, 0.1)  # k of deg/s read as rad/s (1/57 = 0.0175, with a margin)
RAD_AS_DEG_SCALE = (15.0, 1000.0)  # k of rad/s read as deg/s (57)
MIN_FIT = 0.02  # fraction of da/dt the fit must explain for k to count
MIRRORED_SCALE = (-10.0, -0.2)  # k of a left-handed frame (-1: two axes swapped, a sign flipped)
MIRRORED_MIN_FIT = 0.05  # ... with a fit this good (0.07-0.57 on the real and simulated ones) ...
MIRRORED_MIN_S = 10.0  # ... over at least this long (2 s pieces of real data reach k = -1.3)
SMOOTH = 0.1  # s: span of the central difference that gives da/dt


def gyro_scale(gyr: FloatArray, acc: FloatArray, rate: float) -> tuple[float, float]:
    """Scale ``k`` and fit ``r2`` of ``da/dt ≈ −k·ω × a`` for one sensor's gyroscope (rad/s)
    and accelerometer (m/s²) ``(N, 3)`` at ``rate`` Hz (``da/dt`` by central differences over
    0.1 s).

    ``k ≈ 1`` when the gyroscope is in rad/s; ``r2`` is the fraction of ``da/dt`` explained
    (NaN rows are left out; ``(nan, 0)`` without usable samples).
    """
    gyr = np.asarray(gyr, dtype=np.float64)
    acc = np.asarray(acc, dtype=np.float64)
    h = max(1, round(SMOOTH * rate / 2))  # half the span of the central difference
    if len(acc) < 2 * h + 1:
        return math.nan, 0.0
    # columns as 1-D arrays (vectorised over the samples); a central difference over SMOOTH
    # seconds averages out the accelerometer's noise
    a = [acc[:, i] for i in range(3)]
    da = [(x[2 * h :] - x[: -2 * h]) * (0.5 * rate / h) for x in a]  # m/s³
    a = [x[h:-h] for x in a]
    g = [gyr[h:-h, i] for i in range(3)]
    c = [  # −ω × a
        a[1] * g[2] - a[2] * g[1],
        a[2] * g[0] - a[0] * g[2],
        a[0] * g[1] - a[1] * g[0],
    ]
    ok = np.isfinite(da[0] + da[1] + da[2] + c[0] + c[1] + c[2])
    if not ok.all():
        da = [x[ok] for x in da]
        c = [x[ok] for x in c]

    def dot(x: FloatArray, y: FloatArray) -> float:
        return float(np.einsum("i,i->", x, y))  # not BLAS: its threads only add overhead here

    cc = sum(dot(x, x) for x in c)
    dd = sum(dot(x, x) for x in da)
    if not (cc > 0.0 and dd > 0.0):
        return math.nan, 0.0
    k = sum(dot(x, y) for x, y in zip(da, c, strict=True)) / cc
    return k, k * k * cc / dd  # explained fraction of the least-squares fit


def check_gyro_scale(
    gyr: FloatArray,
    acc: FloatArray,
    rate: float,
    name: str,
    *,
    unit: str = "rad/s",
    strict: bool = False,
    flags: bool = False,
    header: bool = False,
) -> None:
    """Step 4 of the rule: refuse (``strict``) or warn when a gyroscope ``(N, 3)`` (rad/s,
    converted from the declared ``unit``) turns 57 times faster or slower than the gravity
    direction of ``acc`` (m/s²) says: deg/s read as rad/s, or rad/s read as deg/s
    (``flags``, ``header``: as for :func:`check_unit`); or, over 10 s or more, the opposite
    way (``k`` near −1): a left-handed frame (axes swapped, a sign flipped). An
    accelerometer whose axes are turned against the gyroscope's (:func:`gyro_frame`) raises
    ``ValueError`` whatever ``strict``."""
    k, r2 = gyro_scale(gyr, acc, rate)
    mirrored = MIRRORED_SCALE[0] <= k <= MIRRORED_SCALE[1] and r2 >= MIRRORED_MIN_FIT
    if mirrored and len(gyr) >= MIRRORED_MIN_S * rate:
        message = (
            f"{name}: the gyroscope turns against the accelerometer's gravity direction (scale "
            f"{k:.2g}; 1 when they agree, -1 in a mirror image): the axes form a left-handed "
            "frame, two axes swapped or one axis's sign flipped in the gyroscope or the "
            "accelerometer columns: correct them" + (" (or --no-unit-check)" if flags else "")
        )
        if strict:
            raise ValueError(message)
        warn(message)
        return
    band = DEG_AS_RAD_SCALE if unit == "rad/s" else RAD_AS_DEG_SCALE
    if not (band[0] <= k <= band[1] and r2 >= MIN_FIT):
        if len(gyr) >= FRAME_MIN_S * rate:
            fit = gyro_frame(gyr, acc, rate, SMOOTH)
            if fit is not None and fit.turned:  # refused in the library too: not a unit
                raise ValueError(frame_message(fit, name, flags))
        return
    j = UnitCheck(
        "gyr",
        unit,
        math.nan,
        "deg/s" if unit == "rad/s" else "rad/s",
        f"say the sensor turns {1 / k:.3g} times as fast as the accelerometer's gravity "
        "direction does (1 if the unit is right)",
        np.zeros(0, dtype=bool),
        np.zeros(0, dtype=bool),
        "",
    )
    message = unit_message(j, name, flags, header)
    if strict:
        raise ValueError(message)
    warn(message)


def screen_sensor(
    gyr: FloatArray, acc: FloatArray, sensor: int, rate: float, check: bool = True
) -> tuple[FloatArray, FloatArray]:
    """The library's use of the rule on sensor ``sensor`` (arguments ``gyr<sensor>``,
    ``acc<sensor>``; SI input: rad/s, m/s²).

    Warns about unit contradictions and untrusted samples and returns ``gyr``, ``acc``
    ``(N, 3)`` with the untrusted samples NaN (a copy; the input itself when all are trusted).

    Raises
    ------
    ValueError
        For a dead sensor.
    """
    check_alive(gyr, acc, f"sensor {sensor} (gyr{sensor}, acc{sensor})")
    judged = judge_unit(gyr, "gyr", "rad/s", check)
    bad_g = check_unit(gyr, "gyr", "rad/s", f"gyr{sensor}", check=check, rate=rate, judged=judged)
    bad_a = check_unit(acc, "acc", "m/s^2", f"acc{sensor}", check=check, rate=rate)
    bad = bad_g | bad_a
    if check:
        spans = frozen_runs(gyr, acc, rate)
        if spans:
            warn(frozen_message(f"sensor {sensor} (gyr{sensor}, acc{sensor})", spans, rate))
            bad = bad | frozen_rows(spans, len(gyr))
    gyr, acc = as_dropouts(gyr, acc, bad)
    if check and judged.likely is None:
        check_gyro_scale(gyr, acc, rate, f"gyr{sensor}")
    return gyr, acc


def as_dropouts(gyr: FloatArray, acc: FloatArray, bad: BoolArray) -> tuple[FloatArray, FloatArray]:
    """``gyr``, ``acc`` ``(N, 3)`` with the rows ``bad`` ``(N,)`` NaN (copies if any is)."""
    if bad.any():
        gyr, acc = gyr.copy(), acc.copy()
        gyr[bad] = np.nan
        acc[bad] = np.nan
    return gyr, acc
