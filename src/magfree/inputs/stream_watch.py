"""The plausibility rule of :mod:`magfree.inputs.plausibility` for a stream of samples.

Used by :class:`magfree.HingeTracker` (its ``screen``) and ``magfree stream``: samples beyond
full scale are dropouts as they come; the units and dead sensors are judged once, on the first
seconds without dropouts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .plausibility import (
    FULL_SCALE,
    check_alive,
    check_gyro_scale,
    judge_unit,
    unit_message,
)
from .quality import warn

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class StreamWatch:
    """The rule for a stream of samples (:class:`magfree.HingeTracker`, ``magfree stream``).

    Samples beyond full scale are dropouts at once (:meth:`beyond_full_scale`, per sample or
    chunk). The units (steps 2–4) and the dead-sensor check are judged once, on the first
    ``seconds`` of samples without dropouts: a contradiction is warned about (or raised,
    ``strict``), a dead sensor raises.
    Isolated glitches below full scale are not removed in a stream (the bulk is not yet known
    when they arrive).
    """

    def __init__(
        self,
        rate: float,
        seconds: float = 10.0,
        *,
        check: bool = True,
        strict: bool = False,
        flags: bool = False,
    ) -> None:
        self.rate = rate
        self.need = max(2, round(seconds * rate))
        self.check = check
        self.strict = strict
        self.flags = flags
        self.done = False
        self._pieces: list[tuple[FloatArray, ...]] = []
        self._samples_only = True
        self._have = 0
        self._warned_beyond = False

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
        if self.done:
            return
        self._pieces.append((gyr1, acc1, gyr2, acc2))  # stacked when judged: cheap per sample
        one = np.ndim(gyr1) == 1
        self._have += 1 if one else len(gyr1)
        self._samples_only &= one
        if self._have >= self.need:
            self.judge(final=False)

    def judge(self, final: bool = True) -> None:
        """Judge the samples collected so far (called by :meth:`add`; call it at the end of a
        stream shorter than ``seconds``).

        Rows with a dropout in either sensor do not count: unless ``final``, judging waits
        until half of ``seconds`` has come without dropouts (keeping only those rows).
        """
        if self.done or not self._pieces:
            return
        if self._samples_only:  # (3,) samples from update(): one array each
            x = [np.array([p[k] for p in self._pieces], dtype=np.float64) for k in range(4)]
        else:
            x = [np.vstack([np.reshape(p[k], (-1, 3)) for p in self._pieces]) for k in range(4)]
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
