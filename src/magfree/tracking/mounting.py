"""The declared mounting (``Settings.mount``) in :class:`magfree.HingeTracker`.

With ``mount="soft"`` the tracker projects each sample's ``q_S1_S2`` onto the joint model with
the axes in use at that sample — per sample in plain floats, per chunk vectorised, side by side
— so that :attr:`magfree.StreamChunk.quat_rel_segments` (and the tracker's own
:attr:`~magfree.HingeTracker.quat_rel_segments`) are the segments' relative orientation under
that mounting. With ``mount="rigid"`` nothing is computed: the segments' is ``quat_rel``.

The projection of a hinge is the hinge rotation by its joint angle α, the residual rotation
dropped (:func:`magfree.stages.joint.project_onto_hinge`); of a two-axis joint the model
``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)`` of its angles, γ dropped
(:meth:`magfree.stages.two_axis.TwoAxisJoint.model_quat`). Neither changes the joint angles.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .. import quat
from ..stages import joint
from .results import StreamChunk

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]
_NAN4 = np.full(4, np.nan)


def project_one(tr: HingeTracker) -> FloatArray:
    """The latest sample's ``quat_rel`` ``(4,)`` projected onto the tracker's joint model.

    NaN while there is no estimate.
    """
    q = tr.quat_rel
    w, x, y, z = q.tolist()
    if not math.isfinite(w):
        return _NAN4
    if tr.dof == 2:
        two = tr._two
        assert two is not None and tr._angles is not None
        alpha, beta = tr._angles
        s1, s2 = math.sin(0.5 * alpha), math.sin(0.5 * beta)
        a1x, a1y, a1z = two.axis1.tolist()
        a2x, a2y, a2z = two.axis2.tolist()
        p = (math.cos(0.5 * alpha), s1 * a1x, s1 * a1y, s1 * a1z)
        if two.reference_quat_rel is not None:
            p = quat.multiply_1(*p, *two.reference_quat_rel.tolist())
        out = quat.multiply_1(*p, math.cos(0.5 * beta), s2 * a2x, s2 * a2y, s2 * a2z)
        return np.array(out)
    return np.array(joint.project_onto_hinge_1((w, x, y, z), tr._hinge._M))


def project_chunk(tr: HingeTracker, chunk: StreamChunk) -> StreamChunk:
    """``chunk`` with the declared mounting: for ``mount="soft"`` its ``quat_rel`` ``(n, 4)``
    projected onto the joint model in use (one set of axes for the whole chunk, as
    ``HingeTracker._track_piece`` makes them); unchanged for ``"rigid"``."""
    if tr.settings.mount == "rigid":
        return chunk
    if not tr.axes_converged:  # no axes yet: no estimate to project
        projected = np.full_like(chunk.quat_rel, np.nan)
    elif tr.dof == 2:
        assert tr._two is not None and chunk.joint_angles is not None
        projected = tr._two.model_quat(chunk.joint_angles)
        projected[~np.isfinite(chunk.quat_rel[:, 0])] = np.nan
    else:
        hinge = tr._hinge
        projected = joint.project_onto_hinge(
            chunk.quat_rel, hinge.axis1, hinge.axis2, hinge.hinge_map
        )
    return replace(chunk, mount="soft", quat_rel_joint=projected)
