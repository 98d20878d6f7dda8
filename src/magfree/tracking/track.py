"""``track``: the whole flow on whole arrays, offline (``causal=True``: ``causal`` runs the
streaming tracker on them).

checked input (``inputs.validate``; untrusted samples made dropouts, ``notes.screen``) →
dropouts bridged or cut into segments (``inputs.dropouts``) → 6D fusion of each sensor,
segment by segment (``stages.fusion``) → the axes, given or estimated from the motion
(``stages.axes``) → the joint model built once from them: a :class:`~magfree.stages.hinge.Hinge`
(``dof=1``) or a :class:`~magfree.stages.two_axis.TwoAxisJoint` (``dof=2``) → heading offset
δ(t) from its constraint in each joint segment (``stages.heading``, ``stages.heading_two_axis``;
fixed by a known pose or the magnetometers for the ``6d``/``9d`` baselines) → relative
orientation by eq. (1), one quaternion sign → joint angle(s) and residual from the model →
warnings (``notes``) → :class:`~magfree.tracking.results.TrackResult`.

How the axes are estimated, refined or (for ``dof=2``) built and their angle chosen is
:mod:`magfree.tracking.track_axes`.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..inputs import dropouts, pairing, quality, timescale, validate
from ..settings import Settings
from ..stages import axes_refine, fusion, heading
from ..stages import heading_two_axis as h2
from ..stages.axes import HingeAxes, given_axes
from ..stages.heading import HeadingParams, estimate_heading
from ..stages.heading_two_axis import HeadingStart
from ..stages.hinge import Hinge
from ..stages.two_axis import TwoAxisJoint
from . import notes
from .causal import track_causal
from .continuity import SignContinuity
from .results import TrackResult
from .track_axes import (
    choose_axes_angle,
    estimate_axes,
    refine_given_two_axes,
    refine_hinge_axes,
    two_axis_joint,
)

__all__ = ["Method", "TrackResult", "track"]

FloatArray = NDArray[np.float64]
Method = Literal["kc", "6d", "9d"]


def track(
    gyr1: ArrayLike,
    acc1: ArrayLike,
    gyr2: ArrayLike,
    acc2: ArrayLike,
    rate: float,
    axis1: ArrayLike | None = None,
    axis2: ArrayLike | None = None,
    causal: bool = False,
    *,
    method: Method = "kc",
    settings: Settings | None = None,
    initial_quat_rel: ArrayLike | None = None,
    mag1: ArrayLike | None = None,
    mag2: ArrayLike | None = None,
    reference_quat_rel: ArrayLike | None = None,
    dof: int = 1,
) -> TrackResult:
    """Track a hinge joint (or, with ``dof=2``, a two-axis joint) from two IMUs without
    magnetometers.

    Parameters
    ----------
    gyr1, acc1 : (N, 3) arrays
        Gyroscope (rad/s) and accelerometer (m/s²) of sensor 1, in its frame S1.
    gyr2, acc2 : (N, 3) arrays
        The same for sensor 2, in S2; sampled at the same instants as sensor 1.
    rate : float
        Sampling rate, Hz (any positive value).
    axis1, axis2 : (3,) array-like, or None
        Hinge axis in S1 and in S2 (normalised here). Their signs must agree: ``q_S1_S2``
        maps ``axis2`` onto ``axis1``. Both None (the default): estimated from the motion
        (:func:`magfree.estimate_hinge_axes`), reported in ``TrackResult.axes``; causally,
        online, with no output until the estimate has converged. When the motion does not
        identify them (or the two sensors are not a hinge pair) ``ValueError`` says why.
        Given axes of a hinge are refined from the motion by default
        (``Settings.axes_refine``; ``TrackResult.axes_refinement``, ``TrackResult.axis1``).
    causal : bool
        Use only past samples at each sample (online VQF, Kalman filter of δ) instead of
        the whole recording (offline VQF, smoothed δ).
    method : {"kc", "6d", "9d"}
        ``"kc"``: the paper's kinematic-constraint method. ``"6d"``: 6D fusion with the heading
        offset fixed by a known initial relative orientation ``initial_quat_rel``. ``"9d"``: VQF
        9D fusion of each sensor with ``mag1``, ``mag2``.
    settings : Settings, optional
        Estimator parameters; defaults when omitted. ``Settings.mount`` declares how the
        sensors sit (``"rigid"`` default, ``"soft"``): it chooses ``quat_rel_segments``.
    initial_quat_rel : (4,) array-like, optional
        ``q_S1_S2`` at sample 0, for ``method="6d"``.
    mag1, mag2 : (N, 3) arrays, optional
        Magnetometers (any unit), for ``method="9d"``.
    reference_quat_rel : (4,) array-like, optional
        A relative orientation ``q_S1_S2`` (w, x, y, z) that defines joint angle 0, e.g. the
        estimate at an instant when the joint was straight (``r.quat_rel[k]``). With
        ``dof=2``: the zero pose of the model, where α = β = 0 (it fixes the angle between
        the axes, ``docs/conventions.md``).
    dof : {1, 2}
        1 (default): a hinge. 2: a two-axis joint ``q_S1_S2 = R(axis1, α) ⊗ q_ref ⊗
        R(axis2, β)`` (``axis1`` fixed in S1, ``axis2`` in S2, both required): the same flow
        with the 2-DoF constraint (:mod:`magfree.stages.two_axis`); the result adds
        ``joint_angles`` ``(N, 2)``, ``quat_middle`` ``(N, 4)``, ``joint_angle`` is α and
        ``residual`` the signed residual γ. Causally the output is NaN until the global
        search for δ has decided (a warning says when).

    Returns
    -------
    TrackResult

    Raises
    ------
    ValueError
        For input that cannot be tracked; the message names the argument and the problem
        (``axis1/axis2: hinge axes not identifiable from the motion (...)`` for axes the motion
        does not show, or a pair of sensors that does not move like the two sides of a hinge;
        a dead sensor: :mod:`magfree.inputs.plausibility`; both sensors holding the same
        data, or, with the axes given, files out of sync or not one hinge at all:
        :mod:`magfree.inputs.pairing`;
        the accelerometer's axes turned against the gyroscope's; a ``rate`` the gyroscopes
        and accelerometers contradict, e.g. ×2: :mod:`magfree.inputs.timescale`). ``dof=2``:
        without axes, with axes within 10° of parallel (a hinge), or when the motion leaves
        δ ambiguous everywhere (``heading offset: heading offset ambiguous ...``).

    Warns
    -----
    MagfreeWarning
        For what the user should know while tracking went on: input that looks like deg/s,
        g or mg, samples beyond full scale or isolated glitches taken as dropouts
        (:mod:`magfree.inputs.plausibility`), dropouts bridged or not, saturated sensors, phases
        where δ was not observable. Each message is also in ``TrackResult.warnings``. To
        silence them:
        ``warnings.simplefilter("ignore", magfree.MagfreeWarning)``; to make them errors:
        ``"error"``.

    Notes
    -----
    The joint angle's zero. The angle is the first angle α of ``q_H1_H2 = R_x(α) ⊗ R_y(β) ⊗
    R_z(γ)``, where the hinge frames H1, H2 are S1 and S2 each turned by the smallest rotation
    that takes its x axis onto ``axis1`` (resp. ``axis2``). Without ``reference_quat_rel``,
    α = 0 in the pose where these two hinge frames coincide; when ``axis1 == axis2`` that is
    the pose in which the two sensor frames are parallel (``q_S1_S2`` = identity). This zero
    depends on how the sensors sit on the segments, so it is rarely "joint straight": to count
    the angle from a pose of your choice, pass that pose as ``reference_quat_rel`` (the angle
    is then ``α − α_ref``, wrapped to (-π, π]). The CLI does this with ``--zero-at SECONDS``
    (the estimated pose at that time) or ``--zero-quat w,x,y,z``. Conventions in
    ``docs/conventions.md``.

    Examples
    --------
    >>> import magfree
    >>> from magfree.sim.simulate import simulate_hinge
    >>> rec = simulate_hinge(duration=20.0, seed=1)
    >>> r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate,
    ...                   axis1=rec.axis1, axis2=rec.axis2)
    >>> r.quat_rel.shape, r.joint_angle.shape
    ((2000, 4), (2000,))
    >>> r.axes.method  # given axes are echoed
    'given'

    Axes estimated from the motion, and the angle counted from the pose at 5 s:

    >>> r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)  # doctest: +SKIP
    >>> r.axes.axis1, r.axes.certainty  # doctest: +SKIP
    >>> k = int(5.0 * rec.rate)
    >>> r0 = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1,
    ...                    rec.axis2, reference_quat_rel=r.quat_rel[k])
    >>> abs(float(r0.joint_angle[k])) < 1e-9
    True

    A two-axis joint (a simulated universal joint), its two angles and the middle frame:

    >>> u = simulate_hinge(duration=20.0, seed=1, dof=2)
    >>> r2 = magfree.track(u.gyr1, u.acc1, u.gyr2, u.acc2, u.rate, axis1=u.axis1,
    ...                    axis2=u.axis2, dof=2, reference_quat_rel=u.quat_rel_zero)
    >>> r2.joint_angles.shape, r2.quat_middle.shape
    ((2000, 2), (2000, 4))
    >>> bool(np.degrees(abs(r2.joint_angles - u.joint_angles)[500:]).mean() < 1.0)
    True
    """
    settings = settings or Settings()
    if method not in ("kc", "6d", "9d"):
        raise ValueError(f"method: must be 'kc', '6d' or '9d', got {method!r}")
    rate = validate.rate(rate)
    arrays = {
        "gyr1": validate.vectors(gyr1, "gyr1", "rad/s", allow_nan=True),
        "acc1": validate.vectors(acc1, "acc1", "m/s²", allow_nan=True),
        "gyr2": validate.vectors(gyr2, "gyr2", "rad/s", allow_nan=True),
        "acc2": validate.vectors(acc2, "acc2", "m/s²", allow_nan=True),
    }
    if method == "9d":
        if mag1 is None or mag2 is None:
            raise ValueError("method='9d': needs mag1 and mag2")
        arrays["mag1"] = validate.vectors(mag1, "mag1", allow_nan=True)
        arrays["mag2"] = validate.vectors(mag2, "mag2", allow_nan=True)
    validate.same_length(arrays)
    if (axis1 is None) != (axis2 is None):
        raise ValueError("axis1/axis2: give both axes, or neither to estimate them")
    j1 = j2 = None
    if axis1 is not None:
        j1 = validate.unit_axis(axis1, "axis1")
        j2 = validate.unit_axis(axis2, "axis2")

    ref = (
        None
        if reference_quat_rel is None
        else validate.quaternion(reference_quat_rel, "reference_quat_rel")
    )
    two = two_axis_joint(dof, j1, j2, ref)  # refuses parallel axes before any work
    q0 = None
    if method == "6d":
        if initial_quat_rel is None:
            raise ValueError("method='6d': needs initial_quat_rel, q_S1_S2 at sample 0")
        q0 = validate.quaternion(initial_quat_rel, "initial_quat_rel")
    screened = notes.screen(arrays, rate, settings)
    if settings.check_units:  # the same data twice, files out of sync (inputs.pairing)
        four = (arrays["gyr1"], arrays["acc1"], arrays["gyr2"], arrays["acc2"])
        try:
            # the rate first: each sensor's gyroscope must turn gravity as its accelerometer
            # shows (inputs.timescale); a file at another rate would look like no hinge below
            timescale.check_rate(*four, rate)
            pairing.check_pair(*four, rate, j1, j2, dof=dof)
        except ValueError as exc:  # the notes of the screening above would be lost: told too
            also = f" (the input checks also noted: {'; '.join(screened)})" if screened else ""
            raise ValueError(f"{exc}{also}") from None
    if method == "kc" and causal:
        # the causal flow is the streaming tracker run on the whole recording
        return track_causal(arrays, rate, j1, j2, settings, ref, screened, dof)

    n = len(arrays["gyr1"])
    found = screened + notes.input_notes(arrays, rate)
    kinds = ("gyr", "acc", "mag") if method == "9d" else ("gyr", "acc")
    plans = {
        i: dropouts.plan_offline([arrays[f"{k}{i}"] for k in kinds], rate, settings.max_bridge_gap)
        for i in (1, 2)
    }
    found += [dropouts.describe(f"sensor {i}", plans[i].gaps, rate, causal=False) for i in (1, 2)]
    fused = {
        i: _fuse_segments(arrays, i, plans[i], rate, causal, settings, method == "9d")
        for i in (1, 2)
    }
    (q1, rest1), (q2, rest2) = fused[1], fused[2]
    refinement = None
    zero = ref  # the pose at which the joint angle is 0 (None: where the hinge frames coincide)
    if j1 is None:
        axes = estimate_axes(arrays, q1, q2, rate, settings)
        j1, j2 = axes.axis1, axes.axis2
    else:
        axes = given_axes(j1, j2)
        if two is None and method == "kc":
            refinement = refine_hinge_axes(arrays, q1, q2, rate, j1, j2, settings)
            found.append(refinement.message())
            if refinement.refined:  # the angle about the refined axes, from the user's zero
                zero = axes_refine.zero_pose(j1, j2) if ref is None else ref
                j1, j2 = refinement.axis1, refinement.axis2
    rest = rest1 & rest2
    # the constraint of these axes, for δ and the outputs
    model: Hinge | TwoAxisJoint = Hinge(j1, j2) if two is None else two
    starts: list[HeadingStart] = []
    delta = np.full(n, np.nan)
    var = np.full(n, np.nan)
    observability = np.full(n, np.nan)
    params = settings.heading_params(rate)
    segments = _joint_segments(q1, q2, plans)
    measured: list[h2.MeasuredSegment] = []
    angle = None
    if two is not None:
        if method == "kc":
            measured = [
                h2.measure_segment(q1[a:b], q2[a:b], two, params, rest[a:b]) for a, b in segments
            ]
        two, angle = choose_axes_angle(two, measured, params, settings)
        if angle.contradicted:
            raise ValueError(angle.refusal())
        model = two
        found.append(angle.message())

    def track_heading() -> None:
        for i, (a, b) in enumerate(segments):
            _segment_heading(i, a, b)

    def _segment_heading(i: int, a: int, b: int) -> None:
        if method == "9d":
            delta[a:b] = 0.0
        elif method == "6d":
            if a == 0 and q0 is not None:  # the known pose holds until the fusion starts anew
                delta[a:b] = fusion.initial_heading_offset(q1[0], q2[0], q0)
        else:
            seg = measured[i] if measured else None
            d, v, obs, start = _heading(model, q1[a:b], q2[a:b], params, rest[a:b], seg)
            delta[a:b], var[a:b], observability[a:b] = d, v, obs
            if start is not None:
                starts.append(start)

    track_heading()
    if two is not None and method == "kc" and settings.axes_refine:
        # the given axes refined on the track (stages.two_axis_refine); tracked again if used
        first = angle
        refinement, new, angle = refine_given_two_axes(
            q1, q2, delta, rate, two, params, settings, angle, segments
        )
        found.append(refinement.message())
        if new is not None:
            if angle is not first:  # the refined angle replaces the first estimate's words
                found.remove(first.message())
                found.append(angle.message())
            model = two = new
            measured[:] = [
                h2.measure_segment(q1[a:b], q2[a:b], two, params, rest[a:b]) for a, b in segments
            ]
            starts.clear()
            track_heading()
    if method == "kc" and two is not None:
        found += notes.heading_starts(starts, delta, rate, causal)
    q_rel = model.relative_orientation(q1, q2, np.nan_to_num(delta))  # eq. (1)
    q_rel[np.isnan(delta)] = np.nan
    # one sign, the trackers' rule: the first finite row with w ≥ 0, every later run of finite
    # rows continuing the last finite row before it (across dropouts and unobservable gaps)
    q_rel = SignContinuity().chunk(q_rel)
    rating = heading.rating_from_variance(var, params) if method == "kc" else np.full(n, np.nan)
    if method == "kc":
        found.append(
            quality.describe_phases(
                quality.unobservable_phases(
                    rating, observability, rest, rate, vertical=model.vertical_reason
                )
            )
        )
    limit = notes.fit_limit(settings, dof)
    result = _result(
        q_rel, delta, rating, var, q1, q2, model, rate, method, causal, zero, found, axes, limit
    )
    result = dataclasses.replace(result, axes_angle=angle, axes_refinement=refinement)
    # the declared mounting chooses TrackResult.quat_rel_segments (Settings.mount)
    return result if settings.mount == "rigid" else dataclasses.replace(result, mount="soft")


def _heading(
    model: Hinge | TwoAxisJoint,
    q1: FloatArray,
    q2: FloatArray,
    params: HeadingParams,
    rest: NDArray[np.bool_],
    measured: h2.MeasuredSegment | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, HeadingStart | None]:
    """Offline δ, its variance, the observability ``(n,)`` and the 2-DoF start of one joint
    segment (``measured``: its 2-DoF measurements, when made already)."""
    if isinstance(model, Hinge):
        est = estimate_heading(q1, q2, model, params, rest)
        return est.delta, est.variance, est.observability, None
    if measured is None:
        measured = h2.measure_segment(q1, q2, model, params, rest)
    est2 = h2.track_segment(measured, model, params)
    return est2.delta, est2.variance, est2.observability, est2.start


def _fuse_segments(
    arrays: dict[str, FloatArray],
    i: int,
    plan: dropouts.GapPlan,
    rate: float,
    causal: bool,
    settings: Settings,
    nine_d: bool,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Orientation and rest flags of sensor ``i``, fused segment by segment between long gaps."""
    gyr = dropouts.interpolate(arrays[f"gyr{i}"], plan)
    acc = dropouts.interpolate(arrays[f"acc{i}"], plan)
    mag = dropouts.interpolate(arrays[f"mag{i}"], plan) if nine_d else None
    f = fusion.fuse(gyr, acc, rate, causal, settings.fusion, mag, segments=plan.segments)
    return f.quat, f.rest


