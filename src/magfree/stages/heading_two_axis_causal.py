"""The causal heading offset δ of a two-axis joint: :class:`CausalTwoAxisHeading`.

The flow of :mod:`magfree.stages.heading_two_axis` run causally, one window at a time (per
sample in plain Python, or a chunk vectorised): the global start searched every
``CHECK_SECONDS`` on the windows so far
(:func:`~magfree.stages.heading_two_axis_start.global_minimum`), then the extended Kalman
filter (:func:`~magfree.stages.heading_two_axis_filter.ekf_step`,
:func:`~magfree.stages.heading_two_axis_filter.filter_windows`), the start watched for a while
(``heading_two_axis_watch.py``) and, when asked, the angle between the axes estimated from the
windows so far and taken over once (:mod:`magfree.stages.two_axis_angle_online`).
:func:`causal_heading_two_axis` is the estimator fed a whole recording. Both are re-exported by
:mod:`magfree.stages.heading_two_axis`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .heading_filter import INITIAL_VARIANCE, HeadingParams
from .heading_two_axis_filter import ekf_step, filter_windows, information_scale
from .heading_two_axis_start import HeadingStart, global_minimum
from .heading_two_axis_watch import BranchRestart, BranchWatch
from .two_axis import AngleSums, TwoAxisJoint
from .two_axis_angle_online import CausalAngle, Sums7, add_sums

__all__ = ["CHECK_SECONDS", "CausalTwoAxisHeading", "causal_heading_two_axis"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.intp]

CHECK_SECONDS = 1.0  # causal: the start is searched every this many seconds until found


class CausalTwoAxisHeading:
    """The causal 2-DoF heading estimator as a state machine, one window at a time.

    :meth:`update_batch_steps` (and :meth:`update_batch`) takes a chunk of samples (window
    sums vectorised, the filter vectorised between refresh instants); :meth:`update` is its
    per-sample twin in plain Python for the streaming tracker — the verbs of the hinge's
    :class:`~magfree.stages.heading.CausalHeading`; both run the same recurrences on the same
    state. Until the accumulated cost since the start (or the last :meth:`reset`) has one clear
    minimum (:func:`global_minimum`, checked every ``CHECK_SECONDS``), δ is NaN with the prior
    variance (rating 0); :attr:`start` is the outcome of the last check.

    The samples come as ``w`` and ``p = a_z b_z`` (``d = p − c0``), so the filter can take
    another angle between the axes: with ``angle`` (the checks of the estimate, deg) it is
    estimated from the windows so far at refresh instants and taken over once
    (:class:`~magfree.stages.two_axis_angle_online.CausalAngle`; :attr:`joint` is then the
    joint with that angle, :attr:`switch_sample` the sample from which it holds).

    After the start the rival branch of δ is tracked beside the filter for a while
    (:class:`~magfree.stages.heading_two_axis_watch.BranchWatch`); when the windows since the
    start clearly prefer it, the filter restarts on it (:attr:`restarts`, one per start).
    """

    def __init__(
        self,
        params: HeadingParams,
        joint: TwoAxisJoint,
        angle: tuple[float, float] | None = None,
    ) -> None:
        self.params = params
        self.joint = joint
        self.scale = information_scale(joint, params)
        self.last_observability = np.empty(0)  # |w| of the samples of the last update_batch
        self._check = max(1, round(CHECK_SECONDS / params.dt_block))
        self._angle_checks = angle
        self.angle = None if angle is None else CausalAngle(joint, params, *angle)
        self.restarts: list[BranchRestart] = []  # restarts on the other branch, in order
        # the samples fed up to the end of each restart's window (the output before it was on
        # the abandoned branch): from the restart's windows since the last reset
        self.restart_samples: list[int] = []
        self.restart_news = 0  # restarts not yet said by the tracker
        self.switch_sample: int | None = None  # samples fed when the angle was taken over
        self.samples = 0  # samples fed so far
        self.reset()

    @property
    def started(self) -> bool:
        """Whether δ has been found (the filter runs)."""
        return self.start is not None and not self.start.ambiguous

    def reset(self) -> None:
        """Forget δ and the partial window (after a long dropout)."""
        self.x = math.nan
        self.P = INITIAL_VARIANCE
        self._reset_at = self.samples  # samples fed before the windows since this reset
        self.start: HeadingStart | None = None
        self._watch: BranchWatch | None = None
        self._acc = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]  # summed windows before the start
        self._acc_windows = 0
        self._part = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]  # the partial window's sums
        self._count = 0
        if self.angle is not None and self.angle.active:
            self.angle.close_piece()

    def set_joint(self, joint: TwoAxisJoint, variance: float) -> None:
        """Track with ``joint`` from the next sample (its axes refined online): δ carried, its
        variance at least ``variance`` (rad²: what the change of axes can turn it); the
        watch of the other branch and the angle estimate end (their sums carry the old
        axes; the refined joint's angle is the one used)."""
        self.joint = joint
        self.scale = information_scale(joint, self.params)
        self._watch = None
        self.angle = None
        if self.started:
            self.P = max(self.P, variance)

    def update(self, wr: float, wi: float, p: float, rest: bool = False) -> None:
        """Feed one sample's ``w = wr + i·wi`` and ``p = a_z b_z``; the state is in ``x``,
        ``P``. A sample that is not finite, or ``w = 0``, measures nothing."""
        self.samples += 1
        acc = self._part
        if math.isfinite(wr) and math.isfinite(wi) and math.isfinite(p) and (wr or wi):
            om = self.params.rest_information if rest else 1.0
            wc = complex(wr, wi)
            ow, op = om * wc, om * p
            acc[0] += om * (wr * wr + wi * wi)
            acc[1] += ow * wc
            acc[2] += ow * p
            acc[3] += ow
            acc[4] += op * p
            acc[5] += op
            acc[6] += om
        self._count += 1
        if self._count == self.params.block:
            self._end_window(tuple(acc))  # type: ignore[arg-type]
            self._part = [0.0, 0j, 0j, 0j, 0.0, 0.0, 0.0]
            self._count = 0

    def _end_window(self, s: Sums7) -> None:
        c = self.joint.c0
        S1, S2, T = s[0], s[1], s[2] - c * s[3]
        if self.started:
            before = self.x
            self.x, self.P = ekf_step(self.x, self.P, S1, S2, T, self.scale, self.params.q)
            if self._watch is not None:
                U = s[4] - 2.0 * c * s[5] + c * c * s[6]
                self._watched(self._watch.step(S1, S2, T, U, before, self.x))
            ang = self.angle
            if ang is not None and ang.active and ang.add_window(s, self.x):
                self._refresh()
            return
        a = self._acc
        add_sums(a, s)
        self._acc_windows += 1
        if self._acc_windows % self._check:
            return
        U = a[4] - 2.0 * c * a[5] + c * c * a[6]
        st = global_minimum(
            a[0], a[1], a[2] - c * a[3], U, self.scale, self._acc_windows * self.params.dt_block
        )
        self.start = st
        if not st.ambiguous:
            self.x, self.P = st.delta, st.variance
            self._watch = BranchWatch(st, self.params, self.scale)

    def _watched(self, restart: BranchRestart | None) -> None:
        """After a window of the watch: on a restart the filter takes the rival's track, and
        the angle estimate starts anew (its groups so far carry the abandoned δ)."""
        w = self._watch
        assert w is not None
        if restart is not None:
            self.x, self.P = w.x, w.P
            self.restarts.append(restart)
            windows = round(restart.at_s / self.params.dt_block)
            self.restart_samples.append(self._reset_at + windows * self.params.block)
            self.restart_news += 1
            if self.angle is not None and self.angle.active:
                self.angle = CausalAngle(self.joint, self.params, *self._angle_checks)
        if not w.active:
            self._watch = None

    def _refresh(self) -> None:
        """The angle estimate at a refresh instant; taken over when it passes."""
        assert self.angle is not None
        delta = self.angle.refresh(self.samples / self.params.block * self.params.dt_block)
        if delta is None or self.angle.switched is None:
            return
        self.joint = self.angle.switched
        self.scale = information_scale(self.joint, self.params)
        self._watch = None  # the angle passed its checks on this branch: no more watching
        self.x = delta
        self.switch_sample = self.samples

    def _window_sums(self, w: ComplexArray, p: FloatArray, rest: BoolArray) -> AngleSums:
        """The chunk's complete windows: their :class:`AngleSums` while the angle may still
        change; else the four sums at the joint's angle, as ``AngleSums`` whose ``.at`` is
        right at that angle only (cheaper)."""
        ri = self.params.rest_information
        if self.angle is not None and self.angle.active:
            return TwoAxisJoint.angle_sums_of(w, p, self.params.block, ri, rest)
        d = np.where(w != 0, p - self.joint.c0, 0.0)  # samples without w measure nothing
        s = TwoAxisJoint.window_sums(w, d, self.params.block, ri, rest)
        zero = np.zeros(len(s))
        return AngleSums(s.S1, s.S2, s.T, zero, s.U, zero, zero)

    def _refreshes_in(self, part: AngleSums, x: FloatArray, i: int, m: int) -> int:
        """The windows ``i:m`` of a chunk (their sums ``part`` and δ ``x`` after each, filtered
        at the current angle) handed to the angle estimate, with its refreshes among them;
        returns the chunk window after the one at which the angle was taken over (``m``: not
        taken over, or at the last window; :attr:`switch_sample` equal to :attr:`samples`
        says it was taken over at window ``i - 1``; the filter's δ after it is then anew).
        Counts the samples."""
        B = self.params.block
        base = self.samples  # samples up to the end of window i - 1
        a = 0  # windows of part handed over
        while a < m - i:
            ang = self.angle
            if ang is None or not ang.active:
                break
            b = min(m - i, a + ang.windows_to_refresh())
            due = ang.add_windows(part.window_range(a, b), x[a:b])
            a = b
            if due:
                self.samples = base + a * B
                self._refresh()
                if self.switch_sample == self.samples:
                    return i + a
        self.samples = base + (m - i) * B
        return m

    def update_batch(
        self, w: ComplexArray, p: FloatArray, rest: BoolArray | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Feed ``n`` samples' ``w``, ``p`` ``(n,)``: δ (rad, unwrapped; NaN before the start)
        and its variance at each ``(n,)``."""
        x, P, counts = self.update_batch_steps(w, p, rest)
        return np.repeat(x, counts), np.repeat(P, counts)

    def update_batch_steps(
        self, w: ComplexArray, p: FloatArray, rest: BoolArray | None = None
    ) -> tuple[FloatArray, FloatArray, IntArray]:
        """:meth:`update_batch` as steps: δ and variance ``(s,)``, each held for ``counts[i]``
        samples (the counts sum to n), as the hinge's
        :meth:`~magfree.stages.heading.CausalHeading.update_batch_steps`.
        """
        n = len(w)
        B = self.params.block
        if n == 0:
            return np.empty(0), np.empty(0), np.empty(0, dtype=np.intp)
        bad = ~(np.isfinite(w) & np.isfinite(p))
        if bad.any():
            w, p = np.where(bad, 0.0, w), np.where(bad, 0.0, p)
        self.last_observability = np.abs(w)
        flags = np.zeros(n, dtype=bool) if rest is None else np.asarray(rest, dtype=bool)
        before = (self.x, self.P)
        head = min(n, B - self._count)  # the samples that complete the partial window
        wl, pl = w[:head].tolist(), p[:head].tolist()
        for k in range(head):
            self.update(wl[k].real, wl[k].imag, pl[k], bool(flags[k]))
        if self._count != 0:  # no window ended in this chunk
            return np.array([before[0]]), np.array([before[1]]), np.array([n])
        xs, Ps = [before[0], self.x], [before[1], self.P]
        sums = self._window_sums(w[head:], p[head:], flags[head:])
        m = len(sums)
        i = 0
        cols = [getattr(sums, f) for f in ("S1", "S2", "Tp", "Tw", "Upp", "Up", "Uo")]
        while i < m and not self.started:  # the global search, window by window
            self.samples += B
            self._end_window(tuple(c[i] for c in cols))  # type: ignore[arg-type]
            xs.append(self.x)
            Ps.append(self.P)
            i += 1
        pieces = [np.array(xs), np.array(Ps)]
        while i < m:  # one EKF step per window, as _end_window does
            at = sums.window_range(i, m).at(self.joint.c0)
            x, P = filter_windows(at, self.scale, self.params, self.x, self.P)
            found = None if self._watch is None else self._watch.windows(at, self.x, x)
            if found is None and self._watch is not None and not self._watch.active:
                self._watch = None  # watched long enough
            stop = m if found is None else i + found[0]  # the restart's window (else m)
            if stop > i:
                part = sums.window_range(i, stop)
                x, P = x[: stop - i], P[: stop - i]
                j = self._refreshes_in(part, x, i, stop)  # where the angle was taken over
                pieces += [x[: len(x) - (stop - j)], P[: len(P) - (stop - j)]]
                # taken over at window j - 1 (also the last: j == stop)
                if self.switch_sample == self.samples:  # it holds the new δ; the rest anew
                    pieces[-2][-1] = self.x
                    self.P = float(pieces[-1][-1])
                else:
                    self.x, self.P = float(x[-1]), float(P[-1])
                if j < stop or self.switch_sample == self.samples:  # the angle taken over:
                    # the windows after it filtered anew (the watch ended there)
                    i = j
                    continue
            if found is None:
                break
            # window stop: the restart, then the angle estimate's window as in _end_window
            self._watched(found[1])
            one = sums.window_range(stop, stop + 1)
            self._refreshes_in(one, np.array([self.x]), stop, stop + 1)
            pieces += [np.array([self.x]), np.array([self.P])]
            i = stop + 1
        x_all = np.concatenate(pieces[0::2])
        P_all = np.concatenate(pieces[1::2])
        tail = n - head - m * B  # samples of the new partial window
        wl, pl = w[n - tail :].tolist(), p[n - tail :].tolist()
        for k in range(tail):
            self.update(wl[k].real, wl[k].imag, pl[k], bool(flags[n - tail + k]))
        # window i ends at chunk sample head - 1 + i·B: the state before the chunk holds for
        # head - 1 samples, each window's for B, the last one's to the end of the chunk
        counts = np.full(len(x_all), B)
        counts[0] = head - 1
        counts[-1] = tail + 1
        return x_all, P_all, counts


def causal_heading_two_axis(
    q_E1_S1: FloatArray,
    q_E2_S2: FloatArray,
    joint: TwoAxisJoint,
    params: HeadingParams,
    rest: BoolArray | None = None,
) -> tuple[FloatArray, FloatArray, CausalTwoAxisHeading]:
    """Causal δ (rad, unwrapped; NaN before the start) and variance ``(N,)`` of a recording.

    :class:`CausalTwoAxisHeading` fed the whole recording at once (the given angle); returned
    with it (its ``start`` says how the search ended).
    """
    h = CausalTwoAxisHeading(params, joint)
    w, d = joint.measurements(q_E1_S1, q_E2_S2)
    x, P, counts = h.update_batch_steps(w, d + joint.c0, rest)
    return np.repeat(x, counts), np.repeat(P, counts), h
