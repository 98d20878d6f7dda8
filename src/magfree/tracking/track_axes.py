"""The axes :func:`magfree.tracking.track.track` tracks with, offline: hinge axes estimated
from the motion (``stages.axes``) or given and refined from it (``stages.axes_refine``), a
two-axis joint built from its given axes, the angle between them chosen (given, or estimated:
``stages.two_axis_angle``) and the given 2-DoF axes refined on the track
(``stages.two_axis_refine``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Generator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..settings import Settings
from ..stages import axes_refine
from ..stages import heading_two_axis as h2
from ..stages.axes import HingeAxes, HingeAxisEstimator, estimate_hinge_axes
from ..stages.axes_refine import AxesRefinement
from ..stages.heading import HeadingParams
from ..stages.two_axis import TwoAxisJoint
from ..stages.two_axis_angle import AxesAngle, estimate_axes_angle, given_angle
from ..stages.two_axis_refine import refine_two_axes_steps, run_steps

FloatArray = NDArray[np.float64]

FEED_ROWS = 4096  # samples fed to the axis estimator at a time (offline refinement)


def refine_hinge_axes(
    arrays: dict[str, FloatArray],
    q1: FloatArray,
    q2: FloatArray,
    rate: float,
    j1: FloatArray,
    j2: FloatArray,
    settings: Settings,
) -> AxesRefinement:
    """The given hinge axes refined from the recording and its orientations, when
    ``Settings.axes_refine`` (:mod:`magfree.stages.axes_refine`); else the given ones."""
    if not settings.axes_refine:
        return axes_refine.given(j1, j2)
    est = HingeAxisEstimator(rate, settings.axes, settings.fusion)
    cols = (q1, q2, arrays["gyr1"], arrays["acc1"], arrays["gyr2"], arrays["acc2"])
    for a in range(0, len(q1), FEED_ROWS):  # in pieces that stay in the cache; checked input
        est.update_rows(np.concatenate([c[a : a + FEED_ROWS] for c in cols], axis=1))
    return axes_refine.refine_axes(
        est,
        j1,
        j2,
        settings.axes_refine_max_std_deg,
        settings.axes_refine_max_change_deg,
        soft_mount=settings.mount == "soft",
    )


def refine_given_two_axes(
    *args: Any, **kwargs: Any
) -> tuple[AxesRefinement, TwoAxisJoint | None, AxesAngle]:
    """:func:`refine_given_two_axes_steps` run to its end (offline; its parameters)."""
    return run_steps(refine_given_two_axes_steps(*args, **kwargs))


def refine_given_two_axes_steps(
    q1: FloatArray,
    q2: FloatArray,
    delta: FloatArray,
    rate: float,
    joint: TwoAxisJoint,
    params: HeadingParams,
    settings: Settings,
    angle: AxesAngle,
    segments: list[tuple[int, int]],
) -> Generator[None, None, tuple[AxesRefinement, TwoAxisJoint | None, AxesAngle]]:
    """The given 2-DoF axes refined on the track at ``delta`` (the angle between them too,
    unless the user gave it), the joint to track again with when they are used (None: keep
    ``joint``) and the angle record (the refined angle, when used); in steps (a generator
    whose value is the result: :func:`magfree.stages.two_axis_refine.refine_two_axes_steps`)."""
    fixed = settings.axes_angle_deg is not None
    refinement, c0, std = yield from refine_two_axes_steps(
        q1, q2, delta, rate, joint.axis1, joint.axis2, joint.c0, params,
        settings.axes_refine_max_std_deg, settings.axes_refine_max_change_deg, fixed, segments,
    )  # fmt: skip
    if not refinement.refined:
        return refinement, None, angle
    theta = math.acos(float(np.clip(c0, -1.0, 1.0)))
    new = TwoAxisJoint(refinement.axis1, refinement.axis2, joint.reference_quat_rel)
    if not fixed:  # the angle refined with the axes: it is the one used
        deg = math.degrees(theta)
        angle = dataclasses.replace(
            angle, angle_deg=deg, estimate_deg=deg, std_deg=std, estimated=True, reason=""
        )
    return refinement, new.with_angle(theta), angle


def choose_axes_angle(
    joint: TwoAxisJoint,
    measured: list[h2.MeasuredSegment],
    params: HeadingParams,
    settings: Settings,
) -> tuple[TwoAxisJoint, AxesAngle]:
    """The joint with the angle between its axes to track with, and how it was chosen
    (``Settings.axes_angle_*``; estimated from ``measured`` when it is non-empty)."""
    if settings.axes_angle_deg is not None:  # the user's angle
        given = given_angle(joint)
        chosen = joint.with_angle(math.radians(settings.axes_angle_deg))
        return chosen, dataclasses.replace(given, angle_deg=float(settings.axes_angle_deg))
    if not (settings.axes_angle_estimate and measured):
        return joint, given_angle(joint)
    angle = estimate_axes_angle(
        joint,
        measured,
        params,
        settings.axes_angle_max_std_deg,
        settings.axes_angle_max_change_deg,
    )
    if not angle.estimated:
        return joint, angle
    return joint.with_angle(math.radians(angle.angle_deg)), angle


def two_axis_joint(
    dof: int, j1: FloatArray | None, j2: FloatArray | None, ref: FloatArray | None
) -> TwoAxisJoint | None:
    """The two-axis joint for ``dof=2`` (None for a hinge); ValueError for what it cannot be."""
    if dof not in (1, 2) or isinstance(dof, bool):
        raise ValueError(f"dof: must be 1 (hinge) or 2 (two-axis joint), got {dof!r}")
    if dof == 1:
        return None
    if j1 is None or j2 is None:
        raise ValueError(
            "axis1/axis2: dof=2 needs both axes (the axes of a two-axis joint are not "
            "estimated from the motion)"
        )
    return TwoAxisJoint(j1, j2, ref)


def estimate_axes(
    arrays: dict[str, FloatArray],
    q1: FloatArray,
    q2: FloatArray,
    rate: float,
    settings: Settings,
) -> HingeAxes:
    """The hinge axes from the recording and its orientations (``axes.py``); ValueError with
    the reason when the motion does not identify them."""
    axes = estimate_hinge_axes(
        arrays["gyr1"],
        arrays["acc1"],
        arrays["gyr2"],
        arrays["acc2"],
        rate,
        quat1=q1,
        quat2=q2,
        settings=settings.axes,
        fusion_settings=settings.fusion,
        warn=False,
    )
    if not (axes.identifiable and np.isfinite(axes.axis1).all() and np.isfinite(axes.axis2).all()):
        # an estimate the motion does not support would give a joint angle nobody can trust
        raise ValueError(
            f"axis1/axis2: hinge axes not identifiable from the motion ({axes.message}): no "
            "joint angle; give the axes if you know them"
        )
    return axes
