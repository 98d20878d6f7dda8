"""What :class:`magfree.HingeTracker` says while it runs: its notes, each said once.

The tracker keeps them in ``HingeTracker.notes`` and, while ``HingeTracker.warn_notes``, also
warns them (``MagfreeWarning``; ``track(causal=True)`` and ``magfree stream`` say them their own
way). They are: the given axes do not fit the motion (the live fit watch,
:class:`~magfree.tracking.fit_watch.FitWatch`, after each sample or chunk), a two-axis joint's
angle between the axes taken over, contradicted by the motion or estimated too far from the
given one (:func:`~magfree.tracking.fit_watch.angle_note`, once the estimate has news), a
restart of the two-axis heading on the other branch
(:func:`magfree.tracking.online_two_axis.restart_notes`), and a later check that did not
confirm refined axes (:mod:`magfree.tracking.online_refine`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..inputs import quality
from ..settings import Settings
from . import notes
from .fit_watch import FitWatch, angle_note

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]


def fit_watch(rate: float, settings: Settings, dof: int) -> FitWatch:
    """The live watch of given axes (``dof`` 1: hinge, 2: two-axis joint) at ``rate`` Hz."""
    what = "joint axes" if dof == 2 else "hinge axes"
    return FitWatch(rate, notes.fit_limit(settings, dof), what)


def say(tr: HingeTracker, message: str) -> None:
    """Say ``message`` (once: the callers say each thing once), unless ''."""
    if message:
        tr.notes.append(message)
        if tr.warn_notes:
            quality.warn(message)


def after_sample(tr: HingeTracker) -> None:
    """The watches after sample ``tr.n`` (``update()``): its residual, the angle's news."""
    if tr._fit is not None:
        say(tr, tr._fit.add_one(tr.residual, tr.n))
    if tr._angle_open is not None and tr._angle_open.news:
        angle_news(tr)


def after_chunk(tr: HingeTracker, residual: FloatArray) -> None:
    """The watches after a chunk (``update_batch()``) whose residuals ``(n,)`` end at sample
    ``tr.n``: as :func:`after_sample` for each."""
    if tr._fit is not None:
        say(tr, tr._fit.add(residual, tr.n - len(residual)))
    if tr._angle_open is not None and tr._angle_open.news:
        angle_news(tr)


def angle_news(tr: HingeTracker) -> None:
    """The angle between the axes taken over, contradicted by the motion, or estimated too far
    from the given one: said once each."""
    assert tr._angle_open is not None
    note = angle_note(tr._heading) or ""
    tr._angle_open.news = False
    if not tr._angle_open.active:
        tr._angle_open = None
    say(tr, note)
