"""Orientation of each sensor from its own measurements: VQF 6D (and 9D for the baseline).

The 6D orientation ``q_E_S`` of a sensor is estimated in a reference frame E whose z axis
points up and whose heading is arbitrary (it is the heading of the sensor's first sample and
drifts slowly). The two sensors of a joint therefore give ``q_E1_S1`` and ``q_E2_S2`` in two
frames that differ by the heading offset δ (paper, Fig. 2).

Offline (``causal=False``) uses :func:`vqf.offlineVQF`, which runs the filter forwards and
backwards; causal uses the online :class:`vqf.VQF`, whose output at sample k depends only on
samples up to k.

This module is the only one that drives VQF:

- :func:`fuse` — one run over a whole recording, offline or causal (6D or 9D);
- :func:`fuse` with ``segments`` — one fresh run per segment between long gaps (``track``);
- :func:`fuse_finite` — offline, the rows with a NaN skipped and returned as NaN;
- :class:`OnlineFusion` — one sensor's online filter that lives across calls: a sample at a time
  (:meth:`~OnlineFusion.step`), in chunks with skipped samples and restarts after long gaps
  (:meth:`~OnlineFusion.run`), restarted keeping its gyro bias (:meth:`~OnlineFusion.restart`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import vqf
from numpy.typing import NDArray

from .. import quat
from ..inputs.dropouts import runs

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FusionSettings:
    """Parameters of the VQF orientation filter used for each sensor.

    Attributes
    ----------
    tau_acc : float
        Time constant of the accelerometer correction, s. VQF's default is 3.0 s.
    rest_bias_estimation : bool
        Estimate the gyroscope bias during rest phases (VQF default: on).
    motion_bias_estimation : bool
        Estimate the gyroscope bias during motion (VQF default: on).
    """

    tau_acc: float = 3.0
    rest_bias_estimation: bool = True
    motion_bias_estimation: bool = True

    def __post_init__(self) -> None:
        # VQF asserts tau > 0 in C++: a bad value would abort the process, not raise
        tau = self.tau_acc
        if not (
            isinstance(tau, (int, float))
            and not isinstance(tau, bool)
            and math.isfinite(tau)
            and tau > 0
        ):
            raise ValueError(f"FusionSettings.tau_acc: must be a positive number (s), got {tau!r}")
        for name in ("rest_bias_estimation", "motion_bias_estimation"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(
                    f"FusionSettings.{name}: must be True or False, got {getattr(self, name)!r}"
                )

    def vqf_params(self) -> dict[str, object]:
        """The parameters as the keyword dictionary that VQF takes."""
        return {
            "tauAcc": float(self.tau_acc),
            "restBiasEstEnabled": bool(self.rest_bias_estimation),
            "motionBiasEstEnabled": bool(self.motion_bias_estimation),
        }


def _contiguous(a: FloatArray) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64)


@dataclass(frozen=True)
class Fused:
    """Output of :func:`fuse` for one sensor.

    Attributes
    ----------
    quat : (N, 4) array
        ``q_E_S``: 6D (E z-up, arbitrary drifting heading) or 9D (E east-north-up).
    rest : (N,) bool array
        VQF's rest detection: the sensor is still at this sample.
    """

    quat: FloatArray
    rest: NDArray[np.bool_]


def fuse(
    gyr: FloatArray,
    acc: FloatArray,
    rate: float,
    causal: bool = False,
    settings: FusionSettings | None = None,
    mag: FloatArray | None = None,
    segments: list[tuple[int, int]] | None = None,
) -> Fused:
    """Orientation ``q_E_S`` of one sensor by VQF: 6D, or 9D when ``mag`` is given.

    Parameters
    ----------
    gyr : (N, 3) array
        Angular rate in the sensor frame S, rad/s; finite.
    acc : (N, 3) array
        Specific force in S, m/s²; finite.
    rate : float
        Sampling rate, Hz.
    causal : bool
        Online filter (past samples only) instead of the offline forward-backward filter.
    settings : FusionSettings, optional
        Filter parameters; VQF's defaults when omitted.
    mag : (N, 3) array, optional
        Magnetometer in S, any unit: 9D fusion (the baseline; indoors its heading is wrong).
    segments : list of (int, int), optional
        Half-open sample ranges, each fused by a fresh filter (e.g. between long dropouts;
        finite inside, gaps bridged before); samples in none are NaN (rest False).

    Returns
    -------
    Fused
    """
    if segments is not None:
        q = np.full((len(gyr), 4), np.nan)
        rest = np.zeros(len(gyr), dtype=bool)
        for a, b in segments:  # one fusion run per segment: usually one
            part = None if mag is None else mag[a:b]
            f = fuse(gyr[a:b], acc[a:b], rate, causal, settings, part)
            q[a:b] = f.quat
            rest[a:b] = f.rest
        return Fused(q, rest)
    settings = settings or FusionSettings()
    gyr = _contiguous(gyr)
    acc = _contiguous(acc)
    mag = None if mag is None else _contiguous(mag)
    Ts = 1.0 / float(rate)
    if causal:
        filt = vqf.VQF(Ts, **settings.vqf_params())
        out = filt.updateBatch(gyr, acc) if mag is None else filt.updateBatch(gyr, acc, mag)
    else:
        out = vqf.offlineVQF(gyr, acc, mag, Ts, settings.vqf_params())
    key = "quat6D" if mag is None else "quat9D"
    return Fused(np.asarray(out[key], dtype=np.float64), np.asarray(out["restDetected"], bool))


def fuse_finite(
    gyr: FloatArray, acc: FloatArray, rate: float, settings: FusionSettings | None = None
) -> FloatArray:
    """Offline 6D orientation ``q_E_S (N, 4)`` of the finite rows; a row with a NaN gives NaN.

    The rows with a NaN are left out of one offline run (not split into segments).
    """
    q = np.full((len(gyr), 4), np.nan)
    ok = _finite_rows(gyr, acc)
    if ok.any():
        q[ok] = fuse(gyr[ok], acc[ok], rate, settings=settings).quat
    return q


def _finite_rows(gyr: FloatArray, acc: FloatArray) -> NDArray[np.bool_]:
    return np.isfinite(gyr).all(axis=1) & np.isfinite(acc).all(axis=1)


class OnlineFusion:
    """One sensor's online VQF 6D filter, kept across calls (per sample or in chunks).

    Parameters
    ----------
    rate : float
        Sampling rate, Hz.
    settings : FusionSettings, optional
        Filter parameters; VQF's defaults when omitted.
    """

    def __init__(self, rate: float, settings: FusionSettings | None = None) -> None:
        settings = settings or FusionSettings()
        self._filt = vqf.VQF(1.0 / float(rate), **settings.vqf_params())

    def step(self, gyr: FloatArray, acc: FloatArray) -> FloatArray:
        """Take one finite sample ``(3,)`` each; return ``q_E_S (4,)`` after it."""
        f = self._filt
        f.update(gyr, acc)
        return f.getQuat6D()

    @property
    def rest(self) -> bool:
        """VQF's rest detection at the last sample."""
        return bool(self._filt.getRestDetected())

    @property
    def bias(self) -> FloatArray:
        """The filter's gyroscope bias estimate ``(3,)``, rad/s, in S."""
        return np.asarray(self._filt.getBiasEstimate()[0], dtype=np.float64).copy()

    def restart(self) -> None:
        """Start anew (e.g. after a long dropout), keeping what was learnt of the gyro bias."""
        f = self._filt
        bias, sigma = f.getBiasEstimate()
        f.resetState()
        f.setBiasEstimate(bias, sigma)

    def run(
        self,
        gyr: FloatArray,
        acc: FloatArray,
        skipped: NDArray[np.bool_] | None = None,
        reset: NDArray[np.bool_] | None = None,
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """A chunk ``(n, 3)``: orientations ``(n, 4)`` and rest flags ``(n,)``.

        Samples where ``skipped`` is True are left out (NaN orientation, no rest); the filter
        :meth:`restart` s before a run of samples whose first sample has ``reset`` True.
        """
        f = self._filt
        n = len(gyr)
        if (skipped is None or not skipped.any()) and (reset is None or not reset.any()):
            out = f.updateBatch(gyr, acc)
            return out["quat6D"], out["restDetected"].astype(bool)
        if skipped is None:
            skipped = np.zeros(n, dtype=bool)
        q = np.full((n, 4), np.nan)
        rest = np.zeros(n, dtype=bool)
        starts, stops = runs(~skipped)
        for start, stop in zip(starts.tolist(), stops.tolist(), strict=True):  # one per run
            if reset is not None and reset[start]:
                self.restart()
            out = f.updateBatch(
                np.ascontiguousarray(gyr[start:stop]), np.ascontiguousarray(acc[start:stop])
            )
            q[start:stop] = out["quat6D"]
            rest[start:stop] = out["restDetected"]
        return q, rest

    def run_finite(self, gyr: FloatArray, acc: FloatArray) -> FloatArray:
        """A chunk ``(n, 3)`` with the rows that have a NaN skipped: ``q_E_S (n, 4)``, NaN there.

        Unlike :meth:`run`, the finite rows go through one call (no restart, no rest flags).
        """
        q = np.full((len(gyr), 4), np.nan)
        ok = _finite_rows(gyr, acc)
        if ok.any():
            g, a = np.ascontiguousarray(gyr[ok]), np.ascontiguousarray(acc[ok])
            q[ok] = self._filt.updateBatch(g, a)["quat6D"]
        return q


def initial_heading_offset(
    q_E1_S1_0: FloatArray, q_E2_S2_0: FloatArray, initial_quat_rel: FloatArray
) -> float:
    """The 6D baseline's heading offset: fixed by a known relative orientation at sample 0.

    ``q_E1_E2`` would be ``q_E1_S1 ⊗ q_S1_S2 ⊗ inverse(q_E2_S2)`` at sample 0; its heading
    (rotation about z) is kept constant afterwards, so the baseline drifts with the two
    filters' heading drift.

    Parameters
    ----------
    q_E1_S1_0, q_E2_S2_0 : (4,) arrays
        6D orientations of the two sensors at sample 0.
    initial_quat_rel : (4,) array
        Known unit ``q_S1_S2`` at sample 0.

    Returns
    -------
    float
        δ, rad.
    """
    q_E1_E2 = quat.multiply(quat.multiply(q_E1_S1_0, initial_quat_rel), quat.conj(q_E2_S2_0))
    return float(quat.heading(q_E1_E2))
