"""Where the hinge's heading offset δ goes wrong on DIODEM (issue 11: joint play, seg2–seg3).

Usage: ``python benchmarks/heading_bias.py [--shared PATH]``

For each DIODEM trial1 pair (rigid and soft-tissue sensors, the given axes as ``track`` uses
them, truth aligned as in ``accuracy.py``), against the heading oracle's δ (the δ that makes
eq. (1) match the truth at every sample, ``evaluate.oracle_heading``):

- magfree's δ error (offline): mean, standard deviation, and its mean in twelve parts of the
  recording (a bias that drifts, or noise);
- the δ error the truth's own residual implies: at the oracle's δ, the residuals (β, γ) of
  eq. (2) are the joint's departure from the hinge (play, or wobble of the sensors); each
  sample's part along ∂(β, γ)/∂δ, weighted by its information ``|∂(β, γ)/∂δ|²``, is the δ
  error a least-squares δ must take on. When it equals magfree's, the excess is that departure
  read as heading — not the estimator's fault, and not removable by weighting the samples;
- the same with the residual's mean removed (``w/o mean``), to first order: what is left when
  the given axes' constant misalignment against the truth's hinge is taken out. On rigid
  seg2–seg3 it is +0.08° (the mean is a 2.7° misalignment), yet tracking with axis2 corrected by
  that mean — knowledge only the truth has — still gives 1.19° against 1.38° (the closed-form
  window solutions are not the linearisation: the play's per-sample part still biases them),
  and the refinement's own estimate, 0.35° from that correction, 1.25°;
- how much of that residual a function of the pose explains (least squares on the vertical in
  both hinge frames and the joint angle's cos/sin): a pose-dependent play. Any such model
  contains the heading's own direction (a turn about the vertical is linear in the vertical
  in the hinge frames), so it cannot be fitted beside δ without a constraint on its form.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

import magfree
from magfree import quat
from magfree.evaluation import evaluate
from magfree.inputs.quality import MagfreeWarning
from magfree.io.diodem import HINGE_PAIRS
from magfree.stages import constraint

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy  # the DIODEM helpers of benchmarks/accuracy.py


def pair_bias(root: Path, kind: str, a: str, b: str, axis, offset_s: float) -> str:
    """One line of figures (deg) for the pair ``a``-``b`` of ``imu_{kind}.csv``."""
    rec, qt = accuracy.pair_recording(root, kind, a, b, offset_s)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, axis, axis)
    frames = constraint.HingeFrames.from_axes(r.axis1, r.axis2)
    A, B = constraint.hinge_quat_parts(r.quat1, r.quat2, frames)
    d_or = evaluate.oracle_heading(r.quat1, r.quat2, qt)
    skip = round(evaluate.SKIP_SECONDS * rec.rate)
    ok = np.isfinite(d_or) & np.isfinite(A).all(axis=1) & np.isfinite(r.heading_offset)
    ok[:skip] = False
    err = np.degrees(np.angle(np.exp(1j * (r.heading_offset - d_or))))[ok]
    beta, gamma, dbeta, dgamma = constraint.residuals(A[ok], B[ok], d_or[ok])
    info = dbeta**2 + dgamma**2
    implied = -np.degrees(np.sum(beta * dbeta + gamma * dgamma) / np.sum(info))
    b0, g0 = beta - beta.mean(), gamma - gamma.mean()
    implied_c = -np.degrees(np.sum(b0 * dbeta + g0 * dgamma) / np.sum(info))
    res = np.degrees(np.column_stack((beta, gamma)))
    up = np.array([0.0, 0.0, 1.0])
    v1 = quat.rotate(quat.conj(quat.multiply(r.quat1[ok], frames.q_S1_H1)), up)
    v2 = quat.rotate(quat.conj(quat.multiply(r.quat2[ok], frames.q_S2_H2)), up)
    th = r.joint_angle[ok]
    X = np.column_stack((np.ones(len(th)), v1, v2, np.cos(th), np.sin(th)))
    fit = res - X @ np.linalg.lstsq(X, res, rcond=None)[0]
    explained = 1.0 - np.sum(fit**2) / np.sum((res - res.mean(axis=0)) ** 2)
    parts = " ".join(f"{np.mean(p):+.1f}" for p in np.array_split(err, 12))
    return (
        f"{a}-{b:<6}{np.mean(err):>+7.2f}{np.std(err):>6.2f}{implied:>+9.2f}{implied_c:>+9.2f}"
        f"{np.sqrt(np.mean(np.sum(res**2, axis=1))):>8.2f}{explained:>6.2f}   {parts}"
    )


def main(argv: list[str] | None = None) -> int:
    warnings.simplefilter("ignore", MagfreeWarning)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared"
    )
    args = ap.parse_args(argv)
    root = args.shared / "data" / "diodem" / "trial1"
    if not root.is_dir():
        print(f"heading_bias: no recordings at {root}; nothing to measure", file=sys.stderr)
        return 0
    offset = accuracy.aligned_offset(root)
    print(
        f"DIODEM trial1, given axes (as track uses them), truth at IMU time + "
        f"{1e3 * offset:.1f} ms; δ error = magfree's offline δ − the oracle's, deg, after 5 s;\n"
        "implied = the δ error the truth's residual at the oracle's δ implies; residual RMS and "
        "the part of it the pose explains\n"
    )
    for kind in ("rigid", "nonrigid"):
        print(f"## {kind}")
        print(
            f"{'pair':<10}{'δ err':>7}{'std':>6}{'implied':>9}{'w/o mean':>9}{'res RMS':>8}"
            f"{'pose':>6}   δ error in twelve parts"
        )
        for a, b, axis in HINGE_PAIRS:
            print(pair_bias(root, kind, a, b, axis, offset))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
