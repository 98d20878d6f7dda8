"""Settings of the simulator: :class:`SimConfig`, the phase names, the robot-like motion."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from magfree import quat

from .motion import _unit

PHASE_NAMES = ("motion", "rest", "vertical", "nojoint")
"""Phase names understood by :func:`simulate_hinge`."""

DEFAULT_DURATION = 60.0
"""Duration (s) of a recording when neither ``duration`` nor ``phases`` is given."""

ROBOT_MOTION: dict[str, object] = {
    "tilt_amplitude": 0.8,
    "axis_tilt_amplitude": 0.03,
    "tilt_band": (0.02, 0.1),
    "heading_amplitude": 1.5,
    "heading_band": (0.02, 0.08),
    "joint_amplitude": 0.7,
    "joint_band": (0.03, 0.12),
    "translation_amplitude": 0.1,
    "translation_band": (0.03, 0.1),
}
"""Overrides of :class:`SimConfig` for slow, robot-like motion (e.g. with ``rate=125`` and
``duration=37``): segment 1 tilts a lot about the hinge axis, but the axis stays within 2° of
horizontal (``axis_tilt_amplitude``), the base turns slowly and the joint centre barely
accelerates, so little excites other directions. There the hinge constraint alone cannot tell
the sign pairing of the axes (``magfree.stages.axes_sign``)."""

PENDULUM_MOTION: dict[str, object] = {
    "pivot_distance": 0.35,
    "heading_amplitude": 0.0,
    "tilt_amplitude": 1.2,
    "signal_components": 3,
    "axis_tilt_amplitude": 0.0,
    "tilt_band": (0.5, 0.9),
    "joint_offset": 0.0,
    "joint_amplitude": 0.7,
    "joint_band": (0.4, 1.5),
    "translation_amplitude": 0.0,
}
"""Overrides of :class:`SimConfig` for a RepoIMU-like pendulum (e.g. with ``rate=100`` and
``duration=60``): segment 1 hangs from a fixed horizontal pivot 0.35 m above the joint, parallel
to the hinge, and swings about it at 0.5–0.9 Hz by up to about ±48° (three sinusoids); segment 2
swings about the hinge at 0.4–1.5 Hz by up to ±40°. The stand does not turn (no heading change),
the hinge axis stays exactly horizontal, and the only accelerations besides gravity are those of
the swing (measured over 10 seeds: up to 1.3–2.7 m/s² at sensor 1, 10–16 m/s² at sensor 2): a
planar double pendulum, as RepoIMU's (Szczęsna et al. 2016). δ is observable throughout (the
hinge axis is horizontal); the axes are given, as the pendulum's are known."""


