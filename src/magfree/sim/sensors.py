"""The simulated sensors: gyroscope from the orientations, soft-tissue wobble of the mount,
gyroscope bias, the magnetic field of the room."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from magfree import quat

from .config import SimConfig
from .motion import _JOINT_CENTRE_MEAN, _SineSum, _unit_rows

FloatArray = NDArray[np.float64]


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
