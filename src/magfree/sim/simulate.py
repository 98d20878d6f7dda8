"""Synthetic two-IMU recordings of a hinge joint (or a two-axis joint), with ground truth.

Model
-----
Two rigid segments are connected by a hinge (a one-dimensional joint). Each carries one IMU; the
segment frames are the IMU frames S1, S2 (docs/conventions.md), the IMUs being mounted with
arbitrary orientations, so the hinge is the fixed axis ``axis1`` in S1 and ``axis2`` in S2. The lab
frame E has z up; its x axis points to magnetic north. Every motion is a smooth function of time
built from sums of sinusoids with random frequencies (in a band), phases and weights:

- **segment 1** (whole-body motion)::

      q_E_S1(t) = R_z(ψ) ⊗ R_x(roll) ⊗ R_y(pitch) ⊗ R_y(-s_v·(π/2 - elevation)) ⊗ q_E_S1_base

  ``q_E_S1_base`` puts ``axis1`` on the horizontal-ish direction ``(cos el, 0, sin el)`` of E with
  lever arm 1 pointing upward (segment 1 above the joint, like a thigh); ``ψ`` is the heading,
  ``roll``/``pitch`` tilt the segment (and the hinge axis) about horizontal axes, and ``s_v`` (0 or
  1, blended) turns the hinge axis vertical during "vertical" phases;
- **joint**: ``q_S1_S2(t) = R(axis1, θ(t)) ⊗ q_S1_S2_zero``, θ the joint angle; ``q_S1_S2_zero``
  maps ``axis2`` onto ``axis1`` (see :attr:`SimConfig.quat_rel_zero` for the zero pose);
- **translation**: the joint centre moves as ``p_J(t) = (0, 0, 1) m + d(t)``;
- **sensors**: sensor k sits at ``p_J + R_E_Sk·lever_k``. Without wobble it is rigid on its
  segment; with wobble (soft tissue) it has a small smooth extra rotation ``q_Sk_Sk'(t)``.

Two-axis joints (``dof=2``): ``q_S1_S2(t) = R(axis1, α(t)) ⊗ q_S1_S2_zero ⊗ R(axis2, β(t))``,
``axis2`` fixed in S2, the zero pose by default putting ``axis2`` perpendicular to ``axis1`` (a
universal joint). With ``middle_length`` the second axis's joint centre sits on a middle segment
(S1 turned by α) that far from the first: two hinges in series, the middle one without a
sensor; its orientation relative to S1 is the truth ``quat_middle = R(axis1, α)``.

Signals
-------
All signals of sample k belong to the instant ``t[k] = k/rate``, as the truth does:

- gyroscope: ``gyr_k = 2·log(q_{k-1}* ⊗ q_k)·rate`` (q the *sensor* orientation, ``q_k`` at
  ``t[k]``), the constant angular velocity in the sensor frame that carries ``q_{k-1}`` to ``q_k``:
  the rate over the sample interval *ending* at ``t[k]``, ``(t[k-1], t[k]]``, as a real IMU
  delivers it at ``t[k]`` and as VQF uses it (``updateGyr`` turns its estimate by
  ``exp(gyr_k·Ts/2)`` and ``updateAcc`` then corrects it with ``acc_k``, so the estimate after
  sample k is the orientation at ``t[k]``): ``q_k = q_{k-1} ⊗ exp(gyr_k·Ts/2)``. Sample 0 covers
  ``(-Ts, 0]``, the motion being continued smoothly before ``t = 0``. Then plus bias (constant +
  random walk) and white noise;
- accelerometer: ``acc = R_S_E·(p̈ + [0, 0, g])`` at the sample instants, ``p̈`` computed
  analytically (joint-centre acceleration plus ``α × ρ + ω × (ω × ρ)`` of the lever arm ρ), plus
  white noise; at rest it reads ``+g`` along the sensor axis that points up;
- magnetometer (optional): earth field of norm 1 a.u. with a dip, plus dipole-like sources at
  fixed places in the room (the field varies with position) and a slow uniform drift in time,
  plus white noise.

Phases
------
``SimConfig.phases`` is a sequence of ``(name, duration_s)``: "motion" (everything moves),
"rest" (both segments frozen where they are: only noise and bias on the sensors), "vertical"
(the body keeps moving and the joint keeps bending, but the hinge axis is held within
``vertical_tilt`` of vertical) and "nojoint" (the body moves, the joint angle is frozen). Freezing
is done by a time warp: each motion runs on its own clock whose rate goes smoothly between 1 and 0,
so a frozen motion resumes where it stopped and no velocity ever jumps. Each phase after the first
begins with a blend of ``transition`` seconds (quintic smoothstep), in which angular rates and
accelerations change continuously.

Earth rotation, sensor scale factors, misalignment, accelerometer bias and sensor translation due to
wobble are not modelled.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from magfree import quat

FloatArray = NDArray[np.float64]

PHASE_NAMES = ("motion", "rest", "vertical", "nojoint")
"""Phase names understood by :func:`simulate_hinge`."""

DEFAULT_DURATION = 60.0
"""Duration (s) of a recording when neither ``duration`` nor ``phases`` is given."""

# (body clock rate, joint clock rate, hinge-vertical target) of each phase; None: keep the previous
_PHASE_TARGETS: dict[str, tuple[float, float, float | None]] = {
    "motion": (1.0, 1.0, 0.0),
    "rest": (0.0, 0.0, None),
    "vertical": (1.0, 1.0, 1.0),
    "nojoint": (1.0, 0.0, 0.0),
}

# independent random streams (children of SeedSequence(seed)), so that e.g. switching the
# magnetometer on or changing a noise level leaves the motion and the other signals unchanged
_STREAMS = (
    "joint",
    "heading",
    "tilt",
    "translation",
    "wobble1",
    "wobble2",
    "gyr_bias",
    "gyr_noise",
    "acc_noise",
    "mag_env",
    "mag_noise",
    "joint2",
)

_JOINT_CENTRE_MEAN = np.array([0.0, 0.0, 1.0])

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


def simulate_hinge(
    duration: float | None = None,
    rate: float = 100.0,
    seed: int = 0,
    config: SimConfig | None = None,
    **overrides: object,
) -> Recording:
    """Simulate two IMUs on the segments of a hinge joint, with ground truth.

    Parameters
    ----------
    duration : float or None
        Length of the recording, s. Default None: the sum of the phase durations if
        ``config.phases`` is set, else :data:`DEFAULT_DURATION` (60 s). If it is shorter than the
        phases, they are cut; if longer, the last phase goes on to the end.
    rate : float
        Sampling rate, Hz. ``N = round(duration·rate)`` samples.
    seed : int
        Seed of the random generator: the same seed and settings give identical recordings.
    config : SimConfig or None
        Settings; default ``SimConfig()``.
    **overrides
        Fields of :class:`SimConfig` to replace, e.g. ``wobble_rms=0.03``.

    Returns
    -------
    Recording
        Sensor signals and truth; see :class:`Recording` and the module docstring for the model.
    """
    cfg = config if config is not None else SimConfig()
    if overrides:
        cfg = dataclasses.replace(cfg, **overrides)
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate}")
    phases_in = cfg.phases if cfg.phases is not None else (("motion", math.inf),)
    if duration is None:
        duration = DEFAULT_DURATION if cfg.phases is None else sum(d for _, d in cfg.phases)
    n = round(duration * rate)
    if n < 2:
        raise ValueError(f"a recording needs at least 2 samples, got duration·rate = {n}")
    duration = n / rate
    phases = _lay_out_phases(phases_in, duration)
    streams = dict(zip(_STREAMS, np.random.SeedSequence(seed).spawn(len(_STREAMS)), strict=True))

    def rng(name: str) -> np.random.Generator:
        return np.random.default_rng(streams[name])

    # the motion is evaluated at n + 1 instants t[-1], t[0], …, t[n-1] (t[k] = k/rate): the
    # gyroscope of sample k is the rotation over (t[k-1], t[k]], so sample 0 needs q(-1/rate);
    # the motion continues smoothly before t = 0. Index i of these arrays is sample i - 1.
    t_ext = np.arange(-1, n) / rate
    schedule = _Schedule(phases, cfg.transition)
    body_clock = schedule.clock(t_ext, [_PHASE_TARGETS[p[0]][0] for p in phases])
    joint_clock = schedule.clock(t_ext, [_PHASE_TARGETS[p[0]][1] for p in phases])
    vertical = schedule.blend(t_ext, _vertical_targets(phases))

    axis1 = _unit(cfg.axis1)
    axis2 = _unit(cfg.axis2)
    lever1 = np.asarray(cfg.lever1, dtype=np.float64)
    lever2 = np.asarray(cfg.lever2, dtype=np.float64)
    two = cfg.dof == 2
    q_rel_zero = (
        quat.normalize(cfg.quat_rel_zero)
        if cfg.quat_rel_zero is not None
        else _straight_pose(axis1, axis2, lever1, lever2, perpendicular=two)
    )
    k = cfg.signal_components

    # --- joint angle θ(t) = offset + amplitude·f(τ_joint) ------------------------------------
    joint_sig = _SineSum.draw(rng("joint"), 1, cfg.joint_band, k, cfg.joint_amplitude)
    th, th_d, th_dd = (x[:, 0] for x in joint_sig.warped(joint_clock))
    th = th + cfg.joint_offset

    # --- segment 1: heading, tilts, vertical turn, base pose ---------------------------------
    heading_sig = _SineSum.draw(rng("heading"), 1, cfg.heading_band, k, cfg.heading_amplitude)
    psi, psi_d, psi_dd = (x[:, 0] for x in heading_sig.warped(body_clock))
    tilt_sig = _SineSum.draw(rng("tilt"), 2, cfg.tilt_band, k, 1.0 / math.sqrt(2.0))
    g, g_d, g_dd = tilt_sig.warped(body_clock)
    # tilt amplitude A(t) goes from tilt_amplitude to vertical_tilt as the axis turns vertical
    s_v, s_v_d, s_v_dd = vertical
    # (roll about the hinge axis, pitch); the pitch may have its own peak (axis_tilt_amplitude)
    peaks = np.full(2, cfg.tilt_amplitude)
    if cfg.axis_tilt_amplitude is not None:
        peaks[1] = math.sqrt(2.0) * cfg.axis_tilt_amplitude
    a_span = cfg.vertical_tilt - peaks
    amp = peaks + a_span * s_v[:, None]
    amp_d, amp_dd = a_span * s_v_d[:, None], a_span * s_v_dd[:, None]
    tilt = amp * g
    tilt_d = amp_d * g + amp * g_d
    tilt_dd = amp_dd * g + 2.0 * amp_d * g_d + amp * g_dd
    beta = 0.5 * math.pi - cfg.axis_elevation
    ex, ey, ez = np.eye(3)
    chain1 = [
        (ez, psi, psi_d, psi_dd),
        (ex, tilt[:, 0], tilt_d[:, 0], tilt_dd[:, 0]),
        (ey, tilt[:, 1], tilt_d[:, 1], tilt_dd[:, 1]),
        (ey, -beta * s_v, -beta * s_v_d, -beta * s_v_dd),
        _base_pose(axis1, lever1, cfg.axis_elevation),
    ]
    q1, w1, a1 = _chain(chain1, n + 1)
    # segment 2 continues the chain through the joint; angular rates/accelerations in E
    q2, w2, a2 = _chain([(axis1, th, th_d, th_dd), q_rel_zero], n + 1, start=(q1, w1, a1))
    q_rel = quat.multiply(quat.from_axis_angle(axis1, th), q_rel_zero)
    if two:  # the middle frame turns with α only; segment 2 turns by β about axis2 after it
        j2_sig = _SineSum.draw(rng("joint2"), 1, cfg.joint2_band, k, cfg.joint2_amplitude)
        be, be_d, be_dd = (x[:, 0] for x in j2_sig.warped(joint_clock))
        be = be + cfg.joint2_offset
        qm, wm, am = _chain([(axis1, th, th_d, th_dd)], n + 1, start=(q1, w1, a1))
        q2, w2, a2 = _chain([q_rel_zero, (axis2, be, be_d, be_dd)], n + 1, start=(qm, wm, am))
        q_rel = quat.multiply(q_rel, quat.from_axis_angle(axis2, be))

    # --- joint centre and sensor positions / accelerations in E -------------------------------
    trans_sig = _SineSum.draw(rng("translation"), 3, cfg.translation_band, k, 1.0)
    d, _, d_dd = trans_sig.warped(body_clock)
    p_joint = _JOINT_CENTRE_MEAN + cfg.translation_amplitude * d
    acc_joint = cfg.translation_amplitude * d_dd
    rho1 = quat.rotate(q1, lever1)
    rho2 = quat.rotate(q2, lever2)
    pos1, pos2 = p_joint + rho1, p_joint + rho2
    # p̈ of a point fixed on a rotating body: p̈_J + α × ρ + ω × (ω × ρ)
    acc_e1 = acc_joint + _cross(a1, rho1) + _cross(w1, _cross(w1, rho1))
    acc_e2 = acc_joint + _cross(a2, rho2) + _cross(w2, _cross(w2, rho2))
    if two and any(cfg.middle_length):  # the second joint centre sits on the middle segment
        rho_m = quat.rotate(qm, np.asarray(cfg.middle_length, dtype=np.float64))
        pos2 = pos2 + rho_m
        acc_e2 = acc_e2 + _cross(am, rho_m) + _cross(wm, _cross(wm, rho_m))

    # --- sensor orientations: segment ⊗ wobble ---------------------------------------------------
    sq1 = _wobbling(q1, rng("wobble1"), cfg, body_clock)
    sq2 = _wobbling(q2, rng("wobble2"), cfg, body_clock)

    # --- ideal sensor signals ------------------------------------------------------------------
    gyr1 = _gyro_from_quat(sq1, rate)
    gyr2 = _gyro_from_quat(sq2, rate)
    gvec = np.array([0.0, 0.0, cfg.gravity])
    sq1, sq2 = sq1[1:], sq2[1:]
    acc1 = quat.rotate(quat.conj(sq1), acc_e1[1:] + gvec)
    acc2 = quat.rotate(quat.conj(sq2), acc_e2[1:] + gvec)

    # --- errors: bias (constant + random walk), white noise --------------------------------------
    bias = _gyro_bias(rng("gyr_bias"), cfg, n, rate)
    gyr_rng, acc_rng = rng("gyr_noise"), rng("acc_noise")
    gyr_std = cfg.gyr_noise_density * math.sqrt(rate)
    acc_std = cfg.acc_noise_density * math.sqrt(rate)
    gyr1 = gyr1 + bias[0] + gyr_std * gyr_rng.standard_normal((n, 3))
    gyr2 = gyr2 + bias[1] + gyr_std * gyr_rng.standard_normal((n, 3))
    acc1 = acc1 + acc_std * acc_rng.standard_normal((n, 3))
    acc2 = acc2 + acc_std * acc_rng.standard_normal((n, 3))

    mag1 = mag2 = None
    if cfg.magnetometer:
        field_fn = _MagneticField.draw(rng("mag_env"), cfg)
        mag_rng = rng("mag_noise")
        mag_std = cfg.mag_noise_density * math.sqrt(rate)
        t = t_ext[1:]
        mag1 = quat.rotate(quat.conj(sq1), field_fn(pos1[1:], t))
        mag1 = mag1 + mag_std * mag_rng.standard_normal((n, 3))
        mag2 = quat.rotate(quat.conj(sq2), field_fn(pos2[1:], t))
        mag2 = mag2 + mag_std * mag_rng.standard_normal((n, 3))

    return Recording(
        t=t_ext[1:],
        rate=float(rate),
        gyr1=gyr1,
        acc1=acc1,
        gyr2=gyr2,
        acc2=acc2,
        mag1=mag1,
        mag2=mag2,
        quat1=q1[1:],
        quat2=q2[1:],
        quat_rel=q_rel[1:],
        joint_angle=th[1:],
        axis1=axis1,
        axis2=axis2,
        quat_rel_zero=q_rel_zero,
        phases=phases,
        transition=float(cfg.transition),
        sensor_quat1=sq1,
        sensor_quat2=sq2,
        pos1=pos1[1:],
        pos2=pos2[1:],
        gyr_bias1=bias[0],
        gyr_bias2=bias[1],
        config=cfg,
        seed=seed,
        joint_angles=np.column_stack((th[1:], be[1:])) if two else None,
        quat_middle=quat.from_axis_angle(axis1, th[1:]) if two else None,
    )


# --- building blocks ----------------------------------------------------------------------------


def _unit(v: Sequence[float] | FloatArray) -> FloatArray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _gyro_from_quat(q: FloatArray, rate: float) -> FloatArray:
    """``(M-1, 3)`` sensor-frame rates, row i carrying ``q[i]`` to ``q[i+1]`` in ``1/rate`` s.

    ``w_i = 2·log(q_i* ⊗ q_{i+1})·rate``, so that ``q_{i+1} = q_i ⊗ exp(w_i/(2·rate))``. With
    ``q`` sampled at ``t[-1], t[0], …`` row k is the gyroscope of sample k: the rotation over
    ``(t[k-1], t[k]]``, the interval ending at the sample (module docstring).
    """
    return quat.to_rotvec(quat.multiply(quat.conj(q[:-1]), q[1:])) * rate


def _wobbling(
    q_segment: FloatArray,
    rng: np.random.Generator,
    cfg: SimConfig,
    body_clock: tuple[FloatArray, FloatArray, FloatArray],
) -> FloatArray:
    """Sensor orientation ``q_E_S' = q_E_S ⊗ exp(w/2)``, ``w(τ_body)`` a smooth rotation vector.

    Each component of ``w`` has RMS ``wobble_rms/√3``, so the wobble angle has RMS ``wobble_rms``.
    Returns ``q_segment`` itself without wobble.
    """
    if cfg.wobble_rms == 0:
        return q_segment
    amp = cfg.wobble_rms / math.sqrt(3.0)
    sig = _SineSum.draw(rng, 3, cfg.wobble_band, cfg.signal_components, amp, norm="rms")
    return quat.multiply(q_segment, quat.from_rotvec(sig.warped(body_clock, order=0)[0]))


def _gyro_bias(rng: np.random.Generator, cfg: SimConfig, n: int, rate: float) -> FloatArray:
    """``(2, n, 3)`` bias of both gyroscopes, rad/s: a constant plus a random walk from 0."""
    const = cfg.gyr_bias_std * rng.standard_normal((2, 1, 3))
    steps = cfg.gyr_bias_walk / math.sqrt(rate) * rng.standard_normal((2, n - 1, 3))
    return const + np.concatenate((np.zeros((2, 1, 3)), np.cumsum(steps, axis=1)), axis=1)


def _lay_out_phases(
    phases: Sequence[tuple[str, float]], duration: float
) -> list[tuple[str, float, float]]:
    """``(name, start, end)`` of the phases in ``[0, duration]``; the last one runs to the end."""
    out: list[tuple[str, float, float]] = []
    start = 0.0
    for name, length in phases:
        if length <= 0:
            continue
        if start >= duration:
            break
        end = min(start + length, duration)
        out.append((name, start, end))
        start = end
    if not out:
        out.append((phases[-1][0], 0.0, duration))
    elif out[-1][2] < duration:
        out[-1] = (out[-1][0], out[-1][1], duration)
    return out


def _vertical_targets(phases: list[tuple[str, float, float]]) -> list[float]:
    """Target of the hinge-vertical blend per phase; "rest" keeps what the previous phase had."""
    out: list[float] = []
    for name, _, _ in phases:
        target = _PHASE_TARGETS[name][2]
        out.append((out[-1] if out else 0.0) if target is None else target)
    return out


def _smoothstep(u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Quintic smoothstep ``S(u) = 10u³ - 15u⁴ + 6u⁵`` on ``[0, 1]``: ``S, S', S'', ∫₀ᵘ S``."""
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    s_d = 30.0 * u2 * (1.0 - u) ** 2
    s_dd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    s_int = u2 * u2 * (2.5 - 3.0 * u + u2)
    return s, s_d, s_dd, s_int


