"""Step 4's frame test of :mod:`magfree.inputs.plausibility`: do a sensor's accelerometer and
gyroscope share their axes? The full ``3×3`` fit ``da/dt ≈ −(M ω) × a`` against the scalar one
(step 4 of the rule).

Beside the scale ``k`` of ``da/dt ≈ −k·ω × a``, a full ``3×3`` matrix ``M`` is fitted,
``da/dt ≈ −(M ω) × a`` (linear least squares): when the
gyroscope's own axes (``k``) explain less than 35 % of what ``M`` explains (over 30 s or
more, ``M`` explaining at least 5 % of ``da/dt``), the accelerometer's axes are turned
against the gyroscope's (the chips mounted differently, or columns mislabelled): refused,
naming the angle and axis of ``M``'s rotation part (its polar decomposition). Measured, the
ratio of the two fits is 0.78–1.0 on every sensor of the real recordings (DIODEM trial1 rigid
and soft tissue, OpenAXES, 0.91–1.0 there) and 0.88–1.0 on simulated ones (default, soft
tissue, robot-like, 2-DoF; 40–1000 Hz); with the accelerometer turned 90° about z it is
0.01–0.26 (0.58–0.66 on the robot, whose gravity direction hardly moves: not caught), 90°
about x 0.0–0.39 (0.73 once). On 30 s pieces of the right data the ratio stays ≥ 0.63; on
10–20 s pieces it reached 0.03–0.45 (hence 30 s). Linear acceleration biases both fits
alike (hence ``k`` of 0.5–4.2 with the right units), so their ratio, not ``M``'s angle,
decides: where the motion leaves ``M`` ill-determined (the robot turning about the
vertical) its angle is meaningless while the ratio stays near 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

FRAME_MIN_FIT = 0.05  # fraction of da/dt the 3×3 fit must explain for the frame test
FRAME_RATIO = 0.35  # the gyroscope's own axes explain less than this share of the 3×3 fit ...
FRAME_SAMPLES = 30000  # the 3×3 fit uses at most about this many samples (evenly spread)
FRAME_MIN_S = 30.0  # ... over at least this long (10–20 s pieces of real data reach 0.03–0.45)


@dataclass(frozen=True)
class FrameFit:
    """The fit ``da/dt ≈ −(M ω) × a`` of one sensor (:func:`gyro_frame`).

    Attributes
    ----------
    matrix : (3, 3) array
        ``M`` (gyroscope axes → accelerometer axes, with a scale).
    explained : float
        Fraction of ``da/dt`` that ``M`` explains.
    explained_scale : float
        Fraction explained by the scalar fit ``M = k·I`` (as ``plausibility.gyro_scale``).
    angle_deg : float
        Angle of ``M``'s rotation part (polar decomposition); NaN for a mirror image.
    axis : (3,) array
        Its axis, in the gyroscope's frame.
    """

    matrix: FloatArray
    explained: float
    explained_scale: float
    angle_deg: float
    axis: FloatArray

    @property
    def turned(self) -> bool:
        """Whether the accelerometer's axes plainly are turned against the gyroscope's."""
        return (
            self.explained >= FRAME_MIN_FIT and self.explained_scale < FRAME_RATIO * self.explained
        )


def gyro_frame(
    gyr: FloatArray, acc: FloatArray, rate: float, smooth: float = 0.1
) -> FrameFit | None:
    """The linear least-squares ``M`` ``(3, 3)`` of ``da/dt ≈ −(M ω) × a = a × (M ω)`` for one
    sensor's gyroscope (rad/s) and accelerometer (m/s²) ``(N, 3)`` at ``rate`` Hz (``da/dt``
    by central differences over ``smooth`` s, as in
    :func:`magfree.inputs.plausibility.gyro_scale`); None without enough usable samples.

    With ``[a]×`` the cross-product matrix, each sample gives ``da = [a]× M ω``; the normal
    equations sum ``([a]×ᵀ[a]×) ⊗ ω ωᵀ`` (``[a]×ᵀ[a]× = |a|² I − a aᵀ``) and
    ``(da × a) ⊗ ω`` over the samples (vectorised).
    """
    from scipy.linalg import polar
    from scipy.spatial.transform import Rotation

    gyr = np.asarray(gyr, dtype=np.float64)
    acc = np.asarray(acc, dtype=np.float64)
    h = max(1, round(smooth * rate / 2))
    if len(acc) < 2 * h + 10:
        return None
    da = (acc[2 * h :] - acc[: -2 * h]) * (0.5 * rate / h)  # m/s³
    a, w = acc[h:-h], gyr[h:-h]
    ok = np.isfinite((da + a + w) @ np.ones(3))
    if not ok.all():
        da, a, w = da[ok], a[ok], w[ok]
    if len(a) < 10:
        return None
    step = max(1, len(a) // FRAME_SAMPLES)  # 9 unknowns: tens of thousands of samples suffice
    if step > 1:
        da, a, w = da[::step], a[::step], w[::step]
    p = np.einsum("ni,ni->n", a, a)[:, None, None] * np.eye(3) - a[:, :, None] * a[:, None, :]
    ww = w[:, :, None] * w[:, None, :]
    normal = np.einsum("nik,njl->ijkl", p, ww, optimize=True).reshape(9, 9)
    rhs = np.einsum("ni,nj->ij", np.cross(da, a), w).reshape(9)
    dd = float(np.einsum("ni,ni->", da, da))
    if not dd > 0.0:
        return None
    try:
        m = np.linalg.solve(normal, rhs)
    except np.linalg.LinAlgError:
        return None
    explained = float(m @ rhs) / dd  # least squares: explained = m·rhs / |da|²
    # the scalar fit M = k·I in the same terms: k = tr-part of rhs / tr-part of the normal
    eye = np.eye(3).reshape(9)
    k = float(eye @ rhs) / float(eye @ normal @ eye)
    explained_k = k * float(eye @ rhs) / dd
    matrix = m.reshape(3, 3)
    u, _ = polar(matrix)
    if np.linalg.det(u) < 0:
        angle, axis = math.nan, np.full(3, np.nan)
    else:
        rv = Rotation.from_matrix(u).as_rotvec()
        angle = math.degrees(float(np.linalg.norm(rv)))
        axis = rv / max(float(np.linalg.norm(rv)), 1e-300)
    return FrameFit(matrix, explained, explained_k, angle, axis)


def frame_message(fit: FrameFit, name: str, flags: bool) -> str:
    """The one-line refusal for an accelerometer turned against its gyroscope (``fit``)."""
    if math.isnan(fit.angle_deg):
        how = "in a mirror image of the gyroscope's axes"
    else:
        ax = ", ".join(f"{c:.2f}" for c in fit.axis)
        how = f"in the gyroscope's axes turned by about {fit.angle_deg:.0f}° about ({ax})"
    return (
        f"{name}: the gyroscope and the accelerometer do not share their axes: the "
        f"accelerometer's gravity direction turns as the gyroscope says only {how} (that fit "
        f"explains {100 * fit.explained:.0f} % of its change, the gyroscope's own axes "
        f"{100 * fit.explained_scale:.0f} %): the two chips are mounted differently or columns "
        "are mislabelled: correct them" + (" (or --no-unit-check)" if flags else "")
    )
