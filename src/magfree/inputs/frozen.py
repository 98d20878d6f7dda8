"""Step 6 of :mod:`magfree.inputs.plausibility`: frozen runs — identical rows (all six channels)
lasting 0.25 s and 10 samples or more are a stuck sensor or a held value, not measurements (the
rule: step 6).

A run of identical rows (all six channels equal, to the last digit) lasting ``FROZEN_S``
(0.25 s) and at least ``FROZEN_MIN_SAMPLES`` (10) samples is a stuck
sensor or a held value (a radio link repeating its last packet, padding): its repeats (every
row after the run's first) are dropouts, warned with the time spans. Real sensors' noise
spans several LSB on every channel: on the real recordings no two consecutive rows are
identical, except the padding at the end of an OpenAXES recording (1.5 s, caught) and
of the unsynced pair; per channel, repeats last at most 5 samples. Data upsampled by
repeating samples hold each for 1/(source rate) — 0.25 s only below 4 Hz. Live, a run is
known once it has lasted the limit: the samples from there on are dropouts.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .dropouts import runs

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

FROZEN_S = 0.25  # s: a run of identical rows this long is no measurement ...
FROZEN_MIN_SAMPLES = 10  # ... and at least this many samples


def frozen_limit(rate: float) -> int:
    """Samples a run of identical rows must last to be frozen, at ``rate`` Hz (step 6)."""
    return max(FROZEN_MIN_SAMPLES, math.ceil(FROZEN_S * rate - 1e-9))


def frozen_runs(gyr: FloatArray, acc: FloatArray, rate: float) -> list[tuple[int, int]]:
    """Runs ``(start, stop)`` (stop exclusive) of identical rows of one sensor's ``gyr``,
    ``acc`` ``(N, 3)`` lasting at least :func:`frozen_limit` samples (step 6)."""
    n = len(gyr)
    if n < 2:
        return []
    same = np.zeros(n, dtype=bool)  # row k repeats row k-1 in all six channels (NaN never does)
    same[1:] = np.all(gyr[1:] == gyr[:-1], axis=1) & np.all(acc[1:] == acc[:-1], axis=1)
    if not same.any():
        return []
    starts, stops = runs(same)
    limit = frozen_limit(rate)
    return [
        (a - 1, b)
        for a, b in zip(starts.tolist(), stops.tolist(), strict=True)
        if b - a + 1 >= limit
    ]


def frozen_message(
    name: str, spans: list[tuple[int, int]], rate: float, t: FloatArray | None = None
) -> str:
    """The warning on the frozen runs ``spans`` of ``name`` (times from ``t`` ``(N,)`` s, or
    sample / rate)."""

    def at(k: int) -> float:
        return float(t[min(k, len(t) - 1)]) if t is not None else k / rate

    listed = ", ".join(f"{at(a + 1):.2f}–{at(b - 1):.2f} s" for a, b in spans[:5])
    more = f" and {len(spans) - 5} more" if len(spans) > 5 else ""
    count = sum(b - a - 1 for a, b in spans)
    return (
        f"{name}: all six channels repeat one reading for {FROZEN_S:g} s or more (a stuck "
        f"sensor or a held value) at {listed}{more}: the {count} repeated sample(s) are not "
        "measurements, taken as dropouts (NaN)"
    )


def frozen_rows(spans: list[tuple[int, int]], n: int) -> BoolArray:
    """``(n,)`` the repeats of the runs ``spans`` (every row after a run's first)."""
    out = np.zeros(n, dtype=bool)
    for a, b in spans:
        out[a + 1 : b] = True
    return out