class _Schedule:
    """Piecewise-constant per-phase targets joined by smoothstep blends at the phase starts."""

    def __init__(self, phases: list[tuple[str, float, float]], transition: float) -> None:
        self.start = np.array([p[1] for p in phases])
        self.length = np.array([p[2] - p[1] for p in phases])
        # blend length per phase: none for the first phase. A last phase cut by the end of the
        # recording may end inside its blend: the motion is the same as in a longer recording.
        self.blend_len = np.full(len(phases), float(transition))
        self.blend_len[0] = 0.0

    def _parts(self, t: FloatArray, targets: Sequence[float]):
        cur_all = np.asarray(targets, dtype=np.float64)
        prev_all = np.concatenate((cur_all[:1], cur_all[:-1]))
        i = np.clip(np.searchsorted(self.start, t, side="right") - 1, 0, len(self.start) - 1)
        dt = t - self.start[i]
        blend = self.blend_len[i]
        has = blend > 0
        safe = np.where(has, blend, 1.0)
        u = np.where(has, np.clip(dt / safe, 0.0, 1.0), 1.0)
        return i, prev_all, cur_all, dt, blend, safe, u

    def blend(self, t: FloatArray, targets: Sequence[float]) -> tuple[FloatArray, ...]:
        """Value, first and second time derivative at ``t`` of the blended per-phase targets."""
        i, prev_all, cur_all, _, _, safe, u = self._parts(t, targets)
        prev, jump = prev_all[i], cur_all[i] - prev_all[i]
        s, s_d, s_dd, _ = _smoothstep(u)
        return prev + jump * s, jump * s_d / safe, jump * s_dd / safe**2

    def clock(self, t: FloatArray, rates: Sequence[float]) -> tuple[FloatArray, ...]:
        """A warped clock τ(t) = ∫₀ᵗ r with r the blended ``rates``: ``τ, τ̇, τ̈`` at ``t``.

        Where the rate is 0 (after a blend), τ is exactly constant and τ̇, τ̈ exactly 0.
        """
        i, prev_all, cur_all, dt, blend, safe, u = self._parts(t, rates)
        # τ at each phase start: blend part averages prev and cur, then cur for the rest
        per_phase = self.blend_len * 0.5 * (prev_all + cur_all) + cur_all * (
            self.length - self.blend_len
        )
        tau_start = np.concatenate(([0.0], np.cumsum(per_phase)[:-1]))
        prev, cur = prev_all[i], cur_all[i]
        jump = cur - prev
        s, s_d, _, s_int = _smoothstep(u)
        tau = (
            tau_start[i]
            + prev * np.minimum(dt, blend)
            + jump * blend * s_int
            + cur * np.maximum(dt - blend, 0.0)
        )
        return tau, prev + jump * s, jump * s_d / safe


