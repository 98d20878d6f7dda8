"""A simulated recording: the sensor signals and the truth (:class:`Recording`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .config import PHASE_NAMES, SimConfig

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Recording:
    """A simulated recording with ground truth; N samples at ``t = k/rate``.

    Attributes
    ----------
    t : (N,) float
        Sample times, s, starting at 0.
    rate : float
        Sampling rate, Hz.
    gyr1, gyr2 : (N, 3) float
        Gyroscope of sensor 1 in S1 and sensor 2 in S2, rad/s (true rate + bias + noise).
    acc1, acc2 : (N, 3) float
        Accelerometer in S1 / S2, m/s² (specific force: +g along the up axis at rest).
    mag1, mag2 : (N, 3) float or None
        Magnetometer in S1 / S2, a.u. (undisturbed earth field has norm 1); None without
        ``config.magnetometer``.
    quat1, quat2 : (N, 4) float
        True segment orientations ``q_E_S1``, ``q_E_S2`` in the common lab frame E (z up). Without
        wobble these are the sensor orientations too.
    quat_rel : (N, 4) float
        True ``q_S1_S2 = inverse(quat1) ⊗ quat2 = R(axis1, joint_angle) ⊗ quat_rel_zero``: segment
        2 relative to segment 1, a perfect hinge even with wobble (unlike the sensors' relative
        orientation ``inverse(sensor_quat1) ⊗ sensor_quat2``).
    joint_angle : (N,) float
        True joint angle, rad: rotation about ``axis1`` (right hand) from the zero pose.
    axis1 : (3,) float
        Unit hinge axis in S1.
    axis2 : (3,) float
        Unit hinge axis in S2; ``quat_rel`` maps it onto ``axis1``.
    quat_rel_zero : (4,) float
        ``q_S1_S2`` at joint angle 0.
    phases : list of (str, float, float)
        ``(name, t_start, t_end)`` of the phases simulated, s; each phase after the first begins
        with ``transition`` s of smooth blending (see :meth:`phase_mask`).
    transition : float
        Blend duration at the start of each phase after the first, s (``config.transition``).
    sensor_quat1, sensor_quat2 : (N, 4) float
        True orientations ``q_E_S1'``, ``q_E_S2'`` of the sensors themselves, the ones their
        signals come from: equal to ``quat1``/``quat2`` without wobble, ``quat_k ⊗ wobble_k``
        with it.
    pos1, pos2 : (N, 3) float
        True sensor positions in E, m.
    gyr_bias1, gyr_bias2 : (N, 3) float
        True gyroscope bias in S1 / S2, rad/s (included in ``gyr1``/``gyr2``).
    config : SimConfig
        The settings used.
    seed : int
        The seed used.
    joint_angles : (N, 2) float or None
        ``config.dof == 2``: the true angles (α about ``axis1``, β about ``axis2``), rad, with
        ``quat_rel = R(axis1, α) ⊗ quat_rel_zero ⊗ R(axis2, β)``; ``joint_angle`` is α.
    quat_middle : (N, 4) float or None
        ``config.dof == 2``: ``q_S1_mid = R(axis1, α)``, the true orientation of the middle
        frame (the sensorless middle segment of a hinge–hinge chain) relative to S1.
    """

    t: FloatArray
    rate: float
    gyr1: FloatArray
    acc1: FloatArray
    gyr2: FloatArray
    acc2: FloatArray
    mag1: FloatArray | None
    mag2: FloatArray | None
    quat1: FloatArray
    quat2: FloatArray
    quat_rel: FloatArray
    joint_angle: FloatArray
    axis1: FloatArray
    axis2: FloatArray
    quat_rel_zero: FloatArray
    phases: list[tuple[str, float, float]]
    transition: float
    sensor_quat1: FloatArray
    sensor_quat2: FloatArray
    pos1: FloatArray
    pos2: FloatArray
    gyr_bias1: FloatArray
    gyr_bias2: FloatArray
    config: SimConfig = field(repr=False)
    seed: int = 0
    joint_angles: FloatArray | None = None
    quat_middle: FloatArray | None = None

    def phase_mask(self, name: str, settled: bool = True) -> NDArray[np.bool_]:
        """Boolean ``(N,)`` mask of the samples in the phases called ``name``.

        With ``settled`` (default) the blend at the start of each phase (``transition`` s, except
        for the first phase) is left out, so the mask holds only samples in the pure phase state.
        The mask is of sample instants: the gyroscope of its first sample in a phase still
        covers the interval before it (module docstring).
        """
        if name not in PHASE_NAMES:
            raise ValueError(f"unknown phase {name!r}; known: {PHASE_NAMES}")
        mask = np.zeros(len(self.t), dtype=bool)
        for i, (phase_name, start, end) in enumerate(self.phases):
            if phase_name != name:
                continue
            begin = start + self.transition if settled and i > 0 else start
            mask |= (self.t >= begin) & (self.t < end)
        return mask
