"""Causal tracking of a whole recording: the streaming tracker run on it at once."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..inputs import quality
from ..settings import Settings
from ..stages.axes import given_axes
from ..stages.heading import rating_from_variance
from . import notes, online_two_axis
from .online import HingeTracker
from .results import TrackResult

FloatArray = NDArray[np.float64]


def track_causal(
    arrays: dict[str, FloatArray],
    rate: float,
    j1: FloatArray | None,
    j2: FloatArray | None,
    settings: Settings,
    ref: FloatArray | None,
    screened: list[str],
    dof: int = 1,
) -> TrackResult:
    tracker = HingeTracker(rate, j1, j2, settings, reference_quat_rel=ref, dof=dof)
    # track() applied magfree.inputs.plausibility and .pairing to the arrays
    tracker.screen.done = tracker.screen.later_done = True
    tracker.warn_notes = False  # what it says while running is said below, of the whole
    tracker.update_batch(arrays["gyr1"], arrays["acc1"], arrays["gyr2"], arrays["acc2"])
    c = tracker.last_chunk
    found = screened + notes.input_notes(arrays, rate)
    found += tracker.dropout_notes()
    if tracker.axes_refinement is not None:
        found.append(tracker.axes_refinement.message())
    provisional = False
    if j1 is None:
        if not tracker.axes_converged:
            raise ValueError(
                f"axis1/axis2: hinge axes not identifiable from the motion (online: "
                f"{tracker.axes_status()}): no joint angle; give the axes if you know them"
            )
        else:
            first = int(np.argmax(np.isfinite(c.quat_rel[:, 0])))
            converged = tracker.axes_converged_at
            provisional = converged is not None and first < round(converged * rate)
            if provisional:
                s = settings.axes
                found.append(
                    f"hinge axes estimated online; output from {first / rate:.1f} s on "
                    f"provisional axes (axis std ≤ {s.provisional_std_deg:g}°, two estimates "
                    f"within {s.provisional_agreement_deg:g}°; the rating includes the heading "
                    f"uncertainty they cause), converged from {converged:.1f} s "
                    f"({tracker.axes.method}); NaN before"
                )
            else:
                found.append(
                    f"hinge axes estimated online; output from {first / rate:.1f} s, when they "
                    f"had converged ({tracker.axes.method}); NaN before"
                )
    what = "hinge axes"
    if dof == 2:
        what = "joint axes"
        start = tracker.heading_start
        if start is None:
            raise ValueError(
                f"heading offset: the recording ({c.quat_rel.shape[0] / rate:.1f} s) is too "
                "short for the global search of the 2-DoF heading: no output"
            )
        found += notes.heading_starts([start], c.heading_offset, rate, causal=True)
        found += online_two_axis.restart_notes(tracker)
        angle = tracker.axes_angle
        if angle is not None:  # the causal angle estimate: taken over, or why not
            if angle.contradicted:
                raise ValueError(angle.refusal())
            found.append(angle.message())
    vertical = "both axes near vertical" if dof == 2 else "hinge axis near vertical"
    rating = c.rating
    if provisional:
        # phases of a low rating from the heading filter alone: the provisional axes' share
        # of it is the note above
        filt = rating_from_variance(c.heading_variance, settings.heading_params(rate))
        rating = np.where(np.isnan(c.rating), np.nan, filt)
    found.append(
        quality.describe_phases(
            quality.unobservable_phases(rating, c.observability, c.rest, rate, vertical=vertical)
        )
    )
    limit = notes.fit_limit(settings, dof)
    residual = np.abs(c.residual)
    found.append(notes.axes_fit(residual, j1 is not None, limit, what))
    messages = notes.issue(found)
    return TrackResult.from_chunk(
        c,
        tracker.axis1,
        tracker.axis2,
        rate,
        warnings=messages,
        axes=tracker.axes if j1 is None else given_axes(j1, j2),
        reference_quat_rel=tracker.zero_quat_rel,
        axes_angle=tracker.axes_angle,
        axes_refinement=tracker.axes_refinement,
    )