@dataclass(frozen=True)
class _SineSum:
    """``D`` smooth random signals, each ``Σ_k amp·sin(2π·freq·τ + phase)``; arrays ``(D, K)``."""

    freq: FloatArray
    amp: FloatArray
    phase: FloatArray

    @classmethod
    def draw(
        cls,
        rng: np.random.Generator,
        dims: int,
        band: tuple[float, float],
        components: int,
        scale: float,
        norm: str = "peak",
    ) -> _SineSum:
        """Random signals in ``band`` (Hz), peak bound ``scale`` (``norm="peak"``) or RMS ``scale``.

        Frequencies uniform in the band, phases uniform, weights uniform in [0.5, 1] normalised.
        """
        freq = rng.uniform(band[0], band[1], (dims, components))
        phase = rng.uniform(0.0, 2.0 * math.pi, (dims, components))
        weight = rng.uniform(0.5, 1.0, (dims, components))
        if norm == "peak":
            weight = weight / weight.sum(axis=1, keepdims=True)
        else:  # the mean square of a sum of sinusoids is Σ amp²/2
            weight = weight / np.sqrt(0.5 * (weight**2).sum(axis=1, keepdims=True))
        return cls(freq=freq, amp=scale * weight, phase=phase)

    def warped(
        self, clock: tuple[FloatArray, FloatArray, FloatArray], order: int = 2
    ) -> tuple[FloatArray, ...]:
        """``f(τ(t))`` and up to ``order`` (≤ 2) time derivatives, each ``(N, D)`` (chain rule).

        ``clock = (τ, τ̇, τ̈)``: ``d/dt f = f'·τ̇``, ``d²/dt² f = f''·τ̇² + f'·τ̈``.
        """
        tau, tau_d, tau_dd = clock
        dims = self.freq.shape[0]
        val = np.empty((len(tau), dims))
        d1 = np.empty_like(val) if order >= 1 else None
        d2 = np.empty_like(val) if order >= 2 else None
        for j in range(dims):
            omega = 2.0 * math.pi * self.freq[j]
            arg = np.multiply.outer(omega, tau) + self.phase[j][:, None]  # (K, N)
            sin = np.sin(arg)
            val[:, j] = self.amp[j] @ sin
            if order >= 1:
                f1 = (self.amp[j] * omega) @ np.cos(arg)
                d1[:, j] = f1 * tau_d
                if order >= 2:
                    f2 = -((self.amp[j] * omega**2) @ sin)
                    d2[:, j] = f2 * tau_d**2 + f1 * tau_dd
        return tuple(x for x in (val, d1, d2) if x is not None)


