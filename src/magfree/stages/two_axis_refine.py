"""The given axes of a two-axis joint refined from the motion (offline), the hinge's twin.

The 2-DoF constraint per sample, written with the relative orientation ``R_k = R(q_S1_S2,k)``
(eq. (1) at the tracked δ, held within each group), is ``r_k = j1 · R_k j2 − c0 = 0``: ``j1`` in
S1, ``j2`` in S2, ``c0`` the cosine of the angle between them. Axes taken from CAD or
anatomical conventions are rarely exact, and δ turns to make wrong axes fit (DIODEM's
seg2–seg4: the real axes are off nominal beyond their angle). Here ``j1``, ``j2`` (two tangent
components each) and ``c0`` are fitted together with the δ track by Gauss-Newton, as the angle
alone is in :mod:`magfree.stages.two_axis_angle`:

- δ is one value per ``GROUP_SECONDS`` group with the tracker's random walk as prior; a change
  ``Δ`` of δ turns ``R_k j2`` about the vertical seen in S1, ``z1_k``:
  ``∂r/∂Δ = j1 · (z1_k × R_k j2)``; ``∂r/∂j1 = (R_k j2)ᵀ E1``, ``∂r/∂j2 = j1ᵀ R_k E2``
  (``E`` the tangent bases), ``∂r/∂c0 = −1``. The δ block is tridiagonal (solved banded), the
  five axis parameters by its Schur complement, whose inverse is their covariance (scaled by
  the residuals);
- identifiability: a turn of ``j1`` about the vertical in S1 is the same as a change of δ while
  S1 keeps its inclination (``a = q_E1_S1 j1`` turns about the vertical only), and so is a turn
  of ``j2`` about S2's vertical; only the sensors' changes of inclination separate them. The
  directions of the Schur complement whose standard deviation exceeds the accepted one are
  therefore held at the given axes (the step is taken in the identified subspace only, and
  :attr:`~magfree.stages.axes_refine.AxesRefinement.reason` names them when nothing is left);
- the four quarters of the recording are fitted again from the whole recording's estimate;
  their scatter (standard error of the mean) is added to the standard deviation, as for the
  hinge (:mod:`magfree.stages.axes_refine`), whose acceptance rules and result shape
  (:class:`~magfree.stages.axes_refine.AxesRefinement`) are used unchanged.

Causal tracking runs the same refinement at the online schedule's refresh instants on the
samples the online axis estimator keeps (:mod:`magfree.tracking.online_two_axis_refine`).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solveh_banded

from .. import quat
from ._threads import one_blas_thread
from .axes_refine import AGREE_STD, PARTS, AxesRefinement, quarter_scatter
from .axes_sign import angle_deg
from .heading_filter import HeadingParams

FloatArray = NDArray[np.float64]
T = TypeVar("T")

GROUP_SECONDS = 1.0  # δ is one value per group of this length, s
CLUSTER_GROUPS = 5  # groups per cluster of the sandwich covariance
SAMPLE_RATE = 20.0  # the samples are thinned to about this rate, Hz
ITERATIONS = 6
MIN_GROUPS = 8 * PARTS  # at least this many groups with data (s of motion)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross(a, b)`` along the last axis: its products and differences, without its
    overhead (the same bits)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def _groups(
    piece: NDArray[np.int64], group: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """``np.unique`` of the rows ``(piece, group)`` with ``return_inverse``, ``return_counts``:
    found from the runs when the rows are sorted (samples in time order), which they are."""
    rows = np.column_stack((piece, group))
    new = np.any(rows[1:] != rows[:-1], axis=1)
    dp, dg = np.diff(piece), np.diff(group)
    if len(rows) and np.all((dp > 0) | ((dp == 0) & (dg >= 0))):  # sorted rows
        first = np.flatnonzero(np.concatenate(([True], new)))
        inverse = np.cumsum(np.concatenate(([0], new)))
        return rows[first], inverse, np.diff(np.append(first, len(rows)))
    keys, inverse, counts = np.unique(rows, axis=0, return_inverse=True, return_counts=True)
    return keys, inverse.ravel(), counts


def _tangent(j: FloatArray) -> FloatArray:
    """``(3, 2)`` orthonormal basis of the plane normal to the unit ``j``."""
    e = np.eye(3)[int(np.argmin(np.abs(j)))]
    u = _cross(j, e)
    u /= np.linalg.norm(u)
    return np.column_stack((u, _cross(j, u)))


def _turn(j: FloatArray, e: FloatArray, step: FloatArray) -> FloatArray:
    v = j + e @ step
    return v / np.linalg.norm(v)


class _Data:
    """The thinned samples of one recording: ``R_k`` ``(K, 3, 3)``, ``z1_k`` ``(K, 3)``, each
    sample's group (its second, ``(K,)``), piece (the segment of the tracker, whose δ starts
    anew after a gap, ``(K,)``) and δ ``(K,)``."""

    def __init__(
        self,
        R: FloatArray,
        z1: FloatArray,
        group: NDArray[np.int64],
        piece: NDArray[np.int64],
        delta: FloatArray,
    ) -> None:
        self.R, self.z1, self.piece, self.delta = R, z1, piece, delta
        self.second = group
        keys, self.group, _ = _groups(piece, group)
        self.m = len(keys)
        # the tracked δ per group: the random walk's prior is on it plus the corrections
        n = np.bincount(self.group, minlength=self.m)
        self.base = np.bincount(self.group, delta, self.m) / np.maximum(n, 1)
        # the random walk links consecutive groups of one piece, its variance growing with
        # the seconds between them; none across pieces (δ starts anew there)
        same = keys[1:, 0] == keys[:-1, 0]
        self.link = np.where(same, 1.0 / np.maximum(np.diff(keys[:, 1]), 1), 0.0)

    def part(self, keep: NDArray[np.bool_]) -> _Data:
        return _Data(
            self.R[keep], self.z1[keep], self.second[keep], self.piece[keep], self.delta[keep]
        )


def _fit(
    data: _Data,
    j1: FloatArray,
    j2: FloatArray,
    c0: float,
    q_group: float,
    info: float,
    max_std_deg: float,
    fix_c0: bool = False,
) -> tuple[FloatArray, FloatArray, float, FloatArray, FloatArray, int]:
    """Gauss-Newton on the δ corrections and ``(j1, j2, c0)`` (module docstring; ``c0`` held
    when ``fix_c0``): the axes, ``c0``, each axis' standard deviation (deg, ``(2,)``), the 5×5
    covariance and the number of directions held for want of information."""
    m = data.m
    x = np.zeros(m)  # δ corrections per group
    cov = np.full((5, 5), np.inf)
    held = 5
    z, R, group = data.z1, data.R, data.group
    R_rows = R.reshape(-1, 3)
    cluster = group // CLUSTER_GROUPS
    for _ in range(ITERATIONS):
        E1, E2 = _tangent(j1), _tangent(j2)
        c, s = np.cos(x)[group], np.sin(x)[group]
        v0 = (R_rows @ j2).reshape(-1, 3)  # j2 in S1 at the tracked δ
        # v = R(z1, x) v0 (Rodrigues), its derivative z1 × v
        zx = _cross(z, v0)
        zv = np.sum(z * v0, axis=1)
        v = c[:, None] * v0 + s[:, None] * zx + (1 - c)[:, None] * zv[:, None] * z
        r = v @ j1 - c0
        jd = _cross(z, v) @ j1
        # ∂v/∂j2 = R(z1, x) R_k E2, so ∂r/∂j2 = j1ᵀ R(z1, x) R_k E2 = (R_kᵀ y)ᵀ E2 with
        # y = R(z1, −x) j1 (Rodrigues again: one vector per sample, not the two of E2)
        zj = np.broadcast_to(z @ j1, c.shape)
        y = c[:, None] * j1 - s[:, None] * _cross(z, j1) + ((1 - c) * zj)[:, None] * z
        w = y[:, :1] * R[:, 0] + y[:, 1:2] * R[:, 1] + y[:, 2:] * R[:, 2]  # R_kᵀ y
        jt = np.column_stack((v @ E1, w @ E2, -np.ones(len(r))))
        if fix_c0:  # no information on c0: its direction is held
            jt[:, 4] = 0.0
        # normal equations: δ block tridiagonal (data + random walk), cross block, axes block
        ijd = info * jd
        cols = jt.T.copy()  # the columns, contiguous
        hd = np.bincount(group, ijd * jd, m) + 1e-9
        gd = np.bincount(group, ijd * r, m)
        B = np.stack([np.bincount(group, ijd * cols[i], m) for i in range(5)], axis=1)
        H = info * jt.T @ jt
        gt = info * jt.T @ r
        dx = np.diff(data.base + x)
        rw = data.link / q_group  # the random walk's information between groups
        gd[:-1] -= dx * rw
        gd[1:] += dx * rw
        diag = hd.copy()
        diag[:-1] += rw
        diag[1:] += rw
        K = np.zeros((2, m))
        K[0, 1:] = -rw
        K[1] = diag
        sol = solveh_banded(K, np.column_stack((gd, B)))
        u, W = sol[:, 0], sol[:, 1:]
        S = H - B.T @ W
        rhs = gt - B.T @ u
        # σ² from the residuals (at least the nominal one): the covariance of the axes
        dof_res = max(len(r) - m - 5, 1)
        scale = float(info * r @ r) / dof_res
        lam, V = np.linalg.eigh(S)
        std_dir = np.sqrt(scale / np.maximum(lam, 1e-300))
        ok = std_dir <= math.radians(max_std_deg)
        held = int(np.sum(~ok))
        inv = (V[:, ok] / lam[ok]) @ V[:, ok].T  # the identified subspace's inverse
        # the covariance clustered by CLUSTER_SECONDS (sandwich): residuals of soft tissue or
        # play are correlated over seconds, which the per-sample σ² does not see
        proj = cols - jd * W[group].T  # the axes' Jacobian with δ profiled out, by column
        score = np.stack([np.bincount(cluster, info * proj[i] * r) for i in range(5)], axis=1)
        cov = np.maximum(scale, 1e-12) * inv
        cov = cov + inv @ (score.T @ score) @ inv
        step = -inv @ rhs
        x = x - (u + W @ step)
        j1, j2, c0 = _turn(j1, E1, step[:2]), _turn(j2, E2, step[2:4]), c0 + step[4]
        if np.max(np.abs(step)) < 1e-6:
            break
    std = np.degrees(np.sqrt([np.trace(cov[:2, :2]), np.trace(cov[2:4, 2:4])]))
    return j1, j2, float(c0), std, cov, held


def refine_two_axes(*args: Any, **kwargs: Any) -> tuple[AxesRefinement, float, float]:
    """:func:`refine_two_axes_steps` run to its end (the offline refinement; its parameters)."""
    return run_steps(refine_two_axes_steps(*args, **kwargs))


def run_steps(steps: Generator[None, None, T]) -> T:
    """The value of a generator of steps run to its end, on one BLAS thread (its small
    products: BLAS threads would only spin, :mod:`magfree.stages._threads`)."""
    with one_blas_thread():
        while True:
            try:
                next(steps)
            except StopIteration as stop:
                return stop.value  # type: ignore[no-any-return]


def refine_two_axes_steps(
    q_E1_S1: FloatArray,
    q_E2_S2: FloatArray,
    delta: FloatArray,
    rate: float,
    axis1: FloatArray,
    axis2: FloatArray,
    c0: float,
    params: HeadingParams,
    max_std_deg: float,
    max_change_deg: float,
    fix_angle: bool = False,
    segments: list[tuple[int, int]] | None = None,
) -> Generator[None, None, tuple[AxesRefinement, float, float]]:
    """The given axes of a two-axis joint refined on a tracked recording (module docstring),
    in steps: a generator that pauses after the whole recording's fit and after each
    quarter's, whose value is the result (:func:`refine_two_axes` runs it; the online
    tracker steps it).

    Parameters
    ----------
    q_E1_S1, q_E2_S2 : (N, 4) arrays
        The 6D orientations (NaN rows ignored).
    delta : (N,) array
        The heading offset δ tracked with the given axes, rad (NaN where not tracked); held
        constant within each ``GROUP_SECONDS`` group (its mean) as the fit's start.
    rate : float
        Sampling rate, Hz.
    axis1, axis2 : (3,) arrays
        The given unit axes, ``axis1`` in S1, ``axis2`` in S2.
    c0 : float
        The cosine of the angle between them the tracker used.
    params : HeadingParams
        The tracker's heading parameters (random walk and information per sample).
    max_std_deg, max_change_deg : float
        The acceptance limits of :mod:`magfree.stages.axes_refine`.
    fix_angle : bool
        Keep ``c0`` (the user gave the angle between the axes); only the directions move.
    segments : list of (start, stop), optional
        The tracker's segments (sample ranges; δ starts anew in each): the random walk does
        not link them. One segment when omitted.

    Returns
    -------
    AxesRefinement, float, float
        The verdict, ``c0`` to track the refined axes with (the given ``c0`` when kept) and
        the standard deviation of its angle, deg (from the fit; 0 when held, NaN when kept).
    """
    g1, g2 = np.asarray(axis1, float), np.asarray(axis2, float)
    keep = {"axis1": g1, "axis2": g2, "given1": g1, "given2": g2, "dof": 2}
    step = max(1, round(rate / SAMPLE_RATE))
    idx = np.arange(0, len(delta), step)
    ok = np.isfinite(delta[idx])
    ok &= np.isfinite(q_E1_S1[idx]).all(axis=1) & np.isfinite(q_E2_S2[idx]).all(axis=1)
    idx = idx[ok]
    group = np.floor(idx / (rate * GROUP_SECONDS)).astype(np.int64)
    if len(np.unique(group)) < MIN_GROUPS:
        secs = len(np.unique(group)) * GROUP_SECONDS
        why = f"about {secs:g} s tracked, too little to refine the axes on {PARTS} parts"
        return AxesRefinement(**keep, reason=why), c0, math.nan
    piece = np.zeros(len(delta), dtype=np.int64)
    for i, (a, b) in enumerate(segments or []):
        piece[a:b] = i
    piece = piece[idx]
    d = np.unwrap(delta[idx])
    _, inverse, counts = _groups(piece, group)
    base = (np.bincount(inverse, d) / counts)[inverse]  # δ held within a group
    q1 = q_E1_S1[idx]
    # eq. (1) at the group's δ: q_S1_S2 = inverse(q_E1_S1) ⊗ R_z(δ) ⊗ q_E2_S2
    R = quat.to_matrix(quat.multiply(quat.conj(q1), quat.multiply(quat.rot_z(base), q_E2_S2[idx])))
    z1 = quat.rotate(quat.conj(q1), np.array([0.0, 0.0, 1.0]))
    data = _Data(R, z1, group, piece, base)
    info = params.info_scale * step
    q_group = params.q * GROUP_SECONDS / params.dt_block
    j1, j2, c, std, cov, held = _fit(data, g1, g2, c0, q_group, info, max_std_deg, fix_angle)
    yield
    spread, worst = np.zeros(2), np.full(2, np.nan)
    blind = 0  # parts that cannot check a direction the whole recording identifies
    if held < 5:
        for part in np.array_split(np.arange(data.m), PARTS):
            sub = data.part(np.isin(data.group, part))
            p1, p2, _, _, _, part_held = _fit(sub, j1, j2, c, q_group, info, max_std_deg, fix_angle)
            if part_held > held:  # confirms nothing: the motion of that part does not suffice
                blind += 1
                yield
                continue
            d = np.array([angle_deg(j1, p1), angle_deg(j2, p2)])
            spread += d * d
            worst = np.fmax(worst, d)
            yield
    seen = PARTS - blind
    scatter = quarter_scatter(spread, seen)
    std = np.hypot(std, scatter)
    moved = np.array([angle_deg(g1, j1), angle_deg(g2, j2)])
    out = {
        "estimate1": j1,
        "estimate2": j2,
        "moved_deg": moved,
        "std_deg": std,
        "quarters_deg": worst,
    }
    est = f"{moved[0]:.1f}° and {moved[1]:.1f}° from the given ones ± {np.max(std):.1f}°"
    if held == 5:
        why = "the motion does not identify the axes: both sensors need to change inclination"
        return AxesRefinement(**keep, **out, reason=why), c0, math.nan
    if blind or not np.max(std) <= max_std_deg:
        parts = (
            f"{blind} of the {PARTS} parts of the recording do not identify them on their own"
            if blind
            else f"the {PARTS} parts give axes up to {np.max(worst):.1f}° apart"
        )
        why = (
            f"the motion does not identify the axes: refined {est}, but {parts} (the joint "
            f"does not fit fixed axes throughout: play, or sensors that move on the segments; "
            f"at most {max_std_deg:g}° accepted)"
        )
        return AxesRefinement(**keep, **out, reason=why), c0, math.nan
    if np.max(moved) > max_change_deg:
        why = (
            f"the motion shows joint axes {est}, more than the {max_change_deg:g}° a "
            "refinement may move them: check the axes (a wrong axis or frame, or sensors that "
            "move on the segments)"
        )
        return AxesRefinement(**keep, **out, reason=why, contradicted=True), c0, math.nan
    if (moved <= AGREE_STD * std).all():
        why = (
            f"they agree with the motion: refined {moved[0]:.2f}° and {moved[1]:.2f}° from "
            f"them, within {AGREE_STD:g} standard deviations ({std[0]:.2f}°, {std[1]:.2f}°)"
        )
        return AxesRefinement(**keep, **out, reason=why, agrees=True), c0, math.nan
    std_c = math.sqrt(max(float(cov[4, 4]), 0.0))
    angle_std = math.degrees(std_c / math.sqrt(max(1.0 - c * c, 1e-12)))
    refined = AxesRefinement(axis1=j1, axis2=j2, given1=g1, given2=g2, dof=2, refined=True, **out)
    return refined, c, angle_std