@dataclass(frozen=True)
class SimConfig:
    """Settings of :func:`simulate_hinge`. Units SI and rad; vectors in the frame they name.

    "Peak" amplitudes are hard bounds: each random signal is a sum of ``signal_components``
    sinusoids whose absolute weights add up to the amplitude, so it never exceeds it and comes
    close to it over long recordings.

    Attributes
    ----------
    axis1 : tuple of 3 float
        Hinge axis in S1 (normalised internally). Default ``(0.36, 0.80, 0.48)``: not along a sensor
        axis, since sensors are mounted arbitrarily on the segments.
    axis2 : tuple of 3 float
        Hinge axis in S2 (normalised internally). Default ``(-0.48, 0.60, -0.64)``.
    lever1 : tuple of 3 float
        Position of sensor 1 relative to the joint centre, in S1, m. Default
        ``(0.12, -0.15, 0.10)`` (0.22 m, nearly perpendicular to ``axis1``).
    lever2 : tuple of 3 float
        Position of sensor 2 relative to the joint centre, in S2, m. Default ``(0.10, 0.16, 0.05)``.
    quat_rel_zero : tuple of 4 float or None
        ``q_S1_S2`` at joint angle 0 (w, x, y, z); must map ``axis2`` onto ``axis1``. Default
        None: the *straight* pose, in which the parts of the two lever arms perpendicular to the
        hinge point in opposite directions (segment 2 continues segment 1); if a lever arm is
        (nearly) along the axis, the smallest rotation taking ``axis2`` onto ``axis1``.
    joint_offset : float
        Mean joint angle, rad. Default 0.8 (46°).
    joint_amplitude : float
        Peak deviation of the joint angle from ``joint_offset``, rad. Default 1.0 (57°), so the
        joint moves within about -11°…103°.
    joint_band : tuple of 2 float
        Frequency band of the joint motion, Hz. Default ``(0.1, 1.0)``: peak rate 6.3 rad/s.
    heading_amplitude : float
        Peak heading change of segment 1 (rotation about the vertical), rad. Default π.
    heading_band : tuple of 2 float
        Frequency band of the heading, Hz. Default ``(0.01, 0.1)``: slow turning.
    tilt_amplitude : float
        Peak tilt of segment 1 about horizontal axes, rad (roll and pitch each peak at
        ``tilt_amplitude/√2``), which tilts the hinge axis by up to about this much from its mean
        direction. Default 0.5 (29°).
    tilt_band : tuple of 2 float
        Frequency band of the tilts, Hz. Default ``(0.05, 0.5)``.
    axis_tilt_amplitude : float or None
        Peak of the pitch alone (the tilt about the horizontal axis perpendicular to the hinge
        axis, which inclines the hinge axis), rad, in place of ``tilt_amplitude/√2``; the roll
        (about the hinge axis, which leaves it horizontal) keeps ``tilt_amplitude/√2``. Default
        None. A small value with a large ``tilt_amplitude`` gives robot-like motion: segment 1
        tilts a lot, but the hinge axis stays within a few degrees of horizontal.
    axis_elevation : float
        Mean elevation of the hinge axis above the horizontal in E outside "vertical" phases, rad.
        Default 0.0: a limb moving in space (knee, elbow) whose hinge axis is horizontal on average.
    translation_amplitude : float
        Peak displacement of the joint centre along each axis of E, m. Default 0.2.
    pivot_distance : float or None
        Segment 1 hangs from a fixed pivot this far (m) from the joint centre, along the part
        of ``lever1`` perpendicular to the hinge (above the joint), as a pendulum's upper arm:
        the joint centre moves on segment 1's rotation about the pivot instead of the random
        translation (which is added on top, scaled by ``translation_amplitude``). Default None:
        the joint centre moves by the translation alone. See :data:`PENDULUM_MOTION`.
    translation_band : tuple of 2 float
        Frequency band of the translation, Hz. Default ``(0.1, 0.8)``: accelerations up to about
        5 m/s² per axis from translation, plus those of the segment rotations at the lever arms.
    vertical_tilt : float
        Peak deviation of the hinge axis from vertical in "vertical" phases, rad. Default 0.035
        (2°).
    phases : tuple of (str, float) or None
        Sequence of ``(name, duration_s)`` with names from :data:`PHASE_NAMES`. Default None: one
        "motion" phase for the whole recording.
    transition : float
        Duration of the smooth blend at the start of each phase after the first, s; those phases
        must last at least this long (or 0 s, which drops them). Default 2.0.
    gyr_noise_density : float
        Gyroscope white noise density, rad/s/√Hz; the per-sample standard deviation is
        ``gyr_noise_density·√rate``. Default 2e-4 (0.011 °/s/√Hz, a good MEMS gyroscope).
    gyr_bias_std : float
        Standard deviation of the constant gyroscope bias, drawn per sensor and axis, rad/s.
        Default 5e-3 (0.29 °/s).
    gyr_bias_walk : float
        Bias random walk, rad/s/√s: the standard deviation of the bias change after 1 s. Default
        5e-5 (about 1.2e-3 rad/s after 10 min).
    acc_noise_density : float
        Accelerometer white noise density, m/s²/√Hz (per-sample std ``acc_noise_density·√rate``).
        Default 2e-3 (about 200 µg/√Hz).
    gravity : float
        Magnitude of gravity, m/s². Default 9.81.
    magnetometer : bool
        Simulate magnetometers (``mag1``, ``mag2``); otherwise they are None. Default False.
    mag_dip : float
        Dip (inclination) of the earth field below the horizontal, rad; the field in E is
        ``(cos dip, 0, -sin dip)`` a.u. (norm 1, x = magnetic north). Default 1.17 (67°, Europe).
    mag_dipoles : int
        Number of dipole-like disturbance sources at fixed random places in the room. Default 3.
    mag_dipole_strength : float
        Dipole moment of each source, a.u.·m³: its field at distance d is ``strength/d³`` to
        ``2·strength/d³``. Default 0.1.
    mag_dipole_distance : tuple of 2 float
        Range of the sources' distance from the mean joint-centre position, m. Default
        ``(1.0, 2.0)``; the sensors stay within about 0.5 m of that point.
    mag_drift_amplitude : float
        Peak of a slow, spatially uniform field change in time (per axis), a.u. Default 0.05.
    mag_drift_band : tuple of 2 float
        Frequency band of that drift, Hz. Default ``(0.002, 0.02)``.
    mag_noise_density : float
        Magnetometer white noise density, a.u./√Hz (per-sample std ``mag_noise_density·√rate``).
        Default 5e-4.
    wobble_rms : float
        Soft-tissue-like wobble: RMS rotation angle of each sensor relative to its segment, rad.
        Default 0.0 (rigid mounting). When non-zero, the truth orientations of the recording are
        those of the segments and the IMU signals come from the wobbling sensors.
    wobble_band : tuple of 2 float
        Frequency band of the wobble, Hz. Default ``(0.5, 4.0)``.
    signal_components : int
        Number of sinusoids in each random signal (per axis). Default 5.
    dof : int
        Degrees of freedom of the joint: 1 (default) a hinge; 2 a two-axis joint
        ``q_S1_S2 = R(axis1, α) ⊗ q_zero ⊗ R(axis2, β)`` (``axis2`` fixed in S2), a universal
        joint with the default zero pose (``docs/conventions.md``). With 2, ``quat_rel_zero``
        must keep ``axis1`` and ``q_zero axis2`` at least 10° from parallel; its default puts
        them at 90° with the lever arms' parts perpendicular to ``axis1`` opposite.
    joint2_offset, joint2_amplitude : float
        Mean and peak deviation of the second angle β, rad (``dof=2``). Default 0.0 and 0.8.
    joint2_band : tuple of 2 float
        Frequency band of β, Hz. Default ``(0.1, 1.0)``.
    middle_length : tuple of 3 float
        ``dof=2``: from the first axis's joint centre to the second's, m, in the middle frame
        (S1 turned by α about ``axis1``). Default ``(0, 0, 0)``: one joint centre (a universal
        joint); otherwise two hinges in series whose middle segment carries no sensor.
    """

    axis1: tuple[float, float, float] = (0.36, 0.80, 0.48)
    axis2: tuple[float, float, float] = (-0.48, 0.60, -0.64)
    lever1: tuple[float, float, float] = (0.12, -0.15, 0.10)
    lever2: tuple[float, float, float] = (0.10, 0.16, 0.05)
    quat_rel_zero: tuple[float, float, float, float] | None = None
    joint_offset: float = 0.8
    joint_amplitude: float = 1.0
    joint_band: tuple[float, float] = (0.1, 1.0)
    heading_amplitude: float = math.pi
    heading_band: tuple[float, float] = (0.01, 0.1)
    tilt_amplitude: float = 0.5
    tilt_band: tuple[float, float] = (0.05, 0.5)
    axis_tilt_amplitude: float | None = None
    axis_elevation: float = 0.0
    translation_amplitude: float = 0.2
    translation_band: tuple[float, float] = (0.1, 0.8)
    pivot_distance: float | None = None
    vertical_tilt: float = 0.035
    phases: tuple[tuple[str, float], ...] | None = None
    transition: float = 2.0
    gyr_noise_density: float = 2e-4
    gyr_bias_std: float = 5e-3
    gyr_bias_walk: float = 5e-5
    acc_noise_density: float = 2e-3
    gravity: float = 9.81
    magnetometer: bool = False
    mag_dip: float = 1.17
    mag_dipoles: int = 3
    mag_dipole_strength: float = 0.1
    mag_dipole_distance: tuple[float, float] = (1.0, 2.0)
    mag_drift_amplitude: float = 0.05
    mag_drift_band: tuple[float, float] = (0.002, 0.02)
    mag_noise_density: float = 5e-4
    wobble_rms: float = 0.0
    wobble_band: tuple[float, float] = (0.5, 4.0)
    signal_components: int = 5
    dof: int = 1
    joint2_offset: float = 0.0
    joint2_amplitude: float = 0.8
    joint2_band: tuple[float, float] = (0.1, 1.0)
    middle_length: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("axis1", "axis2", "lever1", "lever2"):
            if np.shape(getattr(self, name)) != (3,):
                raise ValueError(f"{name} must have 3 components, got {getattr(self, name)!r}")
        for name in ("axis1", "axis2"):
            if np.linalg.norm(getattr(self, name)) < 1e-9:
                raise ValueError(f"{name} must not be zero")
        if self.dof not in (1, 2):
            raise ValueError(f"dof must be 1 or 2, got {self.dof!r}")
        if np.shape(self.middle_length) != (3,):
            raise ValueError(f"middle_length must have 3 components, got {self.middle_length!r}")
        if self.quat_rel_zero is not None:
            q0 = np.asarray(self.quat_rel_zero, dtype=np.float64)
            if q0.shape != (4,) or abs(np.linalg.norm(q0) - 1.0) > 1e-6:
                raise ValueError("quat_rel_zero must be a unit quaternion (w, x, y, z)")
            mapped = quat.rotate(q0, _unit(self.axis2))
            if self.dof == 1 and np.linalg.norm(mapped - _unit(self.axis1)) > 1e-6:
                raise ValueError("quat_rel_zero must map axis2 onto axis1")
            if self.dof == 2 and abs(mapped @ _unit(self.axis1)) > math.cos(math.radians(10)):
                raise ValueError("quat_rel_zero must keep axis1 and axis2 10° from parallel")
        for name in (f.name for f in dataclasses.fields(self) if f.name.endswith("_band")):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ValueError(f"{name} must satisfy 0 < low <= high, got {(lo, hi)}")
        if self.pivot_distance is not None and not self.pivot_distance > 0:
            raise ValueError(f"pivot_distance must be > 0 m, got {self.pivot_distance!r}")
        if self.pivot_distance is not None:  # the pivot lies along lever1's part off the hinge
            lever, axis = np.asarray(self.lever1, dtype=np.float64), _unit(self.axis1)
            if np.linalg.norm(lever - (lever @ axis) * axis) < 1e-3:
                raise ValueError(
                    "pivot_distance needs lever1 with a part perpendicular to axis1 of at least "
                    f"1 mm (it points to the pivot), got lever1 {self.lever1!r}"
                )
        if self.axis_tilt_amplitude is not None and not self.axis_tilt_amplitude >= 0:
            raise ValueError(f"axis_tilt_amplitude must be >= 0, got {self.axis_tilt_amplitude!r}")
        lo, hi = self.mag_dipole_distance
        if not 0.0 < lo <= hi:
            raise ValueError(f"mag_dipole_distance must satisfy 0 < low <= high, got {(lo, hi)}")
        non_negative = (
            "joint_amplitude",
            "heading_amplitude",
            "tilt_amplitude",
            "translation_amplitude",
            "vertical_tilt",
            "transition",
            "gyr_noise_density",
            "gyr_bias_std",
            "gyr_bias_walk",
            "acc_noise_density",
            "gravity",
            "mag_dipoles",
            "mag_dipole_strength",
            "mag_drift_amplitude",
            "mag_noise_density",
            "wobble_rms",
            "joint2_amplitude",
        )
        for name in non_negative:
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.signal_components < 1:
            raise ValueError("signal_components must be >= 1")
        if self.phases is not None:
            if len(self.phases) == 0:
                raise ValueError("phases must not be empty (use None for one motion phase)")
            for item in self.phases:
                if len(item) != 2 or item[0] not in PHASE_NAMES or not item[1] >= 0:
                    raise ValueError(
                        f"each phase must be (name, duration >= 0) with a name from "
                        f"{PHASE_NAMES}, got {item!r}"
                    )
            for name, length in self.phases[1:]:
                if 0 < length < self.transition:
                    raise ValueError(
                        f"phase {name!r} of {length} s is shorter than transition "
                        f"({self.transition} s): lengthen it or lower transition"
                    )