def _chain(
    factors: Sequence[tuple[FloatArray, FloatArray, FloatArray, FloatArray] | FloatArray],
    n: int,
    start: tuple[FloatArray, FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Compose rotations left to right; return ``q (n, 4)``, ``ω (n, 3)``, ``α (n, 3)`` in E.

    A factor is either a constant quaternion ``(4,)`` or ``(u, θ, θ̇, θ̈)``: a rotation by ``θ(t)``
    about the unit axis ``u`` of the frame reached so far. With ``U = q_so_far·u`` (axis in E),
    ``ω += U·θ̇`` and ``α += U·θ̈ + ω_so_far × U·θ̇`` (``U̇ = ω_so_far × U``).
    """
    if start is None:
        q = np.tile(quat.IDENTITY, (n, 1))
        w = np.zeros((n, 3))
        a = np.zeros((n, 3))
    else:
        q, w, a = start
    for factor in factors:
        if isinstance(factor, np.ndarray):
            q = quat.multiply(q, factor)
            continue
        u, th, th_d, th_dd = factor
        axis_e = quat.rotate(q, u)
        a = a + axis_e * th_dd[:, None] + _cross(w, axis_e) * th_d[:, None]
        w = w + axis_e * th_d[:, None]
        q = quat.multiply(q, quat.from_axis_angle(u, th))
    return q, w, a


def _turn_about(axis: FloatArray, v_from: FloatArray, v_to: FloatArray) -> FloatArray:
    """Rotation about unit ``axis`` taking the part of ``v_from`` ⊥ axis onto that of ``v_to``.

    Identity when either part is shorter than 1 mm (or 1e-3 for unit vectors).
    """
    a = v_from - (v_from @ axis) * axis
    b = v_to - (v_to @ axis) * axis
    if np.linalg.norm(a) < 1e-3 or np.linalg.norm(b) < 1e-3:
        return quat.IDENTITY.copy()
    ang = math.atan2(axis @ np.cross(a, b), a @ b)
    return quat.from_axis_angle(axis, ang)


def _straight_pose(
    axis1: FloatArray,
    axis2: FloatArray,
    lever1: FloatArray,
    lever2: FloatArray,
    perpendicular: bool = False,
) -> FloatArray:
    """``q_S1_S2`` mapping ``axis2`` onto ``axis1`` with the lever arms' ⊥ parts opposite.

    ``perpendicular`` (a universal joint's zero pose): ``axis2`` onto the nearest direction
    perpendicular to ``axis1`` instead.
    """
    target = axis1
    if perpendicular:
        target = axis2 - (axis2 @ axis1) * axis1
        if np.linalg.norm(target) < 1e-6:  # parallel: any perpendicular direction
            target = np.cross(axis1, [1.0, 0.0, 0.0] if abs(axis1[0]) < 0.9 else [0.0, 1.0, 0.0])
        target = target / np.linalg.norm(target)
    q = quat.shortest_arc(axis2, target)
    return quat.multiply(_turn_about(axis1, quat.rotate(q, lever2), -lever1), q)


def _base_pose(axis1: FloatArray, lever1: FloatArray, elevation: float) -> FloatArray:
    """``q_E_S1`` putting ``axis1`` on ``(cos el, 0, sin el)`` with lever arm 1 pointing up."""
    h = np.array([math.cos(elevation), 0.0, math.sin(elevation)])
    q = quat.shortest_arc(axis1, h)
    up = np.array([0.0, 0.0, 1.0]) if abs(h[2]) < 0.999 else np.array([1.0, 0.0, 0.0])
    return quat.multiply(_turn_about(h, quat.rotate(q, lever1), up), q)


@dataclass(frozen=True)
class _MagneticField:
    """Earth field plus fixed dipoles plus a uniform slow drift; ``B(p, t)`` in E, a.u."""

    earth: FloatArray
    centres: FloatArray  # (M, 3) m
    moments: FloatArray  # (M, 3) a.u.·m³
    drift: _SineSum
    drift_amplitude: float

    @classmethod
    def draw(cls, rng: np.random.Generator, cfg: SimConfig) -> _MagneticField:
        earth = np.array([math.cos(cfg.mag_dip), 0.0, -math.sin(cfg.mag_dip)])
        m = cfg.mag_dipoles
        direction = _unit_rows(rng.standard_normal((m, 3)))
        dist = rng.uniform(*cfg.mag_dipole_distance, size=m)
        centres = _JOINT_CENTRE_MEAN + direction * dist[:, None]
        moments = cfg.mag_dipole_strength * _unit_rows(rng.standard_normal((m, 3)))
        drift = _SineSum.draw(rng, 3, cfg.mag_drift_band, cfg.signal_components, 1.0)
        return cls(earth, centres, moments, drift, cfg.mag_drift_amplitude)

    def __call__(self, pos: FloatArray, t: FloatArray) -> FloatArray:
        zeros = np.zeros_like(t)
        field_e = self.earth + self.drift_amplitude * self.drift.warped((t, zeros, zeros), 0)[0]
        for c, m in zip(self.centres, self.moments, strict=True):
            r = pos - c
            dist = np.linalg.norm(r, axis=1, keepdims=True)
            r_hat = r / dist
            # dipole field (constants absorbed into m): (3 (m·r̂) r̂ - m) / |r|³
            field_e = field_e + (3.0 * (r_hat @ m)[:, None] * r_hat - m) / dist**3
        return field_e


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of ``(N, 3)`` arrays (faster than ``np.cross`` on long arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _unit_rows(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)
