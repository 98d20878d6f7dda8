"""Two LSL streams, one per sensor, paired into samples of both by their timestamps.

Sensor 1's stream is the time base: each of its samples gets sensor 2's value at its timestamp.

- **Same nominal rate** (within 1 %): sensor 2's sample nearest in time, if it lies within half
  a sample interval; none there: sensor 2 is NaN for that sample (a dropout). Sensor 2's samples
  that pair with none of sensor 1's are counted. The offset between the streams' timestamps is
  reported once.
- **Different rates**: sensor 2 is linearly interpolated at sensor 1's timestamps (over intervals
  shorter than 2.5 of its sample intervals; NaN across longer gaps). A sample then waits for
  sensor 2's next one.

A sample waits for sensor 2 until sensor 2 has a later sample, or is lost (silent for
``LOST_AFTER`` s); it then comes with sensor 2 NaN. Pairings that fail while sensor 2 does send
(its samples all too early or too late) are counted; when most of the first ones fail, the
clocks do not agree and the streams are refused.
"""

from __future__ import annotations

import math
import queue
import threading
from collections import deque
from collections.abc import Callable, Iterator

import numpy as np

from .lsl import JITTER_GAP, LOST_AFTER, Inlet, Sample, pull, pylsl

RATE_TOLERANCE = 0.01
CHECK_PAIRS = 50  # the first pairings: offset reported, or the clocks refused
_NAN6 = [math.nan] * 6


class Pairer:
    """The pairing rule (see the module docstring), fed sample by sample.

    Parameters
    ----------
    rate1, rate2 : float
        Nominal rates of the two streams, Hz.
    names : (str, str)
        The streams, for messages.
    notify : callable
        Receives one line per event.
    """

    def __init__(
        self, rate1: float, rate2: float, names: tuple[str, str], notify: Callable[[str], None]
    ) -> None:
        self.dt1, self.dt2 = 1.0 / rate1, 1.0 / rate2
        self.names = names
        self.notify = notify
        self.nearest = abs(rate2 / rate1 - 1.0) <= RATE_TOLERANCE
        self.buf1: deque[Sample] = deque()
        self.buf2: deque[Sample] = deque()
        self._prev2: Sample | None = None
        self.unpaired2 = 0  # sensor 2 samples paired with none of sensor 1's
        self.missing2 = 0  # sensor 1 samples without sensor 2
        self._offsets: list[float] = []
        self._missed = 0  # sensor 1 samples without sensor 2 while sensor 2 sent around them
        self._checked = False
        a, b = names
        if self.nearest:
            notify(
                f"pairing {b} (sensor 2) with {a} (sensor 1) by timestamp: the nearest sample "
                f"within half an interval ({500 * self.dt1:.3g} ms)"
            )
        else:
            notify(
                f"{b} (sensor 2, {rate2:g} Hz) linearly interpolated at the timestamps of {a} "
                f"(sensor 1, {rate1:g} Hz, the time base)"
            )

    def ready(self, lost2: bool) -> Iterator[Sample]:
        """The paired samples that can be given now; ``lost2``: sensor 2's stream is lost."""
        buf1 = self.buf1
        while buf1:
            t1, x1 = buf1[0]
            x2 = self._nearest(t1) if self.nearest else self._interpolated(t1)
            if x2 is None:  # sensor 2 not there yet
                if not lost2:
                    return
                x2 = _NAN6
            elif x2 is _NAN6:
                self._missed += 1
            buf1.popleft()
            if x2 is _NAN6:
                self.missing2 += 1
            self._check()
            yield t1, x1 + x2

    def _nearest(self, t1: float) -> list[float] | None:
        half = 0.5 * self.dt1
        buf2 = self.buf2
        while buf2 and buf2[0][0] < t1 - half:
            buf2.popleft()
            self.unpaired2 += 1
        if buf2 and buf2[0][0] <= t1 + half:
            t2, x2 = buf2.popleft()
            self._offsets.append(t2 - t1)
            return x2
        return _NAN6 if buf2 else None

    def _interpolated(self, t1: float) -> list[float] | None:
        buf2 = self.buf2
        while buf2 and buf2[0][0] <= t1:
            self._prev2 = buf2.popleft()
        a = self._prev2
        if a is not None and a[0] == t1:
            return a[1]
        if not buf2:
            return None
        b = buf2[0]
        if a is None or b[0] - a[0] >= JITTER_GAP * self.dt2:
            return _NAN6
        w = (t1 - a[0]) / (b[0] - a[0])
        self._offsets.append(0.0)
        return [p + w * (q - p) for p, q in zip(a[1], b[1], strict=True)]

    def _check(self) -> None:
        """After the first pairings: report the offset, or refuse clocks that never meet."""
        met = len(self._offsets)
        if self._checked or met + self._missed < CHECK_PAIRS:
            return
        self._checked = True
        a, b = self.names
        if met < self._missed:
            raise ValueError(
                f"the timestamps of {a} and {b} do not meet: of the first {met + self._missed} "
                f"samples of {a} while {b} was sending, only {met} had one of {b} within half "
                "an interval; are the sensors' clocks synchronised (LSL clock sync)?"
            )
        if self.nearest:
            off = float(np.median(self._offsets))
            self.notify(
                f"{b}'s samples come {1e3 * off:+.3g} ms from {a}'s (median of the first "
                f"{len(self._offsets)} pairs): paired with the nearest"
            )


def pull_pair(
    inlets: tuple[Inlet, Inlet], notify: Callable[[str], None], end_after: float | None
) -> Iterator[Sample]:
    """Paired samples ``(t, 12 raw values)`` of two streams, as they become ready."""
    lsl = pylsl()
    pairer = Pairer(inlets[0].rate, inlets[1].rate, (inlets[0].source, inlets[1].source), notify)
    q: queue.Queue = queue.Queue()
    stop = threading.Event()

    def read(k: int) -> None:
        try:
            for ts, x in pull(inlets[k], notify, end_after, stop):
                q.put((k, ts, x))
        finally:
            q.put((k, None, None))

    threads = [threading.Thread(target=read, args=(k,), daemon=True) for k in (0, 1)]
    for th in threads:
        th.start()
    # sensor 2 is lost when silent for LOST_AFTER s: since its last sample, or before its
    # first one since sensor 1's first (not since the start: streams may begin at any time)
    last2: float | None = None
    first1: float | None = None
    ended = [False, False]
    try:
        while not ended[0]:
            try:
                k, ts, x = q.get(timeout=0.05)
            except queue.Empty:
                k, ts = -1, None
            if k >= 0 and ts is None:
                ended[k] = True
            elif k == 0:
                pairer.buf1.append((ts, x))
                if first1 is None:
                    first1 = lsl.local_clock()
            elif k == 1:
                pairer.buf2.append((ts, x))
                last2 = lsl.local_clock()
            since = last2 if last2 is not None else first1
            silent = since is not None and lsl.local_clock() - since > LOST_AFTER
            yield from pairer.ready(ended[1] or silent)
        yield from pairer.ready(True)
    finally:
        stop.set()
        for th in threads:
            th.join(timeout=1.0)
    if pairer.unpaired2 or pairer.missing2:
        notify(
            f"pairing: {pairer.missing2} sample(s) of {inlets[0].source} without "
            f"{inlets[1].source} (NaN, a dropout of sensor 2); {pairer.unpaired2} of "
            f"{inlets[1].source} paired with none"
        )
