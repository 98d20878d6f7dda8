"""The chunk record of :meth:`magfree.HingeTracker.update_batch` (:class:`StreamChunk`).

``update_batch`` tracks a chunk in pieces that each use the same axes (the online schedule
ends a piece where ``update()`` would start or take over an estimate). Here: those pieces
joined into one chunk (:func:`joined`), the chunk's last sample held in the tracker's scalar
attributes (:func:`hold_last`), a piece before the axes are known (:func:`no_output`), and a
chunk of a few samples run as that many ``update()`` calls (:func:`by_samples`: the vectorised
flow's set-up costs more than the loop).
"""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..stages.heading import INITIAL_VARIANCE
from .results import StreamChunk

if TYPE_CHECKING:
    from .online import HingeTracker

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def joined(pieces: list[StreamChunk]) -> StreamChunk:
    """The pieces of one chunk ``(≥ 1,)``, in order, as one :class:`StreamChunk`."""
    if len(pieces) == 1:
        return pieces[0]
    return StreamChunk(
        **{
            f.name: np.concatenate([getattr(p, f.name) for p in pieces])
            for f in fields(StreamChunk)
            if isinstance(getattr(pieces[0], f.name), np.ndarray)
        },
        mount=pieces[0].mount,
    )


def hold_last(tr: HingeTracker, chunk: StreamChunk) -> None:
    """The chunk's last sample (if any) in ``tr``'s scalar attributes (``joint_angle``, ...)."""
    if not len(chunk.quat_rel):
        return
    tr.quat_rel = chunk.quat_rel[-1]
    tr.quat1, tr.quat2 = chunk.quat1[-1], chunk.quat2[-1]
    tr.joint_angle = float(chunk.joint_angle[-1])
    tr.residual = float(chunk.residual[-1])
    tr.heading_offset = float(chunk.heading_offset[-1])
    tr.heading_variance = float(chunk.heading_variance[-1])
    tr.rating = float(chunk.rating[-1])
    if chunk.joint_angles is not None and chunk.quat_middle is not None:
        tr._angles = chunk.joint_angles[-1]
        tr._middle = chunk.quat_middle[-1]
    if chunk.quat_rel_joint is not None:
        tr.quat_rel_joint = chunk.quat_rel_joint[-1]


def no_output(q1: FloatArray, q2: FloatArray, rest: BoolArray) -> StreamChunk:
    """A piece of ``n`` samples tracked before the axes are known: only the orientations
    ``q1``, ``q2`` ``(n, 4)`` and ``rest`` ``(n,)``; the rest NaN (δ's variance the prior)."""
    n = len(q1)
    nan = np.full(n, np.nan)
    return StreamChunk(
        quat_rel=np.full((n, 4), np.nan),
        joint_angle=nan,
        heading_offset=nan,
        rating=nan,
        residual=nan,
        heading_variance=np.full(n, INITIAL_VARIANCE),
        quat1=q1,
        quat2=q2,
        observability=nan,
        rest=rest,
    )


def by_samples(
    tr: HingeTracker, g1: FloatArray, a1: FloatArray, g2: FloatArray, a2: FloatArray
) -> FloatArray:
    """``update_batch`` of a few checked samples ``(n, 3)`` as ``n`` ``update()`` calls: the
    chunk in ``tr.last_chunk``; returns its ``q_S1_S2`` ``(n, 4)``."""
    names = [
        f.name
        for f in fields(StreamChunk)
        if f.name != "mount" and getattr(tr, f.name, 0) is not None
    ]
    rows = []
    for k in range(len(g1)):
        tr._update_checked(g1[k], a1[k], g2[k], a2[k])
        rows.append([getattr(tr, name) for name in names])
    columns = zip(*rows, strict=True)
    chunk = StreamChunk(
        **{k: np.array(c) for k, c in zip(names, columns, strict=True)},
        mount=tr.settings.mount,
    )
    tr.last_chunk = chunk
    return chunk.quat_rel
