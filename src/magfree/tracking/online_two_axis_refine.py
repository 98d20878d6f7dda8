"""Given two-axis joint axes refined online: that part of :class:`magfree.HingeTracker` (``dof=2``).

The twin of :mod:`magfree.tracking.online_refine` (the hinge's), on the same schedule
(:class:`~magfree.tracking.online_axes.OnlineAxes`: refresh instants ``Settings.axis_refresh``
apart, the interval doubling after each check that had the motion to judge the axes, to
``online_refine.REFRESH_MAX``) and with the same reporting (``HingeTracker.axes_refinement``,
a later check that does not confirm refined axes said once; ``TrackResult.axes_refinement``,
the stream's live event, the output metadata). What differs is the check itself, the offline
refinement of the two-axis joint (:func:`magfree.tracking.track_axes.refine_given_two_axes`,
:mod:`magfree.stages.two_axis_refine`) run on a bounded store:

- the samples are those the online axis estimator keeps
  (:class:`~magfree.stages.axes.HingeAxisEstimator`, fed by the tracker as for the hinge: at
  most ``AxisSettings.max_chunks`` chunks of decimated orientations, the chunks whose sensors
  change inclination most kept — what separates the axes from δ, module docstring of
  :mod:`~magfree.stages.two_axis_refine`);
- beside them the δ tracked at each of their samples (:class:`DeltaLog`, bounded by that store
  plus one chunk and a fold buffer);
- each run of contiguous samples is one segment of the fit (δ's random walk does not link
  chunks far apart in time); after a restart of the heading on the other branch the δ logged
  before it is dropped (tracked on the wrong branch).

Acceptance is the offline one unchanged (std ≤ ``Settings.axes_refine_max_std_deg`` with the
quarters' scatter, moved ≤ ``Settings.axes_refine_max_change_deg``, moved > 2 std, each quarter
identifying what the whole does). An accepted check is tracked with from the next sample, in
``update()`` and ``update_batch()`` alike (the schedule's takeover sample): the heading filter
takes the refined joint (:meth:`~magfree.stages.heading_two_axis.CausalTwoAxisHeading.set_joint`),
δ carried with its variance widened by what the axes' change can turn it, the angle between the
axes being the refined one (the causal angle estimate ends: its sums carry the old axes); the
joint angles keep the user's zero (``reference_quat_rel``, else the given axes' zero pose, as
offline). The check runs in steps (the whole store's fit, each quarter's; up to a few tens of
ms each on a full store), one step per sample in ``update()`` as the hinge's.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Generator
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..stages import axes_refine, two_axis_refine
from ..stages._steps import Stepwise
from ..stages._threads import one_blas_thread
from ..stages.axes_refine import AGREE_STD, AxesRefinement
from ..stages.axes_sign import angle_deg
from ..stages.heading_two_axis import CausalTwoAxisHeading
from ..stages.two_axis import TwoAxisJoint
from ..stages.two_axis_angle import AxesAngle
from . import online_notes, online_refine
from .track_axes import refine_given_two_axes_steps

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

Checked = tuple[AxesRefinement, TwoAxisJoint | None, AxesAngle]

# online, a refinement moves the axes further than AGREE_STD std plus this, deg: checked again
# at each refresh instant (a dozen an hour), the offline rule alone switched correct axes on
# 2 of 10 simulated joints (moved 1.05° ± 0.52°, 0.23° ± 0.09°: just beyond 2 std)
ONLINE_MARGIN_DEG = 0.5
# the base interval of the checks, s: a quarter of the motion the fit needs (MIN_GROUPS s),
# the first fit within that of its having enough; from there the intervals double (the
# hinge's Settings.axis_refresh, 2 s, made four fits in the first minute: 1.6× its cost)
REFRESH = two_axis_refine.MIN_GROUPS * two_axis_refine.GROUP_SECONDS / two_axis_refine.PARTS
_FOLD = 4096  # tracker samples of δ buffered before they are folded into the log


class DeltaLog:
    """The tracked δ at the samples the online axis estimator may keep, bounded.

    Parameters
    ----------
    block : int
        Tracker samples per decimated sample of the estimator; decimated sample ``k`` covers
        tracker samples ``k·block … k·block + block − 1`` (counted from the first), and its δ
        is that of the last of them.
    """

    def __init__(self, block: int) -> None:
        self.block = block
        self._raw = np.empty(_FOLD)
        self._n_raw = 0
        self._raw_start = 0  # tracker sample of _raw[0] (a multiple of block)
        self.index: IntArray = np.empty(0, dtype=np.int64)  # decimated samples, increasing
        self.value: FloatArray = np.empty(0)  # δ at them, rad (NaN: not tracked)
        # what the checks keep between them (check()): the restarts of the heading on the
        # other branch seen, the given axes' joint at the angle in use (built once per angle:
        # a TwoAxisJoint costs ~2 ms)
        self.restarts = 0
        self.joint: tuple[float, TwoAxisJoint] | None = None  # (the c0 in use, the joint)

    def forget(self, before: int) -> None:
        """Drop the δ of the tracker samples before ``before`` (a restart of the heading on
        the other branch at that sample: the samples before it were tracked on the wrong
        branch, far from any δ the fit can reach from there; those after it are kept)."""
        b = self.block
        self.value[self.index * b + b - 1 < before] = np.nan  # δ of a block: its last sample's
        self._raw[: max(0, min(self._n_raw, before - self._raw_start))] = np.nan

    def add_one(self, delta: float) -> None:
        """The δ of the next tracker sample (rad, NaN when none)."""
        if self._n_raw == len(self._raw):
            self._fold()
        self._raw[self._n_raw] = delta
        self._n_raw += 1

    def add(self, delta: FloatArray) -> None:
        """The δ of the next tracker samples ``(n,)``."""
        while len(delta):
            if self._n_raw == len(self._raw):
                self._fold()
            take = min(len(self._raw) - self._n_raw, len(delta))
            self._raw[self._n_raw : self._n_raw + take] = delta[:take]
            self._n_raw += take
            delta = delta[take:]

    def _fold(self, keep: IntArray | None = None, recent: int = 0) -> None:
        """Move the complete blocks of the buffer into the log; with ``keep`` (the decimated
        samples the estimator holds) drop the rest, but for the last ``recent``."""
        b = self.block
        m = self._n_raw // b
        if m:
            raw = self._raw[: self._n_raw]
            self.index = np.concatenate(
                (self.index, self._raw_start // b + np.arange(m, dtype=np.int64))
            )
            self.value = np.concatenate((self.value, raw[b - 1 : m * b : b]))
            rest = self._n_raw - m * b
            self._raw[:rest] = raw[m * b :]
            self._n_raw = rest
            self._raw_start += m * b
        if keep is not None and len(self.index):
            last = self._raw_start // b  # the next decimated sample
            hold = np.isin(self.index, keep) | (self.index >= last - recent)
            self.index, self.value = self.index[hold], self.value[hold]

    def at(self, index: IntArray, recent: int) -> FloatArray:
        """δ at the decimated samples ``index`` (increasing) ``(m,)``, NaN where not logged;
        the log keeps those and the last ``recent`` from now on."""
        self._fold(index, recent)
        pos = np.clip(np.searchsorted(self.index, index), 0, max(len(self.index) - 1, 0))
        if not len(self.index):
            return np.full(len(index), np.nan)
        return np.where(self.index[pos] == index, self.value[pos], np.nan)


class RefineTwoAxesSteps(Stepwise[Checked]):
    """The check of the given axes of ``tr`` on the samples stored so far, in steps: the whole
    store's fit, then each quarter's (:func:`check`)."""

    def __init__(self, tr: HingeTracker) -> None:
        super().__init__(one_blas_thread)  # small products: BLAS threads would only spin
        self._steps = check(tr)

    def start(self) -> bool:
        try:
            next(self._steps)
        except StopIteration as stop:
            return self.finish(stop.value)
        return self.pause(self.start)


def start(tr: HingeTracker) -> None:
    """Set up the checks of ``tr``'s given two-axis joint axes (``tr.axis1``, ``tr.axis2``
    in use): ``tr.axes_refinement`` (none yet), the schedule, its estimator and ``tr._deltas``."""
    online_refine.start(
        tr,
        estimate=lambda: RefineTwoAxesSteps(tr),
        settled=judged,
        use=use,
        dof=2,
        refresh=max(tr.settings.axis_refresh, REFRESH),
    )
    assert tr._estimator is not None
    est = tr._estimator
    tr._deltas = DeltaLog(max(1, round(est.rate / est.decimated_rate)))


def judged(checked: Checked) -> bool | None:
    """Whether a check had the motion to judge the axes: it identified them (refined, agreed
    or contradicted); only then does the interval to the next check grow past
    ``Settings.axis_refresh_max``. None: too little tracked to fit (less than
    ``two_axis_refine.MIN_GROUPS`` s), the next check after ``Settings.axis_refresh`` (the
    first fit as soon as there is enough; cheap until then)."""
    ref = checked[0]
    if not np.isfinite(ref.moved_deg).any() and not ref.refined:
        return None
    return bool(ref.refined or ref.agrees or ref.contradicted)


def check(tr: HingeTracker) -> Generator[None, None, Checked]:
    """The offline refinement of the given axes on the stored samples and their δ, in steps
    (a generator whose value is the result; the samples are those stored when it starts)."""
    est, log, h, given = tr._estimator, tr._deltas, tr._heading, tr.axes_refinement
    assert est is not None and log is not None and given is not None
    assert isinstance(h, CausalTwoAxisHeading)
    if len(h.restarts) != log.restarts:  # δ on the wrong branch until then: not used
        log.restarts = len(h.restarts)
        log.forget(h.restart_samples[-1])
    chunks = est.kept_chunks()
    angle = tr.axes_angle
    assert angle is not None
    # the given axes, at the angle between them in use (as offline: the chosen angle's joint)
    if log.joint is None or log.joint[0] != h.joint.c0:
        base = TwoAxisJoint(given.given1, given.given2, tr.reference_quat_rel)
        log.joint = (h.joint.c0, base.with_angle(math.acos(h.joint.c0)))
    joint = log.joint[1]
    recent = round(est.settings.chunk_duration * est.decimated_rate) + 1
    stored = sum(len(c.index) for c in chunks) / est.decimated_rate
    if stored < two_axis_refine.MIN_GROUPS * two_axis_refine.GROUP_SECONDS:  # cheap: no fit
        log.at(np.concatenate([c.index for c in chunks] or [np.empty(0, np.int64)]), recent)
        why = (
            f"about {stored:.0f} s of motion stored, {two_axis_refine.MIN_GROUPS:g} s needed to "
            "refine the axes"
        )
        kept = axes_refine.given(given.given1, given.given2, why)
        return replace(kept, dof=2, online=True), None, angle
    index = np.concatenate([c.index for c in chunks])
    q1 = np.concatenate([c.data[:, 0:4] for c in chunks])
    q2 = np.concatenate([c.data[:, 4:8] for c in chunks])
    delta = log.at(index, recent)
    cuts = np.flatnonzero(np.diff(index) != 1) + 1
    bounds = np.concatenate(([0], cuts, [len(index)]))
    segments = [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
    params = tr._heading_params
    params = replace(params, info_scale=params.info_scale * log.block)  # per stored sample
    ref, new, checked_angle = yield from refine_given_two_axes_steps(
        q1, q2, delta, est.decimated_rate, joint, params, tr.settings, angle, segments
    )
    ref = replace(ref, online=True)
    if ref.refined and (ref.moved_deg <= AGREE_STD * ref.std_deg + ONLINE_MARGIN_DEG).all():
        m, sd = ref.moved_deg, ref.std_deg
        why = (
            f"they agree with the motion: refined {m[0]:.2f}° and {m[1]:.2f}° from them, "
            f"within {AGREE_STD:g} standard deviations ({sd[0]:.2f}°, {sd[1]:.2f}°) plus "
            f"{ONLINE_MARGIN_DEG:g}° (online)"
        )
        kept = replace(ref, axis1=ref.given1, axis2=ref.given2, refined=False, agrees=True)
        return replace(kept, reason=why), None, angle
    return ref, new, checked_angle


def use(tr: HingeTracker, ref: AxesRefinement, checked: Checked) -> None:
    """Track with the refined joint of ``checked`` from the next sample (module docstring)."""
    _, joint, angle = checked
    h = tr._heading
    assert joint is not None and isinstance(h, CausalTwoAxisHeading)
    if tr._angle_open is not None and tr._angle_open.news:  # said before the estimate ends
        online_notes.angle_news(tr)  # (update_batch says it only after the whole chunk)
    # δ carried; the axes' turn can turn it as much (and the angle's change)
    old = tr._two
    assert old is not None
    turn = max(
        angle_deg(old.axis1, joint.axis1),
        angle_deg(old.axis2, joint.axis2),
        abs(math.degrees(math.acos(old.c0) - math.acos(joint.c0))),
    )
    h.set_joint(joint, math.radians(turn) ** 2)
    tr._two, tr.axis1, tr.axis2 = joint, joint.axis1, joint.axis2
    tr._axes_angle = replace(angle, since_s=ref.time_s) if angle.estimated else angle
    tr._angle_open = None
