"""The sign pairing of estimated hinge axes: which of ``(j1, j2)`` and ``(j1, −j2)`` is the hinge.

The cost (A1) of ``axes.py`` is invariant to flipping both axes (the same hinge). Flipping one
of them is a different hinge; while the axis leaves the horizontal, (A1) tells them apart by the
vertical components. When the axis stays (near) horizontal — robots, a limb swinging in a plane —
the flipped pair with ``δ + π`` fits the orientations as well as the truth (the mirrored pose,
segment 2 turned by π about the vertical), and so does any other quantity computed from the 6D
orientations alone. Three pieces of evidence are weighed here, each per chunk or per second:

- **inclination**: flipping ``j2`` adds ``4 Σ a_z b_z`` to the cost (A1); valid where the axis
  is inclined by clearly more than the orientations' inclination error;
- **gyroscopes**: for a hinge, ``ω2 − ω1`` (in E1) lies along the axis ``a``, so its component
  along any direction ``c × a`` vanishes, with ``c`` a direction both reference frames share:
  the vertical. In the sensor frames, with ``v_k`` the vertical in S_k and ``n_k = v_k × j_k``,

      ω1 · n1 = ω2 · n2                                                          (S1)

  for the pairing that ``q_S1_S2`` maps onto each other; the flipped pairing gives
  ``ω1·n1 = −ω2·n2``. Both sides are the rate at which the axis leaves the horizontal. (S1) needs
  no heading and no axis inclination, only that the axis *moves* out of the horizontal plane; a
  common tilt error of the two filters cancels. Constant gyroscope biases are removed by taking
  ``ω·n`` relative to its chunk mean;
- **accelerometers**: the joint-centre constraint (A2) of ``axes.py`` (Seel et al. 2012): the
  pairing whose least-squares fit leaves the clearly smaller residual. Flipping the pairing turns
  the horizontal specific force of sensor 2 by π, so (A2) sees it only through horizontal
  accelerations; an inclination error ε of the orientations adds ``g·ε`` to them. In slow motion
  (robots) that error dominates and (A2) is confidently wrong as often as right, so it counts
  only where the RMS horizontal specific force is at least ``sign_acc_min_ratio`` times
  ``g·ε`` (ε: the slow residual of (A1) or the tilt error below, the larger).

The inclination and the gyroscopes judge the pairing through the estimated axes, and where the
axis barely leaves the horizontal an axis error of a degree fakes as much evidence as the
motion gives. Online (causal VQF) orientations are ~1° off in inclination for tens of seconds
while the filters' gyroscope bias estimates settle (offline ~0.1°), and the axes fitted to them
inherit that error: evidence summed over seconds is then consistent, with a large t-statistic,
and wrong (issue 13: 12 of 100 simulated robot-like recordings converged online with the wrong
pairing, at t up to 15). So each of the two is also weighed against what the uncertainty of the
axes could fake (first order in the axes' tangent coordinates):

- the inclination evidence ``mean(a_z b_z)`` against the full covariance of the axes
  (as for ``axis_std_deg``), which must leave it ``sign_min_t`` standard deviations from zero;
- the gyroscope t-statistic is at most ``Σ p1 p2`` over the standard deviation that an axis
  error caused by the tilt error (the floor part of that covariance with ε = the tilt error)
  gives it;
- the accelerometers' gate uses the tilt error too.

The *tilt error* is measured, not assumed: per sensor the RMS of the ~1 s means of
``acc/|acc| − v`` (along the axis where the axes are concerned), the orientations' slow
disagreement with the accelerometers, which in slow motion is their inclination error.

A source is *decisive* when its evidence is consistent over the chunks (t-statistic at least
``sign_min_t``, at least three units). The pairing is decided only when some source is decisive
and no source points the other way with a t-statistic beyond ``sign_conflict_t``; a decision by
the accelerometers alone, which slow motion and inclination errors can fool, also needs the
gyroscopes not to lean the other way. Anything else is ``"undecided"``, and the axes are then not
identifiable: never a confident wrong pairing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ._steps import Stepwise

if TYPE_CHECKING:
    from .axes_problem import _Linearization, _Problem
    from .axis_settings import AxisSettings

FloatArray = NDArray[np.float64]

_MIN_UNITS = 3  # least chunks (or seconds) behind a t-statistic that decides
_SAYS = {
    "inclination": "axis inclination",
    "gyroscope": "gyroscopes",
    "acceleration": "accelerometers",
}


@dataclass(frozen=True)
class SignDecision:
    """Outcome of :class:`SignSteps`.

    Attributes
    ----------
    source : str
        ``"inclination"``, ``"gyroscope"``, ``"acceleration"`` (the deciding evidence, several
        joined by ``+`` when they agree) or ``"undecided"``.
    margin : float
        t-statistic of the deciding evidence (0 when undecided).
    axes : tuple of two (3,) arrays
        The pairing chosen (``(j1, j2)`` given, or the flipped solution).
    flip_axis_angle_deg : float
        Angle between the lines of the flipped solution and those of ``(j1, j2)``, deg; NaN when
        it was not computed or ran back to this hinge.
    evidence : dict of str to float
        t-statistic of each source for the pairing chosen (positive: for it), NaN when a
        source could not be evaluated.
    why : str
        Why the pairing is undecided (empty when decided).
    """

    source: str
    margin: float
    axes: tuple[FloatArray, FloatArray]
    flip_axis_angle_deg: float
    evidence: dict[str, float] = field(default_factory=dict)
    why: str = ""


class SignSteps(Stepwise[SignDecision]):
    """The sign pairing at the best solution ``lin`` of (A1), in steps of one pass over the
    samples; its result: a :class:`SignDecision`.

    ``lin.j1``, ``lin.j2`` is the pairing with the least cost (A1) (so its inclination evidence
    is never negative); the flipped solution is refined from ``(j1, −j2)`` when the inclination
    does not decide on its own, and the accelerometers compare the two.
    """

    def __init__(self, prob: _Problem, lin: _Linearization, s: AxisSettings) -> None:
        super().__init__()
        self._prob, self._lin, self._s = prob, lin, s

    def start(self) -> bool:
        prob, lin, s = self._prob, self._lin, self._s
        j1, j2 = lin.j1, lin.j2
        # --- inclination: the cost (A1) of the flipped pairing --------------------------------
        self._units = units = _unit_starts(prob)
        d_inc = 4.0 * np.add.reduceat(lin.a[:, 2] * lin.b[:, 2], units)
        inclination = math.degrees(
            math.asin(min(1.0, math.sqrt(max(d_inc.sum(), 0.0) / (4.0 * prob.m))))
        )
        needed = max(s.sign_inclination_deg, 2.0 * math.degrees(lin.slow_residual))
        self._t_inc = t_inc = t_statistic(d_inc)
        # … and beyond what the uncertainty of the axes could fake
        self._inc_ok = inclination >= needed and decisive(d_inc, t_inc, s)
        self._inc_note = "the axis stays (near) horizontal"
        if self._inc_ok:
            z_inc = inclination_z(prob, lin, s)
            if z_inc < s.sign_min_t:
                self._inc_ok = False
                self._inc_note = (
                    f"the axis inclination found ({inclination:.1f}°) is within what the "
                    f"uncertainty of the axes can fake (z {z_inc:.1f}, {s.sign_min_t:g} needed)"
                )
        # --- gyroscopes: (S1) -----------------------------------------------------------------
        self._d_gyr = gyro_evidence(prob, j1, j2)
        self._t_gyr = t_statistic(self._d_gyr) if len(self._d_gyr) else math.nan
        # the t over seconds, at most the evidence over what the orientations' slow tilt error
        # can fake through the axes: that error lasts for tens of seconds online
        z_gyr = gyro_z(prob, lin, tilt_error(prob, (j1, j2)))
        if math.isfinite(self._t_gyr) and abs(z_gyr) < abs(self._t_gyr):
            self._t_gyr = math.copysign(abs(z_gyr), self._t_gyr)
        self._evidence = {
            "inclination": t_inc if inclination >= needed else 0.0,
            "gyroscope": self._t_gyr,
        }
        return self.pause(self._inclination_alone)

    def _inclination_alone(self) -> bool:
        j1, j2, s = self._lin.j1, self._lin.j2, self._s
        if self._inc_ok and not _against(self._t_gyr, s):
            src = "inclination+gyroscope" if _for(self._d_gyr, self._t_gyr, s) else "inclination"
            return self.finish(SignDecision(src, self._t_inc, (j1, j2), math.nan, self._evidence))
        # --- the flipped solution and the accelerometers: (A2) --------------------------------
        return self.call(self._prob.refine(j1, -j2, s.max_iterations), self._flipped)

    def _flipped(self, refined: tuple[FloatArray, FloatArray, float]) -> bool:
        j1, j2 = self._lin.j1, self._lin.j2
        k1, k2, _ = refined
        if k1 @ j1 > 0.0 > k2 @ j2 or k1 @ j1 < 0.0 < k2 @ j2:
            flip_angle = max(angle_deg(j1, k1, signed=False), angle_deg(j2, k2, signed=False))
        else:
            k1, k2, flip_angle = j1, -j2, math.nan
        self._flip = k1, k2, flip_angle
        self._e_best = np.add.reduceat(self._prob.joint_centre_residuals(j1, j2), self._units)
        return self.pause(self._flip_residuals)

    def _flip_residuals(self) -> bool:
        k1, k2, _ = self._flip
        self._e_flip = np.add.reduceat(self._prob.joint_centre_residuals(k1, k2), self._units)
        return self.pause(self._decide)

    def _decide(self) -> bool:
        k1, k2, flip_angle = self._flip
        return self.finish(
            _weigh(
                self._prob,
                self._lin,
                self._s,
                self._units,
                self._e_best,
                self._e_flip,
                (k1, k2),
                flip_angle,
                (self._inc_ok, self._inc_note),
                self._t_inc,
                self._d_gyr,
                self._t_gyr,
                self._evidence,
            )
        )


def _weigh(
    prob: _Problem,
    lin: _Linearization,
    s: AxisSettings,
    units: NDArray[np.intp],
    e_best: FloatArray,
    e_flip: FloatArray,
    flipped: tuple[FloatArray, FloatArray],
    flip_angle: float,
    inclination: tuple[bool, str],
    t_inc: float,
    d_gyr: FloatArray,
    t_gyr: float,
    evidence: dict[str, float],
) -> SignDecision:
    """The decision from every source's evidence (``e_best``, ``e_flip``: the joint-centre
    residuals per unit of the best and the flipped solution ``flipped``; ``inclination``:
    whether the inclination decides, and what to say about it when nothing does)."""
    j1, j2 = lin.j1, lin.j2
    k1, k2 = flipped
    lengths = np.diff(np.append(units, prob.m))
    d_acc = (e_flip - e_best) / lengths  # positive: for (j1, j2)
    total = max(float(e_best.sum()), float(e_flip.sum()), 1e-12)
    reduction = abs(float((e_flip - e_best).sum())) / total
    t_acc = t_statistic(d_acc)
    evidence["acceleration"] = t_acc
    acc_side = 1.0 if d_acc.sum() > 0 else -1.0
    # the accelerometers see the pairing through horizontal accelerations; the inclination
    # error of the orientations (the slow residual) times g fakes them
    horizontal, fake = acceleration_power(prob, lin, s)
    acc_valid = horizontal >= s.sign_acc_min_ratio * fake
    if not acc_valid:
        evidence["acceleration"] = math.nan
        t_acc = math.nan
    acc_ok = (
        acc_valid
        and reduction >= s.sign_min_reduction
        and decisive(acc_side * d_acc, abs(t_acc), s)
    )
    gyr_side = 0.0 if not math.isfinite(t_gyr) else math.copysign(1.0, t_gyr)
    gyr_ok = _for(gyr_side * d_gyr, abs(t_gyr), s)
    votes = []  # (side, t, name) of the decisive sources: +1 for (j1, j2), −1 for the flip
    if inclination[0]:
        votes.append((1.0, t_inc, "inclination"))
    if gyr_ok:
        votes.append((gyr_side, abs(t_gyr), "gyroscope"))
    if acc_ok:
        votes.append((acc_side, abs(t_acc), "acceleration"))
    sides = {v[0] for v in votes}
    against = [  # sources leaning clearly against a side, decisive or not
        name
        for name, t in (("gyroscope", t_gyr), ("acceleration", t_acc), ("inclination", t_inc))
        if math.isfinite(t) and abs(t) >= s.sign_conflict_t
    ]
    why = ""
    if not votes:
        acc_note = (
            f"t {_fmt(t_acc)}"
            if acc_valid
            else f"horizontal acceleration {horizontal:.2f} m/s² against {fake:.2f} m/s² of "
            "inclination error"
        )
        why = (
            f"the relative sign of the axes is undecided: {inclination[1]} and "
            f"neither the gyroscopes (t {_fmt(t_gyr)}, {s.sign_min_t:g} needed) nor the "
            f"accelerometers ({acc_note}) tell the mirrored solution apart"
        )
    elif len(sides) > 1:
        why = "the relative sign of the axes is undecided: " + ", ".join(
            f"the {_SAYS[n]} say {'as estimated' if sd > 0 else 'flipped'} (t {t:.1f})"
            for sd, t, n in votes
        )
    else:
        side = votes[0][0]
        contra = [n for n in against if evidence[n] * side < 0]
        # the accelerometers alone: the gyroscopes must not lean the other way
        if [v[2] for v in votes] == ["acceleration"] and math.isfinite(t_gyr) and t_gyr * side < 0:
            contra.append("gyroscope")
        if contra:
            others = " and the ".join(_SAYS[n] for n in sorted(set(contra)))
            why = (
                f"the relative sign of the axes is undecided: the {_SAYS[votes[0][2]]} decide "
                f"(t {votes[0][1]:.1f}) but the {others} disagree"
            )
    if why:
        return SignDecision("undecided", 0.0, (j1, j2), flip_angle, evidence, why)
    side = votes[0][0]
    axes = (j1, j2) if side > 0 else (k1, k2)
    chosen = {n: (e if side > 0 else -e) for n, e in evidence.items()}
    src = "+".join(v[2] for v in votes)
    return SignDecision(src, max(v[1] for v in votes), axes, flip_angle, chosen)


def inclination_z(prob: _Problem, lin: _Linearization, s: AxisSettings) -> float:
    """The inclination evidence ``mean(a_z b_z)`` over the standard deviation that the
    uncertainty of the axes gives it (covariance as for ``axis_std_deg``); 0 when singular.

    ``a_z b_z`` changes to first order with the axes: ``∂a_z/∂u1 = v1ᵀ B1``,
    ``∂b_z/∂u2 = v2ᵀ B2`` (``v_k``: the vertical in S_k). Where the axis stays (near) horizontal,
    the inclination an axis error of this size gives is as large as the evidence.
    """
    cov = prob.axis_covariance(lin, max(math.radians(s.model_error_deg), lin.slow_residual))
    if cov is None:
        return 0.0
    az, bz = lin.a[:, 2], lin.b[:, 2]
    grad = np.concatenate((bz @ (prob.R1[:, 2, :] @ lin.B1), az @ (prob.R2[:, 2, :] @ lin.B2)))
    grad /= prob.m
    return float(np.mean(az * bz)) / math.sqrt(max(float(grad @ cov @ grad), 1e-300))


def acceleration_power(prob: _Problem, lin: _Linearization, s: AxisSettings) -> tuple[float, float]:
    """``(horizontal, fake)``, m/s²: RMS of the horizontal specific force in E (what tells the
    pairings apart in (A2)) and ``g`` times the orientations' inclination error (the slow
    residual of (A1) or :func:`tilt_error`, the larger, at least ``model_error_deg``), which
    fakes it."""
    h1 = np.einsum("mij,mj->mi", prob.R1[:, :2, :], prob.acc1)
    h2 = np.einsum("mij,mj->mi", prob.R2[:, :2, :], prob.acc2)
    horizontal = math.sqrt(float(np.mean(np.sum(h1 * h1 + h2 * h2, axis=1))) / 2.0)
    g = float(np.median(np.linalg.norm(prob.acc1, axis=1)))
    fake = g * max(lin.slow_residual, math.radians(s.model_error_deg), tilt_error(prob))
    return horizontal, fake


def tilt_error(prob: _Problem, axes: tuple[FloatArray, FloatArray] | None = None) -> float:
    """How far the orientations' vertical strays from the accelerometers' slowly, rad.

    Per sensor the RMS over the ~1 s sub-blocks of the block mean of ``acc/|acc| − v_k`` (or,
    with ``axes``, of its component along ``j_k``); the larger of the two. In slow motion that
    is the inclination error of the orientations (online filters: ~1° while their gyroscope bias
    estimate settles, against ~0.1° offline); accelerations of the sensors add to it.
    """
    counts = np.diff(np.append(prob.sub_starts, prob.m))[:, None]
    out = 0.0
    for k, (R, acc) in enumerate(((prob.R1, prob.acc1), (prob.R2, prob.acc2))):
        d = acc / np.linalg.norm(acc, axis=1, keepdims=True) - R[:, 2, :]
        slow = np.add.reduceat(d, prob.sub_starts, axis=0) / counts
        if axes is not None:
            slow = slow @ axes[k][:, None]
        out = max(out, math.sqrt(float(np.mean(np.sum(slow * slow, axis=1)))))
    return out


def gyro_z(prob: _Problem, lin: _Linearization, tilt: float) -> float:
    """The gyroscope evidence ``Σ p1 p2`` of (S1) over the standard deviation that an axis
    error caused by an inclination error ``tilt`` (rad, correlated over a chunk) gives it; 0
    when the information matrix is singular.

    ``p_k = (ω_k × v_k) · j_k`` (less its chunk mean) changes with the axes by
    ``(ω_k × v_k)ᵀ B_k``; the axis error is the floor part of the covariance of the axes with
    ``ε = tilt``. Where the axis barely leaves the horizontal, an axis error of a degree moves
    ``p_k`` as much as the motion does.
    """
    cov = prob.axis_covariance(lin, tilt, sandwich=False)
    if cov is None:
        return 0.0
    lengths = np.diff(np.append(prob.starts, prob.m))

    def centred(x: FloatArray) -> FloatArray:
        mean = prob.chunk_sum(x) / (lengths[:, None] if x.ndim == 2 else lengths)
        return x - np.repeat(mean, lengths, axis=0)

    c1 = np.cross(prob.gyr1, prob.R1[:, 2, :])
    c2 = np.cross(prob.gyr2, prob.R2[:, 2, :])
    p1, p2 = centred(c1 @ lin.j1), centred(c2 @ lin.j2)
    grad = np.concatenate((p2 @ centred(c1 @ lin.B1), p1 @ centred(c2 @ lin.B2)))
    return float(p1 @ p2) / math.sqrt(max(float(grad @ cov @ grad), 1e-300))


def gyro_evidence(prob: _Problem, j1: FloatArray, j2: FloatArray) -> FloatArray:
    """Evidence of (S1) for the pairing ``(j1, j2)`` per second of data: ``Σ p1 p2`` (rad²/s²).

    ``p_k = ω_k · (v_k × j_k)`` less its chunk mean (a constant gyroscope bias drops out),
    summed over sub-blocks of about 1 s within the chunks. Positive for the pairing that
    ``q_S1_S2`` maps onto each other, negative for the flipped one.
    """
    v1, v2 = prob.R1[:, 2, :], prob.R2[:, 2, :]
    p1 = np.einsum("mi,mi->m", prob.gyr1, np.cross(v1, j1))
    p2 = np.einsum("mi,mi->m", prob.gyr2, np.cross(v2, j2))
    lengths = np.diff(np.append(prob.starts, prob.m))
    p1 = p1 - np.repeat(prob.chunk_sum(p1) / lengths, lengths)
    p2 = p2 - np.repeat(prob.chunk_sum(p2) / lengths, lengths)
    return np.add.reduceat(p1 * p2, prob.sub_starts)


def _unit_starts(prob: _Problem) -> np.ndarray:
    """First sample of each unit of evidence: the chunks, or ~1 s sub-blocks while fewer than
    three chunks exist (a young online estimate)."""
    return prob.starts if prob.w >= _MIN_UNITS else prob.sub_starts


def _for(d: FloatArray, t: float, s: AxisSettings) -> bool:
    """Whether the gyroscope evidence ``d`` (signed towards a side) decides for that side."""
    return bool(len(d) >= _MIN_UNITS and math.isfinite(t) and t >= s.sign_min_t)


def _against(t: float, s: AxisSettings) -> bool:
    """Whether a t-statistic leans clearly against the pairing (beyond ``sign_conflict_t``)."""
    return math.isfinite(t) and t <= -s.sign_conflict_t


def decisive(d: FloatArray, t: float, s: AxisSettings) -> bool:
    """Whether per-chunk evidence ``d`` (positive: for) decides, consistently over the chunks.

    At least three chunks, and either the t-statistic ``t`` reaches ``sign_min_t`` or the chunks
    against carry at most 5 % of the evidence (the t-statistic alone fails when a few chunks of
    strong motion dominate).
    """
    if len(d) < _MIN_UNITS or not float(np.sum(d)) > 0:
        return False
    return t >= s.sign_min_t or float(np.sum(-d[d < 0])) <= 0.05 * float(np.sum(np.abs(d)))


def t_statistic(d: FloatArray) -> float:
    """``mean / (std / √W)`` of per-unit differences; ±inf for one unit or zero spread."""
    if len(d) < 2:
        return math.copysign(math.inf, float(d.sum())) if d.sum() != 0 else 0.0
    sd = float(np.std(d, ddof=1))
    mean = float(np.mean(d))
    if sd == 0.0:
        return math.copysign(math.inf, mean) if mean != 0 else 0.0
    return mean / (sd / math.sqrt(len(d)))


def angle_deg(u: FloatArray, v: FloatArray, signed: bool = True) -> float:
    """Angle between unit vectors, deg; with ``signed=False`` the angle between the lines."""
    c = float(np.clip(u @ v, -1.0, 1.0))
    return math.degrees(math.acos(c if signed else abs(c)))


def _fmt(t: float) -> str:
    return f"{t:.1f}" if math.isfinite(t) else "n/a"
