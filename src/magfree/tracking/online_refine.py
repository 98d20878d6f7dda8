"""Given hinge axes refined online: that part of :class:`magfree.HingeTracker` (``dof=1``).

With ``Settings.axes_refine`` a hinge tracker with given axes feeds the online axis estimator
(:class:`~magfree.stages.axes.HingeAxisEstimator`, its bounded store) beside the tracking, and
the online schedule (:class:`~magfree.tracking.online_axes.OnlineAxes`) checks the given axes
on its chunks (:class:`~magfree.stages.axes_refine.RefineSteps`: one step per sample in
``update()``, the same takeover sample in ``update_batch()``) at refresh instants
``Settings.axis_refresh`` apart, the interval doubling after each check, on to
:data:`REFRESH_MAX` (a dozen checks in an hour, each on up to 256 s of motion) — but only to
``Settings.axis_refresh_max`` (60 s) while no check had the motion to judge the axes
(:func:`judged`: a stream that starts at rest is checked within a minute of the motion
starting, not up to 17 min later).

A refinement accepted is tracked with from the next sample (later checks may refine the given
axes further); the joint angle keeps its zero: ``reference_quat_rel``, or the pose in which
the given axes' hinge frames coincide (:func:`magfree.stages.axes_refine.zero_pose`). A check
not accepted leaves the axes in use (the given, or the last accepted) and says why
(:attr:`magfree.HingeTracker.axes_refinement` ``reason``): while the given are in use, why
they are; once refined ones are, that a later check did not confirm them (the motion no
longer fits them: a sensor moved on its segment, or the joint does not fit one hinge
throughout), said once (``HingeTracker.notes``, a ``MagfreeWarning``) and kept in the result's
warnings, while the refined axes stay in use (no jump); a later check that refines them again
clears it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from ..stages import axes_refine
from ..stages._steps import Stepwise
from ..stages.axes_moments import ChunkParts
from ..stages.axes_refine import AxesRefinement
from . import online_notes
from .online_axes import OnlineAxes

if TYPE_CHECKING:
    from .online import HingeTracker

# the longest interval between two checks of given axes (their refinement), s: the intervals
# double from Settings.axis_refresh on (measured when a check cost 20–60 ms on the 256 s of
# motion the estimator keeps at most: every 60 s made causal tracking 20 times slower; from
# the chunks' moments, stages.axes_moments, it costs about 4 ms)
REFRESH_MAX = 1024.0


def start(
    tr: HingeTracker,
    estimate: Callable[[], Stepwise[Any]] | None = None,
    settled: Callable[[Any], bool | None] | None = None,
    use: Callable[[HingeTracker, AxesRefinement, Any], None] | None = None,
    dof: int = 1,
    refresh: float | None = None,
) -> None:
    """Set up the checks of ``tr``'s given axes (``tr.axis1``, ``tr.axis2`` in use):
    ``tr.axes_refinement`` (none yet), ``tr._online`` (the schedule) and ``tr._estimator``.

    The hinge's by default; a two-axis joint's (:mod:`~magfree.tracking.online_two_axis_refine`)
    passes its check (``estimate``: its result's first item the :class:`AxesRefinement`), its
    ``settled`` and ``use(tr, refinement, result)``, which tracks with accepted axes, and the
    base interval of its checks (``refresh``, s; default ``Settings.axis_refresh``)."""
    cache: dict[tuple[int, int], ChunkParts] = {}  # the chunks' parts, made once (steps)
    first = axes_refine.given(tr.axis1, tr.axis2, "no online estimate of the axes yet")
    tr.axes_refinement = replace(first, dof=dof)
    base = tr.settings.axis_refresh if refresh is None else refresh
    longer = replace(tr.settings, axis_refresh=base, axis_refresh_max=max(REFRESH_MAX, base))
    tr._online = OnlineAxes(
        tr.rate,
        longer,
        lambda ref, settled, provisional: take(tr, ref, use),  # only axis estimates are provisional
        estimate=estimate or (lambda: steps(tr, cache)),
        settled=settled or (lambda ref: judged(tr, ref)),
        unsettled_max=max(tr.settings.axis_refresh_max, base),
    )
    tr._estimator = tr._online.estimator


def start_given(tr: HingeTracker, dof: int) -> None:
    """Given axes in use (``tr.axis1``, ``tr.axis2``): their record ``tr.axes_refinement``
    (a hinge's; a two-axis joint's once checked) and, with ``Settings.axes_refine``, their
    online checks — the hinge's (:func:`start`) or a two-axis joint's
    (:mod:`~magfree.tracking.online_two_axis_refine`)."""
    if dof == 1:
        tr.axes_refinement = axes_refine.given(tr.axis1, tr.axis2)
        if tr.settings.axes_refine:
            start(tr)
    elif tr.settings.axes_refine:
        from . import online_two_axis_refine  # (it builds on this module)

        online_two_axis_refine.start(tr)


def judged(tr: HingeTracker, ref: AxesRefinement) -> bool:
    """Whether a check had the motion to judge the axes (enough chunks, the joint moved):
    only then does the interval to the next check grow past ``Settings.axis_refresh_max``."""
    assert tr._estimator is not None
    return bool(ref.motion_deg >= tr._estimator.settings.min_joint_motion_deg)


def steps(
    tr: HingeTracker, cache: dict[tuple[int, int], ChunkParts] | None = None
) -> axes_refine.RefineSteps:
    """The refinement of the given axes on the online estimator's chunks so far, in steps
    (started by the online schedule at its refresh instants); ``cache`` keeps the chunks'
    parts of the problem from one check to the next (``RefineSteps``)."""
    assert tr._estimator is not None and tr.axes_refinement is not None
    s = tr.settings
    return axes_refine.RefineSteps(
        tr._estimator,
        tr.axes_refinement.given1,
        tr.axes_refinement.given2,
        s.axes_refine_max_std_deg,
        s.axes_refine_max_change_deg,
        online=True,
        soft_mount=s.mount == "soft",
        cache=cache,
    )


def take(
    tr: HingeTracker,
    result: Any,
    use: Callable[[HingeTracker, AxesRefinement, Any], None] | None = None,
) -> None:
    """A check of the given axes taken over (the online schedule, after sample ``tr.n``):
    tracked with from the next sample when accepted, the joint angle's zero kept (the given
    axes' zero pose, or ``reference_quat_rel``). One not accepted leaves the axes in use (the
    given, or the last accepted) and says why (module docstring)."""
    current = tr.axes_refinement
    assert current is not None
    ref = result if use is None else result[0]
    ref = replace(ref, time_s=tr.n / tr.rate)  # taken over now: used from the next sample
    if not ref.refined:
        if not current.refined:
            tr.axes_refinement = ref
        elif not ref.agrees:  # the axes in use stay (no jump), the doubt is recorded and said
            first = not current.reason
            why = f"a later check, at {ref.time_s:.1f} s, did not confirm them: {ref.reason}"
            tr.axes_refinement = replace(current, reason=why, contradicted=ref.contradicted)
            if first:
                online_notes.say(tr, tr.axes_refinement.summary())
        return
    if current.refined:  # refined further: used since the first switch
        ref = replace(ref, time_s=current.time_s)
    tr.axes_refinement = ref
    if use is not None:  # a two-axis joint's
        use(tr, ref, result)
        return
    if tr._zero is None:  # the zero pose the given axes define
        tr._zero = axes_refine.zero_pose(ref.given1, ref.given2)
    tr._use_axes(ref.axis1, ref.axis2)
