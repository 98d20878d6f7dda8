"""The simulated motion: phases and their time warp, random smooth signals (sums of sinusoids),
rotation chains with their angular rates and accelerations, and the segments' base poses."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from magfree import quat

FloatArray = NDArray[np.float64]

# (body clock rate, joint clock rate, hinge-vertical target) of each phase; None: keep the previous
_PHASE_TARGETS: dict[str, tuple[float, float, float | None]] = {
    "motion": (1.0, 1.0, 0.0),
    "rest": (0.0, 0.0, None),
    "vertical": (1.0, 1.0, 1.0),
    "nojoint": (1.0, 0.0, 0.0),
}

_JOINT_CENTRE_MEAN = np.array([0.0, 0.0, 1.0])


def _unit(v: Sequence[float] | FloatArray) -> FloatArray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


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


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of ``(N, 3)`` arrays (faster than ``np.cross`` on long arrays)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _unit_rows(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v, axis=1, keepdims=True)
