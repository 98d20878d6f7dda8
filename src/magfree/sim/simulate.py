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
- **translation**: the joint centre moves as ``p_J(t) = (0, 0, 1) m + d(t)``; with
  ``pivot_distance`` (a pendulum) segment 1 swings about a fixed pivot that far above the joint,
  ``p_J(t) = P - R_E_S1(t)·r_P + d(t)``;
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

import numpy as np

from magfree import quat

from .config import DEFAULT_DURATION, PENDULUM_MOTION, PHASE_NAMES, ROBOT_MOTION, SimConfig
from .motion import (
    _JOINT_CENTRE_MEAN,
    _PHASE_TARGETS,
    _base_pose,
    _chain,
    _cross,
    _lay_out_phases,
    _Schedule,
    _SineSum,
    _straight_pose,
    _unit,
    _vertical_targets,
)
from .recording import Recording
from .sensors import _gyro_bias, _gyro_from_quat, _MagneticField, _wobbling

__all__ = [
    "DEFAULT_DURATION",
    "PENDULUM_MOTION",
    "PHASE_NAMES",
    "ROBOT_MOTION",
    "Recording",
    "SimConfig",
    "simulate_hinge",
]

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
    if cfg.pivot_distance is not None:  # segment 1 swings about a fixed pivot: J = P - R_E_S1 r
        perp = lever1 - (lever1 @ axis1) * axis1
        r_pivot = cfg.pivot_distance * _unit(perp)
        rho_p = quat.rotate(q1, r_pivot)
        p_joint = p_joint - rho_p + rho_p[1]  # the joint at the mean centre at t = 0
        acc_joint = acc_joint - _cross(a1, rho_p) - _cross(w1, _cross(w1, rho_p))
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
