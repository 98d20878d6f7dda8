"""The two-axis joint's part of :class:`magfree.HingeTracker` (``dof=2``): one sample, one chunk.

The tracker's state machine is the same for both joint types (fusion, dropouts, sign
continuity, the attributes and :class:`StreamChunk`); what a two-axis joint does differently
after the orientations — its measurement, its heading filter
(:class:`~magfree.stages.heading_two_axis.CausalTwoAxisHeading`) and its outputs (α, β, the
residual γ, the middle frame) — is here, per sample in plain floats and per chunk vectorised,
side by side as the hinge's are in :mod:`magfree.tracking.online_hinge`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..settings import Settings
from ..stages.heading_filter import HeadingParams
from ..stages.heading_two_axis import CausalTwoAxisHeading
from ..stages.two_axis import TwoAxisJoint
from ..stages.two_axis_angle import AxesAngle, given_angle
from .continuity import stretches
from .results import StreamChunk

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]
_NAN2 = (math.nan, math.nan)
_NAN4 = np.full(4, np.nan)
_NAN4_T = (math.nan,) * 4


def joint_and_heading(
    j1: FloatArray,
    j2: FloatArray,
    reference_quat_rel: FloatArray | None,
    settings: Settings,
    params: HeadingParams,
) -> tuple[TwoAxisJoint, AxesAngle, CausalTwoAxisHeading]:
    """The tracker's joint of the given axes (with ``Settings.axes_angle_deg``, if given), the
    angle between its axes as given, and its heading filter (which estimates the angle from
    the data so far unless given or ``Settings.axes_angle_estimate`` is off)."""
    joint = TwoAxisJoint(j1, j2, reference_quat_rel)
    angle = given_angle(joint)
    checks = None  # estimated from the data so far, taken over once (the checks)
    if settings.axes_angle_deg is not None:  # the user's angle between the axes
        joint = joint.with_angle(math.radians(settings.axes_angle_deg))
        angle = replace(angle, angle_deg=float(settings.axes_angle_deg))
    elif settings.axes_angle_estimate:
        checks = (settings.axes_angle_max_std_deg, settings.axes_angle_max_change_deg)
    return joint, angle, CausalTwoAxisHeading(params, joint, checks)


def restart_notes(tr: HingeTracker) -> list[str]:
    """The restarts of the heading on the other branch of δ so far, one line each."""
    h = tr._heading
    return [r.message() for r in h.restarts] if isinstance(h, CausalTwoAxisHeading) else []


def _say_restarts(tr: HingeTracker, h: CausalTwoAxisHeading) -> None:
    """Say the restarts not said yet (live: :attr:`HingeTracker.notes` and a warning)."""
    while h.restart_news:
        tr._note(h.restarts[-h.restart_news].message())
        h.restart_news -= 1


def no_output(tr: HingeTracker) -> None:
    """The 2-DoF outputs of a sample without an estimate."""
    tr._angles, tr._middle = _NAN2, _NAN4_T


def step_one(
    tr: HingeTracker,
    joint: TwoAxisJoint,
    h: CausalTwoAxisHeading,
    q1: FloatArray,
    q2: FloatArray,
    rest: bool,
) -> FloatArray:
    """One sample with both orientations ``(4,)``: measure, filter, eq. (1), angles.

    Sets the tracker's per-sample attributes and returns its ``quat_rel``.
    """
    t1, t2 = q1.tolist(), q2.tolist()
    wr, wi, d = joint.measurement_1(t1, t2)
    tr.observability = math.hypot(wr, wi)
    h.update(wr, wi, d + joint.c0, rest)
    if h.restart_news:
        _say_restarts(tr, h)
    joint = h.joint  # the angle between the axes may have been taken over at this sample
    tr._set_heading(h.x, h.P)
    if not h.started:  # the global search has not decided yet: no estimate
        tr.heading_offset = math.nan
        tr.quat_rel = _NAN4
        tr.joint_angle = tr.residual = math.nan
        no_output(tr)
        return tr.quat_rel
    q = tr._sign.one(joint.relative_orientation_1(t1, t2, h.x))  # eq. (1)
    alpha, beta, tr.residual = joint.angles_and_residual_1(q)
    tr.joint_angle = alpha
    tr._angles = (alpha, beta)
    s = math.sin(0.5 * alpha)
    j1x, j1y, j1z = joint._j1
    tr._middle = (math.cos(0.5 * alpha), s * j1x, s * j1y, s * j1z)
    tr.quat_rel = np.array(q)
    return tr.quat_rel


def process(
    tr: HingeTracker,
    joint: TwoAxisJoint,
    h: CausalTwoAxisHeading,
    q1: FloatArray,
    q2: FloatArray,
    rest: NDArray[np.bool_],
    resets: NDArray[np.bool_],
) -> StreamChunk:
    """A chunk of orientations ``(n, 4)`` (NaN at dropouts): w, d, δ, eq. (1), α and β.

    The twin of :func:`step_one`; ``resets`` ``(n,)``: where either sensor's filter started
    anew (the heading too, :func:`~magfree.tracking.continuity.stretches`).
    """
    C1, C2 = joint.axis_pairs(q1, q2)  # the measurement and eq. (1) from the same pairs
    w, d = joint.measurements_of_pairs(C1, C2)
    p = d + joint.c0
    xs, Ps, counts = [], [], []
    first = h.samples
    for a, b, restart in stretches(resets):
        if restart:
            h.reset()
        x, P, k = h.update_batch_steps(w[a:b], p[a:b], rest[a:b])
        xs.append(x)
        Ps.append(P)
        counts.append(k)
    x, P, k = np.concatenate(xs), np.concatenate(Ps), np.concatenate(counts)
    if h.restart_news:
        _say_restarts(tr, h)
    # δ is constant between window ends: what depends on it alone is computed once per step;
    # before the start it is NaN, and so is eq. (1)
    e = np.repeat(np.exp(0.5j * x), k)
    q_rel, angles, res, middle = joint.outputs_of_pairs(C1, C2, e)
    cut = None if h.switch_sample is None else h.switch_sample - first - 1
    if cut is not None and 0 <= cut < len(e):  # the angle taken over in this chunk, at cut:
        # eq. (1) is the same (the axes stay), the angles and the residual are the new joint's
        angles[cut:], res[cut:] = h.joint.angles_and_residual(q_rel[cut:])
        middle[cut:] = h.joint.quat_middle(angles[cut:, 0])
    q_rel = tr._sign.chunk(q_rel)
    return StreamChunk.from_steps(
        x,
        P,
        k,
        tr._heading_params,
        quat_rel=q_rel,
        joint_angle=angles[:, 0],
        residual=res,
        quat1=q1,
        quat2=q2,
        observability=np.abs(w),
        rest=rest,
        joint_angles=angles,
        quat_middle=middle,
    )
