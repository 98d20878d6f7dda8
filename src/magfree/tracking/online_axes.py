"""The online axis estimate of :class:`magfree.HingeTracker`: when to estimate, when to take
an estimate over.

Refresh instants come every ``Settings.axis_refresh`` seconds; after each converged estimate
the interval doubles, up to ``Settings.axis_refresh_max``, and an estimate that has not
converged sets it back to ``axis_refresh``. At a refresh instant (when the estimator has new
chunks) an estimate starts on the data so far. ``update()`` advances it one step per sample
(a pass over the stored chunks), so no call stalls for the whole estimate; when it ends, its
axes are taken over from the next sample. While the store holds few samples, a sample does
several steps: as many as keep its work within that of one pass over a full store (the most a
single step costs; a pass costs a fixed overhead, ``_PASS_OVERHEAD``, plus its samples), so an
early estimate (30–120 steps) is taken over a few samples after its instant instead of up to
seconds later at low rates. ``update_batch()`` runs it at once and schedules the takeover at
the sample where the steps would have ended, so both paths switch axes at the same sample. An
estimate still running at the next refresh instant is finished and taken over there. An
estimate that fails (an exception, Ctrl-C) is dropped; the next refresh instant starts another.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from ..inputs import quality
from ..settings import Settings
from ..stages._steps import Stepwise
from ..stages.axes import HingeAxes, HingeAxisEstimator
from ..stages.axes_verdict import JOINT_STILL
from ..stages.axes_zero_lag import AS_ONE_MAX, rate_mismatch

# the fixed cost of one pass over the stored samples, in samples: measured 0.5 ms per pass at
# 200 samples, 4.3 ms at a full store (12 800), i.e. about 0.3 µs per sample plus 0.5 ms
_PASS_OVERHEAD = 1600


class OnlineAxes:
    """The axis estimator of a tracker and its schedule.

    Parameters
    ----------
    rate : float
        Sampling rate, Hz.
    settings : Settings
        The tracker's settings (``axes``, ``fusion``, ``axis_refresh``, ``axis_refresh_max``,
        ``axis_settle``).
    take : callable
        ``take(estimate, converged, provisional)``, called with each estimate when it is taken
        over (the axis estimate: ``HingeAxisEstimator.is_converged``, ``is_provisional``; any
        other estimate: ``settled`` and False).
    estimate : callable, optional
        ``estimate()``: the computation started at each refresh instant, a
        :class:`~magfree.stages._steps.Stepwise` on the estimator's data (default: the axis
        estimate, ``estimator.estimate_steps``; the tracker with given axes: their refinement,
        :class:`~magfree.stages.axes_refine.RefineSteps`).
    settled : callable, optional
        ``settled(result)``: whether a result lets the refresh interval grow (default:
        ``estimator.is_converged``); passed to ``take`` as ``converged``. Only the default
        estimate warns of a pair that is not a hinge, and only it can be provisional. None:
        the result had too little data to say anything, the next instant comes after
        ``axis_refresh`` again.
    unsettled_max : float, optional
        After a result that has not settled the interval goes on doubling, up to this (s),
        instead of going back to ``axis_refresh`` (default None: back to it).

    Attributes
    ----------
    estimator : HingeAxisEstimator
        Fed by the tracker with every sample and its orientations.
    """

    def __init__(
        self,
        rate: float,
        settings: Settings,
        take: Callable[[Any, bool, bool], None],
        estimate: Callable[[], Stepwise[Any]] | None = None,
        settled: Callable[[Any], bool | None] | None = None,
        unsettled_max: float | None = None,
    ) -> None:
        self.rate = rate
        self.estimator = HingeAxisEstimator(
            rate,
            # the online filters have just started: their inclination is least accurate
            replace(
                settings.axes, settle_time=max(settings.axes.settle_time, settings.axis_settle)
            ),
            fusion_settings=settings.fusion,
        )
        self._take_over = take
        self._refresh = max(1, round(settings.axis_refresh * rate))
        self._refresh_max = max(self._refresh, round(settings.axis_refresh_max * rate))
        self._unsettled_max = (
            None if unsettled_max is None else max(self._refresh, round(unsettled_max * rate))
        )
        self._interval = self._refresh  # samples between refresh instants
        self.next_refresh = self._refresh  # sample count of the next refresh instant
        self._samples_seen = 0  # estimator samples behind the last estimate started
        self._estimate = estimate  # None: the axis estimate
        self._settled = settled or self.estimator.is_converged
        self._said_not_hinge = estimate is not None  # only the axis estimate says it
        self._said_as_one = False  # that the two sensors move as one (said once)
        self._last: HingeAxes | None = None  # the axis estimate taken over last
        self._pending: Stepwise[Any] | None = None  # estimate in progress (update)
        self._per_sample = 1  # its steps per sample
        self.due: tuple[Any, int] | None = None  # its result and takeover sample (batch)

    def after_sample(self, n: int, stepwise: bool) -> None:
        """After sample ``n``: advance or take over the estimate in progress; start one."""
        if self._pending is not None:
            self._step_pending(n)
        elif self.due is not None and self.due[1] == n:
            self._take(self.due[0], n)
            self.due = None
        if n == self.next_refresh:
            self.next_refresh += self._interval
            self._start(n, stepwise)

    def piece_end(self, n: int, a: int, stop: int) -> int:
        """Where a batch piece that starts at chunk row ``a`` (sample count ``n``) ends: the
        next refresh instant or takeover, at most ``stop``."""
        b = a + self.next_refresh - n
        if self.due is not None:
            b = min(b, a + self.due[1] - n)
        return min(b, stop)

    def schedule_pending(self, n: int) -> None:
        """Before a batch: run the estimate in progress to the end, due where update() would
        have taken it over (its steps per sample from the next one)."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            calls = pending.run()
            self.due = (pending.result, n + -(-calls // self._per_sample))

    def status(
        self, n: int, converged: bool, latest: HingeAxes | None, provisional: float | None = None
    ) -> str:
        """One line: where the estimate stands after ``n`` samples (why it has not converged);
        ``provisional``: the time (s) from which provisional axes are in use, if they are."""
        if converged:
            return f"converged ({latest.method})" if latest is not None else "converged"
        why = self._why(n, latest)
        if provisional is None:
            return why
        return f"provisional axes in use from {provisional:.1f} s, not converged {why}"

    def _why(self, n: int, latest: HingeAxes | None) -> str:
        """Why the estimate has not converged after ``n`` samples."""
        secs = n / self.rate
        s = self.estimator.settings
        if latest is None:
            return (
                f"no estimate after {secs:.1f} s of input (the first needs "
                f"{s.chunk_duration / 2:g} s of valid samples)"
            )
        if not latest.identifiable:
            return f"after {secs:.1f} s: {latest.message}"
        if latest.samples_used < self.estimator.converge_samples:
            return (
                f"after {secs:.1f} s: {latest.samples_used / self.rate:.1f} s of valid motion "
                f"used, {s.chunk_duration:g} s needed to converge"
            )
        std = float(np.max(latest.axis_std_deg))
        return (
            f"after {secs:.1f} s: axis std {std:.1f}° > {s.converged_std_deg:g}° needed to converge"
        )

    def _start(self, n: int, stepwise: bool) -> None:
        est = self.estimator
        # a new estimate once there is at least half a chunk of new data
        if est.samples_used - self._samples_seen < est.min_new_samples:
            return
        self._samples_seen = est.samples_used
        self._finish(n)
        steps = est.estimate_steps() if self._estimate is None else self._estimate()
        # steps per sample: together at most the work of one pass over a full store
        self._per_sample = max(
            1, (_PASS_OVERHEAD + est.capacity_samples) // (_PASS_OVERHEAD + est.memory_samples)
        )
        if stepwise:
            self._pending = steps
            self._step_pending(n)  # its first steps at the sample that started it
            return
        samples = -(-steps.run() // self._per_sample)  # samples that update() would step in
        if samples == 1:
            self._take(steps.result, n)
        else:  # stepwise, its last step would come samples - 1 samples later
            self.due = (steps.result, n + samples - 1)

    def _step_pending(self, n: int) -> None:
        """This sample's steps of the estimate in progress; taken over when it ends."""
        assert self._pending is not None
        try:
            done = False
            for _ in range(self._per_sample):
                done = self._pending.step()
                if done:
                    break
        except BaseException:
            self._pending = None  # dropped: the next refresh instant starts another
            raise
        if done:
            result, self._pending = self._pending.result, None
            self._take(result, n)

    def _finish(self, n: int) -> None:
        """Take over an estimate in progress now (finishing its steps at once)."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.run()
            self._take(pending.result, n)
        elif self.due is not None:
            self._take(self.due[0], n)
            self.due = None

    def _take(self, result: Any, n: int) -> None:
        if self._estimate is None and self._settled(result):  # not when the files are out of sync
            result = self.estimator.refuse_out_of_sync(result)
        converged = self._settled(result)
        provisional = False
        if self._estimate is None:  # the axis estimate: provisional axes (AxisSettings)
            provisional = self.estimator.is_provisional(result, self._last)
            self._last = result
        self._take_over(result, converged, provisional)
        if converged:
            self._interval = min(2 * self._interval, self._refresh_max)
        elif converged is None:  # too little data yet: soon again
            self._interval = self._refresh
        elif self._unsettled_max is not None:  # on doubling, to the shorter cap
            self._interval = min(2 * self._interval, self._unsettled_max)
        else:  # not (or no longer) converged: refresh at the base interval again
            self._interval = self._refresh
            if not self._said_not_hinge and not result.hinge_pair:
                # a first-class answer: say it once, while the output stays NaN
                self._said_not_hinge = True
                quality.warn(f"hinge axes (online, after {n / self.rate:.1f} s): {result.message}")
            elif self._moving_as_one(result):
                self._said_as_one = True
                quality.warn(
                    f"hinge axes (online, after {n / self.rate:.1f} s): the two sensors move as "
                    f"one (they turn at the same rate over {result.samples_used / self.rate:.0f} "
                    "s of motion): both sensors on one segment, or a frozen joint; no joint angle "
                    "until the joint moves"
                )

    def _moving_as_one(self, result: HingeAxes) -> bool:
        """Whether to say (once) that the sensors turn together and the joint does not, on at
        least one full chunk of motion (the axis estimate only)."""
        est = self.estimator
        return bool(
            not self._said_as_one
            and self._estimate is None
            and JOINT_STILL in result.message
            and result.samples_used >= 2 * est.converge_samples
            and rate_mismatch(est.kept_chunks(), est.decimated_rate) <= AS_ONE_MAX
        )
