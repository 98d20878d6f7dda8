"""The hinge's part of :class:`magfree.HingeTracker` (``dof=1``): one sample, one chunk.

The tracker's state machine is the same for both joint types (fusion, dropouts, sign
continuity, the attributes and :class:`StreamChunk`); what a hinge does after the
orientations — its measurement z, its heading filter
(:class:`~magfree.stages.heading.CausalHeading`) and its outputs (eq. 1, the joint angle from
the zero pose, the residual) — is here, per sample in plain floats and per chunk vectorised,
side by side; the two-axis joint's twin is :mod:`magfree.tracking.online_two_axis`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..stages.heading import CausalHeading
from ..stages.hinge import Hinge
from .continuity import stretches
from .results import StreamChunk

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]
_NAN4 = np.full(4, np.nan)


def step_one(
    tr: HingeTracker,
    hinge: Hinge,
    h: CausalHeading,
    q1: FloatArray,
    q2: FloatArray,
    rest: bool,
) -> FloatArray:
    """One sample with both orientations ``(4,)``: measure z, filter, eq. (1), joint angle.

    Sets the tracker's per-sample attributes and returns its ``quat_rel``.
    """
    t1, t2 = q1.tolist(), q2.tolist()
    zr, zi = hinge.measurement_1(t1, t2)  # the heading measurement z = a_h · conj(b_h)
    tr.observability = math.hypot(zr, zi)
    h.update(zr, zi, q1, q2, rest)
    delta = tr._set_heading(h.x, h.P)
    if h.ref is None:  # no heading window has ended yet: no estimate
        tr.heading_offset = math.nan
        tr.quat_rel = _NAN4
        tr.joint_angle = tr.residual = math.nan
        return tr.quat_rel
    q = hinge.relative_orientation_1(t1, t2, delta)  # eq. (1)
    q = tr._sign.one(q)
    alpha, tr.residual = hinge.angle_and_residual_1(q)
    if tr._alpha_ref:
        alpha -= tr._alpha_ref
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
    tr.joint_angle = alpha
    tr.quat_rel = np.array(q)
    return tr.quat_rel


def process(
    tr: HingeTracker,
    hinge: Hinge,
    h: CausalHeading,
    q1: FloatArray,
    q2: FloatArray,
    rest: NDArray[np.bool_],
    resets: NDArray[np.bool_],
) -> StreamChunk:
    """A chunk of orientations ``(n, 4)`` (NaN at dropouts): z, δ, eq. (1), the joint angle.

    The twin of :func:`step_one`; ``resets`` ``(n,)``: where either sensor's filter started
    anew (the heading too, :func:`~magfree.tracking.continuity.stretches`).
    """
    C1, C2 = hinge.axis_pairs(q1, q2)  # eq. (1) and z from the same pairs
    z = hinge.measurements_of_pairs(C1, C2)
    xs, Ps, counts, obs = [], [], [], []
    for a, b, restart in stretches(resets):
        if restart:
            h.reset()
        x_part, P_part, c_part = h.update_batch_steps(q1[a:b], q2[a:b], rest[a:b], z[a:b])
        xs.append(x_part)
        Ps.append(P_part)
        counts.append(c_part)
        obs.append(h.last_observability)
    # δ is constant between window ends: what depends on it is computed once per step
    x, P, k = np.concatenate(xs), np.concatenate(Ps), np.concatenate(counts)
    half = 0.5 * x  # from the unwrapped δ: R_z(δ) keeps its sign where δ wraps
    q_rel, alpha, res = hinge.outputs(C1, C2, np.repeat(np.exp(1j * half), k))
    if tr._alpha_ref:
        alpha = np.arctan2(np.sin(alpha - tr._alpha_ref), np.cos(alpha - tr._alpha_ref))
    q_rel = tr._sign.chunk(q_rel)
    return StreamChunk.from_steps(
        x,
        P,
        k,
        tr._heading_params,
        quat_rel=q_rel,
        joint_angle=alpha,
        residual=res,
        quat1=q1,
        quat2=q2,
        observability=np.concatenate(obs),
        rest=rest,
    )
