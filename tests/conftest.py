"""Shared fixtures: random unit quaternions, an inclination error and the location of the real
recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from magfree import quat

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
DIODEM = SHARED / "data" / "diodem" / "trial1"


def random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def inclination_error_deg(q_true: np.ndarray, q_est: np.ndarray) -> np.ndarray:
    """Angle between the true and the estimated vertical ``(N,)``, seen in the sensor frame, deg
    (of orientations ``q_E_S`` ``(N, 4)`` whose frames E share the vertical; heading free)."""
    up = np.array([0.0, 0.0, 1.0])
    a = quat.rotate(quat.conj(q_true), up)
    b = quat.rotate(quat.conj(q_est), up)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def diodem_truth_offset(root: Path) -> float:
    """The DIODEM truth's time offset (s) against the rigid IMUs of ``root``, from every segment
    (both groups share the rigid sensors' clock)."""
    from magfree.io import diodem

    imu = diodem.read_diodem(root / "imu_rigid.csv")
    return diodem.truth_offset(imu, diodem.read_diodem(root / "omc.csv")).checked()


def require_diodem() -> Path:
    """The DIODEM trial1 folder, or skip the test with a message when ../shared is absent."""
    if not (DIODEM / "omc.csv").is_file():
        pytest.skip(f"real recordings not found at {DIODEM} (../shared is absent)")
    return DIODEM


NOISE_FREE = {
    "gyr_noise_density": 0.0,
    "gyr_bias_std": 0.0,
    "gyr_bias_walk": 0.0,
    "acc_noise_density": 0.0,
    "mag_noise_density": 0.0,
}
"""``simulate_hinge`` settings of a sensor without noise or bias (the motion stays)."""


def qmt_quat_rel(aligned, kc, joint, constraint: str) -> np.ndarray:
    """qmt's headingCorrection on the offline orientations ``kc`` used: ``q_S1_S2`` ``(N, 4)``.

    ``joint``: the axis ``(3,)`` (``constraint="1d_corr"``) or the two axes ``(2, 3)``
    (``"euler"``); qmt must be installed (the tests importorskip it).
    """
    import qmt

    out = qmt.headingCorrection(
        aligned.gyr1,
        aligned.gyr2,
        kc.quat1,
        kc.quat2,
        aligned.t,
        np.asarray(joint, dtype=float),
        None,
        estSettings={"constraint": constraint},
    )
    return quat.multiply(quat.conj(kc.quat1), out[0])