def _joint_segments(
    q1: FloatArray, q2: FloatArray, plans: dict[int, dropouts.GapPlan]
) -> list[tuple[int, int]]:
    """Runs where both orientations exist, split where either sensor's fusion starts anew."""
    valid = np.isfinite(q1[:, 0]) & np.isfinite(q2[:, 0])
    cuts = sorted({a for p in plans.values() for a, _ in p.segments})
    starts, stops = dropouts.runs(valid)
    out = []
    for a, b in zip(starts.tolist(), stops.tolist(), strict=True):
        inner = [c for c in cuts if a < c < b]
        edges = [a, *inner, b]
        out += list(itertools.pairwise(edges))
    return out


def _result(
    q_rel: FloatArray,
    delta: FloatArray,
    rating: FloatArray,
    var: FloatArray,
    q1: FloatArray,
    q2: FloatArray,
    model: Hinge | TwoAxisJoint,
    rate: float,
    method: str,
    causal: bool,
    ref: FloatArray | None,
    found: list[str],
    axes: HingeAxes | None,
    fit_limit: float,
) -> TrackResult:
    outputs = model.track_outputs(q_rel, ref)  # joint angle(s), residual (and the middle frame)
    given = method == "kc" and axes is not None and axes.method == "given"
    fit = notes.axes_fit(np.abs(outputs["residual"]), given, fit_limit, model.axes_name)
    messages = notes.issue([*found, fit])
    return TrackResult(
        quat_rel=q_rel,
        heading_offset=delta,
        rating=rating,
        heading_std=np.sqrt(var),
        **outputs,
        quat1=q1,
        quat2=q2,
        axis1=model.axis1,
        axis2=model.axis2,
        rate=rate,
        method=method,
        causal=bool(causal),
        warnings=messages,
        axes=axes,
        reference_quat_rel=ref,
    )
