"""The plausibility rule of :mod:`magfree.inputs.plausibility` for a stream of samples.

Used by :class:`magfree.HingeTracker` (its ``screen``) and ``magfree stream``: samples beyond
full scale are dropouts as they come, and so are the repeats of a frozen run once it has lasted
0.25 s (step 6); the units, dead sensors and two sensors holding the same data are judged once,
on the first seconds without dropouts; on the first 30 s, the accelerometer's axes against the
gyroscope's (step 4's frame test), the rate against the gyroscopes' turns of gravity
(:mod:`magfree.inputs.timescale`) and, with hinge axes given, whether the two sensors are in
sync (:mod:`magfree.inputs.pairing`).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from . import pairing, timescale
from .frame import frame_message, gyro_frame
from .frozen import FROZEN_S, frozen_limit
from .hinge_match import fits_with_bias, hinge_match, hinge_message
from .plausibility import (
    FULL_SCALE,
    check_alive,
    check_gyro_scale,
    judge_unit,
    unit_message,
)
from .quality import warn

LATER_S = 30.0  # s: the frame test and the lag are judged on this much of the stream

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class StreamWatch:
    """The rule for a stream of samples (:class:`magfree.HingeTracker`, ``magfree stream``).

    Samples beyond full scale are dropouts at once (:meth:`beyond_full_scale`, per sample or
    chunk). The units (steps 2–4) and the dead-sensor check are judged once, on the first
    ``seconds`` of samples without dropouts: a contradiction is warned about (or raised,
    ``strict``), a dead sensor raises.
    Isolated glitches below full scale are not removed in a stream (the bulk is not yet known
    when they arrive). ``inputs`` (default: ``check``) turns on the checks beside the units:
    frozen runs (dropouts from the moment a run has lasted 0.25 s, :meth:`frozen`), the same
    data in both sensors (on the first ``seconds``), the accelerometer's axes against the
    gyroscope's and, with hinge ``axes`` ``(axis1, axis2)`` given, the lag between the sensors
    (on the first 30 s, :meth:`judge_later`); a failing one raises ``ValueError``.
    """

    def __init__(
        self,
        rate: float,
        seconds: float = 10.0,
        *,
        check: bool = True,
        strict: bool = False,
        flags: bool = False,
        axes: tuple[FloatArray, FloatArray] | None = None,
        inputs: bool | None = None,
    ) -> None:
        self.rate = rate
        self.need = max(2, round(seconds * rate))
        self.check = check
        # frozen runs, the same data twice, the frame test and the lag (default: as check)
        self.inputs = check if inputs is None else inputs
        self.strict = strict
        self.flags = flags
        self.axes = axes
        self.done = False
        self._pieces: list[tuple[FloatArray, ...]] = []
        self._samples_only = True
        self._have = 0
        self._warned_beyond = False
        # the later judgement (frame test, lag) on the first LATER_S seconds, dropouts included
        self.later_done = not self.inputs
        self._later: list[tuple[FloatArray, ...]] = []
        self._later_have = 0
        self._later_need = max(2, round(LATER_S * rate))
        self._later_steps: Iterator[None] | None = None  # the later checks under way
        self._later_samples_only = True
        # frozen runs, per sensor: the last row, the length of its run, samples seen, warned
        self._limit = frozen_limit(rate)
        self._last: list[tuple[float, ...] | None] = [None, None]
        self._run = [0, 0]
        self._seen = [0, 0]
        self._warned_frozen = [False, False]

    @property
    def pending(self) -> bool:
        """Whether samples are still wanted (:meth:`add`)."""
        return not (self.done and self.later_done)

    def frozen_one(self, i: int, gyr: FloatArray, acc: FloatArray) -> bool:
        """Whether sensor ``i``'s sample (``(3,)`` each) repeats the last one in a run that has
        lasted the frozen limit (a dropout); the first such sample of the stream is warned."""
        k = i - 1
        row = (*gyr.tolist(), *acc.tolist())
        self._run[k] = self._run[k] + 1 if row == self._last[k] else 1
        self._last[k] = row
        self._seen[k] += 1
        frozen = self._run[k] >= self._limit
        if frozen and not self._warned_frozen[k]:
            self._warn_frozen(i, self._seen[k] - 1)
        return frozen

    def frozen(self, i: int, gyr: FloatArray, acc: FloatArray) -> BoolArray:
        """``(n,)`` the samples of sensor ``i``'s chunk ``(n, 3)`` that repeat a reading in a run
        that has lasted the frozen limit (dropouts); vectorised, the state of
        :meth:`frozen_one`."""
        k = i - 1
        n = len(gyr)
        if not n:
            return np.zeros(0, dtype=bool)
        x = np.hstack((gyr, acc))
        same = np.empty(n, dtype=bool)
        same[0] = self._last[k] is not None and tuple(x[0].tolist()) == self._last[k]
        same[1:] = np.all(x[1:] == x[:-1], axis=1)
        idx = np.arange(n)
        last_break = np.maximum.accumulate(np.where(same, -1, idx))
        run = np.where(last_break >= 0, idx - last_break + 1, self._run[k] + idx + 1)
        out = run >= self._limit
        if out.any() and not self._warned_frozen[k]:
            self._warn_frozen(i, self._seen[k] + int(np.argmax(out)))
        self._run[k] = int(run[-1])
        self._last[k] = tuple(x[-1].tolist())
        self._seen[k] += n
        return out

    def _warn_frozen(self, i: int, sample: int) -> None:
        self._warned_frozen[i - 1] = True
        start = (sample - self._limit + 1) / self.rate
        warn(
            f"sensor {i} (gyr{i}, acc{i}): all six channels have repeated one reading for "
            f"{FROZEN_S:g} s (since t = {start:.2f} s: a stuck sensor or a held value): its "
            f"samples are dropouts (NaN) from t = {sample / self.rate:.2f} s while the repeats "
            "last (later frozen runs are counted with the dropouts)"
        )

    def beyond_full_scale(self, gyr: FloatArray, acc: FloatArray) -> BoolArray:
        """``(n,)`` rows of one sensor's chunk ``(n, 3)`` beyond full scale; the first one of
        the stream is warned about."""
        with np.errstate(invalid="ignore"):
            bad = (np.abs(gyr).max(axis=1) > FULL_SCALE["gyr"]) | (
                np.abs(acc).max(axis=1) > FULL_SCALE["acc"]
            )
        if bad.any() and not self._warned_beyond:
            self._warned_beyond = True
            warn(
                "a sample beyond the full scale of any real IMU (|ω| > "
                f"{FULL_SCALE['gyr']:g} rad/s or |a| > {FULL_SCALE['acc']:g} m/s²): not a "
                "measurement, taken as a dropout (later ones are counted with the dropouts)"
            )
        return bad

    def add(self, gyr1: FloatArray, acc1: FloatArray, gyr2: FloatArray, acc2: FloatArray) -> None:
        """Collect samples ``(n, 3)`` (or ``(3,)``, rad/s and m/s²) until the first ``seconds``
        are in, then judge them."""
        one = np.ndim(gyr1) == 1
        if not self.later_done:
            if self._later_steps is None:
                self._later.append((gyr1, acc1, gyr2, acc2))
                self._later_have += 1 if one else len(gyr1)
                self._later_samples_only &= one
                if self._later_have >= self._later_need:
                    self._later_steps = self._judge_later_steps()
            if self._later_steps is not None:
                # a sample does one check (no update() stalls for all of them), a chunk all
                self._step_later(all_steps=not one)
        if self.done:
            return
        self._pieces.append((gyr1, acc1, gyr2, acc2))  # stacked when judged: cheap per sample
        self._have += 1 if one else len(gyr1)
        self._samples_only &= one
        if self._have >= self.need:
            self.judge(final=False)

    def judge_later(self) -> None:
        """The frame test of each sensor, the rate and, with hinge axes, the pair checks on
        the samples collected (the first 30 s): all at once, or those :meth:`add` has not yet
        done one per sample.

        Raises
        ------
        ValueError
            For an accelerometer turned against its gyroscope, a rate the data contradict,
            or files out of sync.
        """
        if self.later_done:
            return
        if self._later_steps is None:
            self._later_steps = self._judge_later_steps()
        self._step_later(all_steps=True)

    def _step_later(self, all_steps: bool) -> None:
        """The next check of :meth:`_judge_later_steps` (or all that are left)."""
        assert self._later_steps is not None
        try:
            next(self._later_steps)
            while all_steps:
                next(self._later_steps)
        except StopIteration:
            self.later_done = True
            self._later_steps = None
        except ValueError:
            self.later_done = True
            self._later_steps = None
            raise

    def _judge_later_steps(self) -> Iterator[None]:
        """The later checks, one per step (each a few ms; the rate check ~20 ms on 30 s):
        pausing between them spreads their cost over the samples that follow."""
        x = _stack(self._later, self._later_samples_only)
        self._later = []
        if len(x[0]) < self._later_need:
            return
        yield
        for i in (1, 2):
            fit = gyro_frame(x[2 * i - 2], x[2 * i - 1], self.rate)
            if fit is not None and fit.turned:
                raise ValueError(frame_message(fit, f"gyr{i}", self.flags))
            yield
        timescale.check_rate(*x, self.rate)  # the rate against the gyroscopes' turns of gravity
        yield
        if self.axes is not None:
            lag = pairing.estimate_lag(x[0], x[2], self.axes[0], self.axes[1], self.rate)
            if (
                lag is not None
                and lag.out_of_sync(self.rate)
                and not fits_with_bias(x[0], x[2], *self.axes, self.rate, lag.lag_s)
            ):  # (uncalibrated gyroscopes can make another lag look better: not refused)
                raise ValueError(pairing.lag_message(lag, pairing.SENSOR_NAMES))
            yield
            match = hinge_match(x[0], x[2], self.axes[0], self.axes[1], self.rate)
            if match is not None and match.not_a_hinge:
                raise ValueError(hinge_message(match, pairing.SENSOR_NAMES))
            r = pairing.sign_agreement(*x, *self.axes, self.rate)
            if r <= pairing.SIGN_REFUSE:
                raise ValueError(pairing.sign_message(r))

    def judge(self, final: bool = True) -> None:
        """Judge the samples collected so far (called by :meth:`add`; call it at the end of a
        stream shorter than ``seconds``).

        Rows with a dropout in either sensor do not count: unless ``final``, judging waits
        until half of ``seconds`` has come without dropouts (keeping only those rows).
        """
        if self.done or not self._pieces:
            return
        x = _stack(self._pieces, self._samples_only)
        ok = np.isfinite(sum(v @ np.ones(3) for v in x))  # no NaN in any of the four
        if not final and int(ok.sum()) < self.need // 2:
            self._pieces = [tuple(v[ok] for v in x)]
            self._have = int(ok.sum())
            self._samples_only = False
            return
        x = [v[ok] for v in x]
        self._pieces = []
        self.done = True
        if not len(x[0]):
            return
        if self.inputs:
            same = pairing.same_data(*x)
            if same is not None:
                raise ValueError(pairing.same_message(same, pairing.SENSOR_NAMES))
        for i in (1, 2):
            gyr, acc = x[2 * i - 2], x[2 * i - 1]
            check_alive(gyr, acc, f"sensor {i} (gyr{i}, acc{i})")
            for kind, v, unit in (("gyr", gyr, "rad/s"), ("acc", acc, "m/s^2")):
                j = judge_unit(v, kind, unit, self.check)
                if j.dead:
                    raise ValueError(f"{kind}{i}: {j.dead}")
                if j.likely is not None:
                    message = unit_message(j, f"{kind}{i}", self.flags)
                    if self.strict:
                        raise ValueError(message)
                    warn(message)
                elif kind == "gyr" and self.check:
                    check_gyro_scale(
                        gyr, acc, self.rate, f"gyr{i}", strict=self.strict, flags=self.flags
                    )


def _stack(pieces: list[tuple[FloatArray, ...]], samples_only: bool = False) -> list[FloatArray]:
    """The four signals of collected ``pieces`` (``(3,)`` samples or ``(n, 3)`` chunks) as
    ``(N, 3)`` arrays."""
    if not pieces:
        return [np.zeros((0, 3)) for _ in range(4)]
    if samples_only:  # (3,) samples from update(): one array each
        return [np.array([p[k] for p in pieces], dtype=np.float64) for k in range(4)]
    return [np.vstack([np.reshape(p[k], (-1, 3)) for p in pieces]) for k in range(4)]
