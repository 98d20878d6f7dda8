"""The one settings tree: :class:`Settings` (heading filter, dropouts, online axes, units) holding
:class:`~magfree.FusionSettings` (``fusion``) and :class:`~magfree.AxisSettings` (``axes``); frozen
dataclasses, every field with its unit and default."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .stages.axis_settings import AxisSettings
from .stages.fusion import FusionSettings
from .stages.heading import HeadingParams

MOUNTS = ("rigid", "soft")
"""The declared mountings of :attr:`Settings.mount`."""


@dataclass(frozen=True)
class Settings:
    """Parameters of :func:`magfree.track` and :class:`magfree.HingeTracker`.

    The defaults were chosen on the real recordings in ``shared/data`` (rigid and soft-tissue
    mounted sensors) and do not depend on the sampling rate: noise densities are given per √s,
    not per sample.

    Attributes
    ----------
    estimation_rate : float
        Windows per second, Hz (default 20). Each window of ``round(rate / estimation_rate)``
        samples (at least one) is one solution of eq. (3) and one step of the heading filter.
    heading_drift : float
        Random-walk density of the heading offset δ, rad/√s (default 0.063, i.e. 3.6°/√s). It
        is how fast the two 6D filters' headings may drift apart; larger follows faster changes
        (soft-tissue mounting), smaller averages longer.
    constraint_noise : float
        Noise density of the hinge constraint as a heading measurement, rad·√s (default
        0.0158): the standard deviation of δ measured over one second of fully observable
        motion (hinge axis horizontal).
    weight_power : float
        Each sample's measurement is weighted by ``|z|^weight_power`` with ``|z|`` the product of
        the horizontal projections of the two axes (default 2, inverse variance).
    gauss_newton_steps : int
        Gauss-Newton steps on the Euler residuals β, γ of eq. (3) after the closed-form window
        solution (default 0: on the recordings they changed the error by less than 0.05°).
    rest_information : float
        Fraction of its information (0..1) a sample counts while both sensors rest, as VQF
        detects it (default 0.02). At rest the hinge still shows δ, but the same inclination
        errors repeat instead of averaging out; counting them fully would make the filter
        overconfident. δ is held through a rest and its rating falls slowly.
    max_bridge_gap : float
        Longest dropout (samples with NaN) that is bridged, s (default 0.1); longer gaps give
        no output and tracking starts anew after them (``magfree.inputs.dropouts``).
    axis_refresh : float
        When the axes are estimated while tracking causally: every this many seconds the
        online estimate is refreshed (default 2 s) while it has not converged; tracking starts
        once it has.
    axis_refresh_max : float
        Once an online estimate has converged, the interval between refreshes doubles after
        each converged estimate, up to this many seconds (default 60 s): the stored motion
        changes little by then, and each estimate costs tens of ms. An estimate that has not
        converged sets the interval back to ``axis_refresh``. Set it to
        ``axis_refresh`` to refresh at a fixed interval.
    axis_settle : float
        The first this many seconds are left out of the online axis estimate, s (default 1):
        the online orientation filters have just started, and their inclination is least
        accurate then (measured: the online axes converge 0–6 s sooner on simulated and DIODEM
        recordings without them; the offline estimate uses the whole recording).
    reference_tau : float
        Time constant of the causal reference used to unwrap δ across ±π, s (default 2).
    rating_sigma : float
        Standard deviation of δ at which the rating is 0.5, rad (default 2° = 0.0349 rad).
    axes_angle_estimate : bool
        ``dof=2``: estimate the angle between the two joint axes from the motion
        (:mod:`magfree.stages.two_axis_angle`) and track with it when the motion identifies
        it and contradicts the given angle (default True); False keeps the angle of the given
        axes (and zero pose). Causally (and in :class:`magfree.HingeTracker`) from the data
        so far at refresh instants, taken over once
        (:mod:`magfree.stages.two_axis_angle_online`).
    axes_angle_deg : float or None
        ``dof=2``: the angle between the two axes, deg, when it is known better than the given
        axes say (e.g. measured); it replaces theirs, offline and causally, and is not
        estimated. Default None.
    axes_angle_max_std_deg : float
        The estimated angle is used when its standard deviation is at most this, deg
        (default 1; the std at the nominal ``constraint_noise``, scaled up by larger residuals,
        with the scatter of the recording's quarters added: simulated universal joints give
        0.2–0.5° over 2–10 min of varied motion, 1.3–1.8° over 20–40 s, 4.2° with a fifth of
        the motion).
    axes_angle_max_change_deg : float
        ... and when it is within this of the given angle, deg (default 10): a larger
        difference points to wrong axes rather than to imprecise ones.
    axes_refine : bool
        Hinge (``dof=1``) with given axes: refine them from the motion and track with the
        refined axes when the motion identifies them and they differ from the given ones by
        more than twice their standard deviation (:mod:`magfree.stages.axes_refine`;
        default True); offline on the whole recording, causally at the online schedule's
        refresh instants (``axis_refresh`` apart, the interval doubling after each, on to
        about 17 min; to ``axis_refresh_max`` while the joint has barely moved) once the
        estimate passes the same checks. The joint angle's zero stays
        the pose the given axes define. False keeps the given axes. Two-axis joint
        (``dof=2``): both axes and the angle between them refined with the δ track, by the
        same rules (:mod:`magfree.stages.two_axis_refine`); causally on the same schedule
        (:mod:`magfree.tracking.online_two_axis_refine`: on the online store, moved beyond
        2 std plus 0.5°).
    axes_refine_max_std_deg : float
        The refined axes are used when their standard deviation (with the scatter of the
        recording's quarters) is at most this, deg (default 1, as for the angle between the
        axes of a two-axis joint: well below the 2–5° by which axes from CAD, straps or
        anatomical conventions are off. Simulated hinges, 1–2 min of varied motion, rigid or
        with 1.7° RMS wobble: 0.5–0.9° at most, the estimate within 0.2–0.5° of the true axes).
    axes_refine_max_change_deg : float
        ... and when neither axis moved more than this, deg (default 5: axes "slightly off" as
        taken from a drawing or a strap; a larger difference the motion is sure of points to a
        wrong axis or frame, or to sensors whose own hinge is not the segments' (sensors that
        move on soft tissue with the pose), and is warned about while the given axes are
        kept).
    fusion : FusionSettings
        Parameters of the VQF orientation filter of each sensor.
    axes : AxisSettings
        Parameters of the hinge-axis estimation (:mod:`magfree.stages.axes`), used when
        ``track()`` or
        :class:`HingeTracker` estimate the axes (offline and online) and for the limit above
        which given axes are warned not to fit the motion (``max_hinge_residual_deg``; for
        ``dof=2`` at most 4°, ``tracking.notes.TWO_AXIS_FIT_LIMIT_DEG``). The
        online estimate skips ``max(axes.settle_time, axis_settle)`` s at the start.
    mount : str
        How the sensors sit on the segments, as the user declares it (default ``"rigid"``);
        it chooses the relative orientation reported as the segments' (the result's
        ``quat_rel_segments``, the output files' and streams' quaternion columns).
        ``"rigid"``: each sensor is rigidly fixed to its segment (a machine, a rigid body, a
        test rig), so the sensors' relative orientation ``quat_rel`` (eq. 1) *is* the
        segments'; nothing is removed, which is right for any joint, with play or with
        given axes that are off. ``"soft"``: the sensors are strapped onto body segments
        (soft tissue), whose wobble and mounting offset the sensors see beyond the joint:
        ``quat_rel`` projected onto the joint model (``quat_rel_joint``: the rotation about the
        hinge by the joint angle, the 2-DoF model's ``R(axis1, α) ⊗ q_ref ⊗ R(axis2, β)``) is
        reported, the sensors' motion beyond the joint model removed. The joint angles are the same
        under either mount. From the IMU data alone this cannot be decided (the residual may be the
        joint's play, to keep, or the mount's wobble, to drop): the user says which. With
        ``"soft"``, given hinge axes the motion contradicts by up to 20° are a note, not a
        warning (sensors on soft tissue sit turned on the segments,
        :data:`magfree.stages.axes_refine.SOFT_TURN_DEG`).
    check_units : bool
        Judge whether the gyroscopes and accelerometers are plausibly rad/s and m/s²
        (default True; :mod:`magfree.inputs.plausibility`): a contradiction is warned about,
        isolated
        gyroscope samples beyond 35 rad/s are glitches (dropouts). False leaves this out, e.g.
        for machines that really turn faster; the full-scale bound and the dead-sensor check
        always apply.
    """

    estimation_rate: float = 20.0
    heading_drift: float = 0.063
    constraint_noise: float = 0.0158
    weight_power: float = 2.0
    gauss_newton_steps: int = 0
    rest_information: float = 0.02
    max_bridge_gap: float = 0.1
    axis_refresh: float = 2.0
    axis_refresh_max: float = 60.0
    axis_settle: float = 1.0
    reference_tau: float = 2.0
    rating_sigma: float = math.radians(2.0)
    axes_angle_estimate: bool = True
    axes_angle_deg: float | None = None
    axes_angle_max_std_deg: float = 1.0
    axes_angle_max_change_deg: float = 10.0
    axes_refine: bool = True
    axes_refine_max_std_deg: float = 1.0
    axes_refine_max_change_deg: float = 5.0
    fusion: FusionSettings = field(default_factory=FusionSettings)
    axes: AxisSettings = field(default_factory=AxisSettings)
    check_units: bool = True
    mount: str = "rigid"

    def __post_init__(self) -> None:
        for name, kind in (("fusion", FusionSettings), ("axes", AxisSettings)):
            value = getattr(self, name)
            if not isinstance(value, kind):
                raise TypeError(
                    f"Settings.{name}: must be a {kind.__name__}, got {type(value).__name__}"
                )
        positive = (
            "estimation_rate",
            "heading_drift",
            "constraint_noise",
            "reference_tau",
            "rating_sigma",
            "axis_refresh",
            "axis_refresh_max",
            "axes_angle_max_std_deg",
            "axes_angle_max_change_deg",
            "axes_refine_max_std_deg",
            "axes_refine_max_change_deg",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"Settings.{name}: must be a positive number, got {value!r}")
        for name in ("axes_angle_estimate", "axes_refine"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"Settings.{name}: must be True or False, got {getattr(self, name)!r}"
                )
        if self.axes_angle_deg is not None and not (
            isinstance(self.axes_angle_deg, (int, float)) and 10.0 <= self.axes_angle_deg <= 170.0
        ):
            raise ValueError(
                f"Settings.axes_angle_deg: must be an angle in [10, 170] deg (or None), got "
                f"{self.axes_angle_deg!r}"
            )
        for name in ("rest_information", "max_bridge_gap", "axis_settle"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"Settings.{name}: must be a number ≥ 0, got {value!r}")
        if self.mount not in MOUNTS:
            raise ValueError(
                f"Settings.mount: must be 'rigid' (sensors fixed rigidly to the segments) or "
                f"'soft' (strapped onto body segments), got {self.mount!r}"
            )
        if self.axis_refresh_max < self.axis_refresh:
            raise ValueError(
                f"Settings.axis_refresh_max: must be at least axis_refresh "
                f"({self.axis_refresh!r} s), got {self.axis_refresh_max!r}"
            )
        if self.rest_information > 1:
            raise ValueError(
                f"Settings.rest_information: must be in [0, 1], got {self.rest_information!r}"
            )
        if not (isinstance(self.weight_power, (int, float)) and 0 <= self.weight_power <= 4):
            raise ValueError(f"Settings.weight_power: must be in [0, 4], got {self.weight_power!r}")
        if not (isinstance(self.gauss_newton_steps, int) and 0 <= self.gauss_newton_steps <= 20):
            raise ValueError(
                f"Settings.gauss_newton_steps: must be an integer in [0, 20], "
                f"got {self.gauss_newton_steps!r}"
            )

    def heading_params(self, rate: float) -> HeadingParams:
        """The heading estimator's numbers at sampling rate ``rate`` (Hz)."""
        block = max(1, round(float(rate) / self.estimation_rate))
        dt = block / rate
        return HeadingParams(
            block=block,
            dt_block=dt,
            q=self.heading_drift**2 * dt,
            info_scale=1.0 / (self.constraint_noise**2 * rate),
            weight_power=float(self.weight_power),
            ref_lambda=float(np.exp(-dt / self.reference_tau)),
            rating_var=self.rating_sigma**2,
            gauss_newton_steps=self.gauss_newton_steps,
            rest_information=float(self.rest_information),
        )
