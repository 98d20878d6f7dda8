"""Hinge-axis estimation: the joint axis in both sensor frames, from the motion.

The tracker needs the hinge axis ``j1`` in S1 and ``j2`` in S2 (``docs/conventions.md``). Here they
are estimated from the recording itself, with the same 6D orientations the tracker uses.

Method
------
For a hinge, ``q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2`` (eq. 1 of Lehmann et al. 2020)
maps ``j2`` onto ``j1``. In E1 this reads ``a(t) = R_z(δ) b(t)`` with ``a = R_E1_S1 j1`` and
``b = R_E2_S2 j2`` — the same constraint whose residual eq. (2)-(3) of the paper minimise over δ
for known axes. Here the axes are unknown too: the recording is cut into chunks of a few seconds,
in each of which the slowly drifting heading offset is taken as a constant ``δ_c``, and

    F(j1, j2, δ) = Σ_c Σ_{t ∈ c} |a(t) − R_z(δ_c) b(t)|²                                    (A1)

is minimised over the two unit axes and all ``δ_c``. For given axes the best ``δ_c`` is closed
form (``constraint.py``): with ``z = a_h · conj(b_h)`` (horizontal parts as complex numbers),
``δ_c = arg Σ_{t∈c} z`` and the chunk's cost is ``Σ (2 − 2 a_z b_z) − 2 |Σ z|``. Gauss-Newton
steps in the four tangent-plane coordinates of the two axes then use the exact Jacobian with the
``δ_c`` eliminated by a Schur complement (variable projection), so each step solves a 4×4 system.

The vertical part of (A1), ``a_z = b_z`` or ``g1·j1 = g2·j2`` with ``g_k`` the vertical in S_k,
is the accelerometer-based constraint used by Olsson et al. (2020) and Nowka, Kok and Seel (2019)
in 6D-orientation form; the horizontal part adds what the heading offset, constant over a chunk,
ties together. Unlike the gyroscope-only constraint ``|ω1 × j1| = |ω2 × j2|`` of Seel et al.
(2012, 2014), (A1) is sensitive to the relative sign of ``j1`` and ``j2`` whenever the axis
leaves the horizontal, and it is insensitive to high-frequency wobble of soft mountings.

Starting points come from two closed forms: Seel's constraint lifted to a linear least-squares
problem in the matrices ``J_k = j_k j_kᵀ`` (``ω1ᵀ J1 ω1 − ω2ᵀ J2 ω2 = |ω1|² − |ω2|²``, with
``tr J_k = 1``; leading eigenvectors), and the null vectors of the inclination constraint.

Sign and identifiability
------------------------
(A1) is invariant to flipping both axes (the same hinge); flipping one of them is a different
hinge, told apart by the vertical components while the axis is inclined. When the axis stays
horizontal, the flipped pair fits the orientations exactly as well (the mirrored pose, segment 2
turned by π about the vertical). :mod:`magfree.stages.axes_sign` then weighs what the
constraint cannot
fake: the gyroscopes (for a hinge, ``ω1·(v1 × j1) = ω2·(v2 × j2)`` with ``v_k`` the vertical in
S_k, heading-free) and the accelerometers, through the joint-centre constraint of Seel et al.
(2012): with ``r_k`` the position of sensor k relative to the joint centre (in S_k), both sensors
must see the same specific force of the joint centre,

    R_E1_S1 (acc1 − K1 r1) = R_z(δ_c) R_E2_S2 (acc2 − K2 r2),   K r = ω̇ × r + ω × (ω × r),   (A2)

(gravity, vertical, is the same in E1 and E2), linear in ``(r1, r2)``. When the sources
disagree, or none decides, the pairing is undecided.

The axes are not identifiable (:mod:`magfree.stages.axes_verdict`) when the motion does not excite
them: at rest, with a frozen joint, with segment 1 fixed or only turning about the vertical (the
azimuth of ``j1`` about the vertical trades against δ), with the hinge axis vertical throughout
(the vertical of each sensor then satisfies the constraint whatever the joint does, and δ is
unobservable anyway), or with the sign pairing undecided. These show as a near-singular
information matrix, a large standard deviation of the axes, or a small heading observability
``mean(|a_h| |b_h|)``; the result then has ``identifiable=False``, a low certainty and a
message, and :func:`estimate_hinge_axes` warns. A constraint residual far above that of any
hinge says the two sensors are not the two sides of one hinge (out-of-sync files, a joint with
more freedom, sensors not on the two segments): ``hinge_pair=False``, certainty 0.

The chunks assume a heading offset that drifts little within a few seconds (true of 6D filters
with gyroscope bias estimation).

Use with the tracker
--------------------
Pass the tracker's own 6D orientations (``quat1``, ``quat2``) to avoid fusing twice; for the
streaming tracker, :meth:`HingeAxisEstimator.update` takes one sample with its orientations
(buffered, cheap enough for every sample), and :attr:`HingeAxisEstimator.converged` tells when
the axes can be trusted.

Bounded memory
--------------
:class:`HingeAxisEstimator` decimates the samples to about ``AxisSettings.decimated_rate``, packs
them into chunks and keeps at most ``AxisSettings.max_chunks`` of them, preferring the chunks with
the most tilt variation; :func:`estimate_hinge_axes` is that estimator fed with the whole
recording at once, so the two agree exactly on the same data.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..inputs import validate
from . import fusion
from .axes_estimator import HingeAxisEstimator
from .axes_problem import _Problem as _Problem  # the cost (A1), for tests
from .axes_result import HingeAxes, HingeAxisWarning, given_axes
from .axes_solve import _lifted_gyro as _lifted_gyro  # a starting point, for tests
from .axis_settings import AxisSettings
from .fusion import FusionSettings

FloatArray = NDArray[np.float64]

__all__ = [
    "AxisSettings",
    "HingeAxes",
    "HingeAxisEstimator",
    "HingeAxisWarning",
    "estimate_hinge_axes",
    "given_axes",
]


def estimate_hinge_axes(
    gyr1: ArrayLike,
    acc1: ArrayLike,
    gyr2: ArrayLike,
    acc2: ArrayLike,
    rate: float,
    *,
    quat1: ArrayLike | None = None,
    quat2: ArrayLike | None = None,
    causal: bool = False,
    settings: AxisSettings | None = None,
    fusion_settings: FusionSettings | None = None,
    warn: bool = True,
) -> HingeAxes:
    """Estimate the hinge axis in both sensor frames from a recording.

    Parameters
    ----------
    gyr1, acc1 : (N, 3) arrays
        Gyroscope (rad/s) and accelerometer (m/s²) of sensor 1, in S1.
    gyr2, acc2 : (N, 3) arrays
        The same for sensor 2, in S2, sampled at the same instants.
    rate : float
        Sampling rate, Hz.
    quat1, quat2 : (N, 4) arrays, optional
        6D orientations ``q_E1_S1``, ``q_E2_S2`` (e.g. ``TrackResult.quat1/quat2``); computed
        here by VQF when omitted.
    causal : bool
        When the orientations are computed here: online VQF (then the result equals that of a
        :class:`HingeAxisEstimator` fed the same samples) instead of offline VQF.
    settings : AxisSettings, optional
        Estimation parameters.
    fusion_settings : FusionSettings, optional
        VQF parameters for the orientations computed here.
    warn : bool
        Issue a :class:`HingeAxisWarning` when the axes are not identifiable.

    Returns
    -------
    HingeAxes
        ``axis1`` in S1, ``axis2`` in S2 with consistent signs, certainty and diagnostics.

    Raises
    ------
    ValueError
        For malformed input (naming the argument).
    """
    rate = validate.rate(rate)
    arrays = {
        name: validate.rows(value, 3, name, unit)
        for name, value, unit in (
            ("gyr1", gyr1, "rad/s"),
            ("acc1", acc1, "m/s²"),
            ("gyr2", gyr2, "rad/s"),
            ("acc2", acc2, "m/s²"),
        )
    }
    validate.same_length(arrays)
    if len(arrays["gyr1"]) == 0:
        raise ValueError("gyr1: has no samples")
    est = HingeAxisEstimator(rate, settings, fusion_settings)
    if quat1 is None and quat2 is None and not causal:
        fs = fusion_settings or FusionSettings()
        quat1, quat2 = (
            fusion.fuse_finite(arrays[g], arrays[a], rate, fs)
            for g, a in (("gyr1", "acc1"), ("gyr2", "acc2"))
        )
    est.update_batch(*arrays.values(), quat1=quat1, quat2=quat2)
    result = est.estimate()
    if np.all(np.isfinite(result.axis1)):  # files out of sync: not a hinge pair at zero lag
        result = est.refuse_out_of_sync(result)
    if warn and not result.identifiable:
        warnings.warn(f"hinge axes not identifiable: {result.message}", HingeAxisWarning, 2)
    return result
