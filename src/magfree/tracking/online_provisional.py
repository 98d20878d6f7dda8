"""Provisional online axes: that part of :class:`magfree.HingeTracker` with estimated axes.

The online axis estimate (:class:`~magfree.tracking.online_axes.OnlineAxes`) hands over each
estimate it takes over (:func:`take`). A converged one is tracked with from the next sample. One
that has not converged but may (``provisional``: ``AxisSettings.provisional_std_deg``) is
tracked with *provisionally* while no converged estimate has been in use: the output is there
from then on (``HingeTracker.axes_provisional_since``), and the variance of δ its uncertainty
causes (``heading_std_deg`` of the estimate, rad², ``HingeTracker._axes_var``) is added to the
filter's in the rating (:func:`rating`; per sample in ``HingeTracker._set_heading``) until a
converged estimate takes over (``HingeTracker.axes_converged_at``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ..stages.axes import HingeAxes
from ..stages.heading import rating_from_variance
from .online_axes import OnlineAxes
from .results import StreamChunk

if TYPE_CHECKING:
    from .online import HingeTracker


def start(tr: HingeTracker) -> None:
    """Set up ``tr``'s online axis estimate: ``tr._online`` (the schedule, handing over to
    :func:`take`) and ``tr._estimator``."""
    tr._online = OnlineAxes(tr.rate, tr.settings, partial(take, tr))
    tr._estimator = tr._online.estimator


def take(tr: HingeTracker, result: HingeAxes, converged: bool, provisional: bool) -> None:
    """An online estimate taken over: tracked with from now on if it has converged, or
    provisionally if it may be and no converged estimate has been in use."""
    tr.axes = result
    if converged:
        tr._use_axes(result.axis1, result.axis2)
        if tr.axes_converged_at is None:
            tr.axes_converged_at = tr.n / tr.rate
        tr.axes_provisional_since = None
        tr._axes_var = 0.0
    elif provisional and (tr._heading is None or tr.axes_provisional):
        tr._use_axes(result.axis1, result.axis2)
        if tr.axes_provisional_since is None:
            tr.axes_provisional_since = tr.n / tr.rate
        tr._axes_var = math.radians(result.heading_std_deg) ** 2


def rating(tr: HingeTracker, chunk: StreamChunk) -> StreamChunk:
    """A hinge chunk's rating with the provisional axes' variance of δ added (the chunk as it
    is when the axes in use are not provisional)."""
    if not tr._axes_var:
        return chunk
    var = chunk.heading_variance + tr._axes_var
    rated = rating_from_variance(var, tr._heading_params)
    return replace(chunk, rating=np.where(np.isnan(chunk.rating), np.nan, rated))
