"""What the live tracker says while it runs, one line per event (:class:`Events`): estimating
the axes, axes converged (with their certainty), given axes refined from the motion (or
contradicted by it), long dropouts, phases where δ is not observable, and the tracker's own notes
(``HingeTracker.notes``: the given axes do not fit the motion; a two-axis joint's angle between
the axes taken over, or contradicted)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..inputs.quality import describe_phases
from ..stages.heading import rating_from_variance
from ..tracking.online import HingeTracker

Notify = Callable[[str], None]

LOW_RATING = 0.25  # δ not observable: rating below this (as quality.unobservable_phases) ...
LOW_RATING_MIN = 2.0  # s: ... for at least this long


class Events:
    """What the tracker is doing, one line per event (to ``notify``), not one per sample."""

    def __init__(self, tracker: HingeTracker, notify: Notify) -> None:
        self.tr = tracker
        self.notify = notify
        self.estimating = tracker.axes_converged is False
        self._axes = None
        self._refinement = tracker.axes_refinement  # given axes: their refinement, as said
        self._last_note = -math.inf
        self._low_since: float | None = None
        self._low_n = 0
        self._low_rest = 0
        self._low_obs = 0.0
        self._low_said = False
        self._provisional_said = False
        self._params = tracker.settings.heading_params(tracker.rate)
        self._drop: tuple[float, int] | None = None  # start time and samples of a dropout
        self._drop_said = False  # it was warned about already (a gap in the timestamps)
        self.bridged = 0  # dropouts short enough to be bridged
        self.long_dropouts = 0
        self.finite_outputs = 0
        self._notes = 0  # the tracker's notes said so far
        tracker.warn_notes = False  # said here, as events
        if self.estimating:
            notify(
                "estimating the hinge axes from the motion: the output is NaN until they "
                "have converged (move the joint through its range)"
            )

    def sample(self, t: float, missing: bool, rate: float) -> None:
        """After one sample at ``t`` s; ``missing``: its input had a NaN value."""
        tr = self.tr
        if tr.axes is not self._axes:
            self._new_axes(t)
        if tr.axes_refinement is not self._refinement:
            self._new_refinement(t)
        if missing:
            self.missing(t, 1)
        elif self._drop is not None:
            self._end_dropout(t, rate)
        if tr.quat_rel[0] == tr.quat_rel[0]:  # not NaN
            self.finite_outputs += 1
        while self._notes < len(tr.notes):  # the axes do not fit, the angle taken over, ...
            self.notify(tr.notes[self._notes])
            self._notes += 1
        rating = tr.rating
        if tr.axes_provisional:  # the heading filter's own rating: the axes' share was said
            rating = float(rating_from_variance(tr.heading_variance, self._params))
        if rating < LOW_RATING:
            if self._low_since is None:
                self._low_since, self._low_n, self._low_rest, self._low_obs = t, 0, 0, 0.0
            self._low_n += 1
            self._low_rest += tr.rest
            obs = tr.observability
            self._low_obs += obs if obs == obs else 0.0
            if not self._low_said and t - self._low_since >= LOW_RATING_MIN:
                self._low_said = True
                self.notify(
                    f"t = {t:.2f} s: heading offset not observable since t = "
                    f"{self._low_since:.2f} s ({self._reason()}): held, rating {rating:.2f}"
                )
        elif self._low_since is not None:  # rating fine again, or NaN (no axes, dropout)
            if self._low_said and rating == rating:
                self.notify(
                    f"t = {t:.2f} s: heading offset observable again (rating {rating:.2f}); "
                    + describe_phases([(self._low_since, t, self._reason())])
                )
            self._low_since, self._low_said = None, False

    def missing(self, t: float, m: int, said: bool = False) -> None:
        """``m`` samples from ``t`` s had no values (a dropout); ``said``: already warned."""
        start, n = self._drop if self._drop is not None else (t, 0)
        self._drop = (start, n + m)
        self._drop_said |= said

    def _reason(self) -> str:
        if self._low_rest > 0.5 * self._low_n:
            return "both sensors at rest"
        if self._low_obs < 0.25 * self._low_n:
            return "both axes near vertical" if self.tr.dof == 2 else "hinge axis near vertical"
        return "little information about the heading"

    def _new_axes(self, t: float) -> None:
        tr, old = self.tr, self._axes
        self._axes = ax = tr.axes
        if ax is None:
            return
        converged = tr.axes_converged and np.allclose(tr.axis1, ax.axis1)
        axes = f"axis1 {_vec(ax.axis1)} (S1), axis2 {_vec(ax.axis2)} (S2)"
        if converged and self.estimating:
            self.estimating = False
            self.notify(
                f"t = {t:.2f} s: hinge axes converged: {axes}, certainty {ax.certainty:.2f}; "
                "tracking"
            )
        elif self.estimating and tr.axes_provisional and not self._provisional_said:
            self._provisional_said = True
            self.notify(
                f"t = {t:.2f} s: provisional hinge axes (not converged, axis std "
                f"{float(np.max(ax.axis_std_deg)):.1f}°): {axes}; tracking, the rating includes "
                "their uncertainty"
            )
        elif converged and old is not None and _angle_deg(old.axis1, ax.axis1) > 1.0:
            self.notify(f"t = {t:.2f} s: hinge axes refined: {axes}, certainty {ax.certainty:.2f}")
        elif self.estimating and t - self._last_note >= 20.0:
            self._last_note = t
            self.notify(f"t = {t:.2f} s: hinge axes not converged yet: {tr.axes_status()}")

    def _new_refinement(self, t: float) -> None:
        """Given axes: say when they are first refined, first contradicted, or first read as
        sensors turned on soft tissue (``mount="soft"``), and a contradiction after that note
        (a warning: the sensor sits farther off than a turn on soft tissue)."""
        old, ref = self._refinement, self.tr.axes_refinement
        self._refinement = ref
        if ref is None:
            return
        first = old is None or not (old.refined or old.contradicted or old.turned)
        worse = old is not None and old.turned and ref.contradicted
        if (first and (ref.refined or ref.contradicted or ref.turned)) or worse:
            self.notify(f"t = {t:.2f} s: {ref.summary()}")

    def _end_dropout(self, t: float, rate: float) -> None:
        assert self._drop is not None
        start, n = self._drop
        said, self._drop, self._drop_said = self._drop_said, None, False
        if n <= self.tr.settings.max_bridge_gap * rate:
            self.bridged += 1
            return
        self.long_dropouts += 1
        if not said:
            self.notify(
                f"t = {t:.2f} s: dropout t = {start:.3f}–{t:.3f} s ({n} samples): no output "
                "there; the fusion and the heading estimate started anew"
            )


def _vec(v) -> str:
    return ",".join(f"{c:.4f}" for c in v)


def _angle_deg(a, b) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(np.dot(a, b))))))
