"""The "not a hinge pair" verdict: false refusals of real hinges on soft tissue, and non-hinges.

Usage: ``python benchmarks/hinge_verdict.py [--seeds N] [--limits 8,12] [--shared PATH]``

A hinge whose sensors wobble on soft tissue (thigh, shank: ``magfree.sim.simulate`` with
``wobble_rms``, RMS rotation of each sensor on its segment) is still a hinge; refusing it is as
bad as a wrong answer. Pairs that are no hinge must stay refused. Prints, per residual limit
(``AxisSettings.max_hinge_residual_deg``, deg):

- simulated hinges (60 s at 100 Hz, default motion) over wobble levels and seeds: how many are
  refused as "not a hinge pair", how many not identifiable at all, how many get a wrong sign
  pairing, the median constraint residual and the median axis error (deg);
- simulated non-hinges: sensor 2 five seconds late (files not recorded together) and sensor 2
  from another recording, default and robot-like motion (``simulate.ROBOT_MOTION``);
- DIODEM trial1 (when ``../shared/data`` exists): the residual of every hinge pair and of the
  pairs that are no hinge (seg1–seg2 free, seg2–seg4 and seg3–seg5 two degrees of freedom,
  seg2–seg5, seg3–seg4 with one file 7 s late).
"""

from __future__ import annotations

import argparse
import math
import warnings
from pathlib import Path

import numpy as np

from magfree.sim import simulate
from magfree.stages.axes import AxisSettings, estimate_hinge_axes

WOBBLE_DEG = (0.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0)


def _line_angle(u: np.ndarray, v: np.ndarray) -> float:
    c = abs(float(u @ v)) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(min(1.0, c)))


def _estimate(g1, a1, g2, a2, rate, limit):
    return estimate_hinge_axes(
        g1, a1, g2, a2, rate, settings=AxisSettings(max_hinge_residual_deg=limit), warn=False
    )


def hinges(seeds: int, limit: float) -> None:
    print(f"\nsimulated hinges, residual limit {limit:g}°, {seeds} seeds each")
    print("wobble_deg  not_hinge  refused  wrong_sign  residual_med  axis_err_med")
    for w in WOBBLE_DEG:
        not_hinge = refused = wrong = 0
        res, err = [], []
        for seed in range(seeds):
            r = simulate.simulate_hinge(duration=60.0, seed=seed, wobble_rms=math.radians(w))
            ax = _estimate(r.gyr1, r.acc1, r.gyr2, r.acc2, r.rate, limit)
            res.append(ax.residual_rms_deg)
            err.append(max(_line_angle(ax.axis1, r.axis1), _line_angle(ax.axis2, r.axis2)))
            not_hinge += not ax.hinge_pair
            refused += not ax.identifiable
            if ax.identifiable:
                wrong += np.sign(ax.axis1 @ r.axis1) != np.sign(ax.axis2 @ r.axis2)
        print(
            f"{w:10.1f}  {not_hinge:5d}/{seeds:<3d} {refused:4d}/{seeds:<3d} {wrong:6d}/{seeds:<3d}"
            f"  {np.median(res):12.2f}  {np.median(err):12.2f}"
        )


def non_hinges(seeds: int, limit: float) -> None:
    print(f"\nsimulated non-hinges, residual limit {limit:g}°")
    print("motion   case        residual (per seed)                   not_hinge  refused")
    for name, extra in (("default", {}), ("robot", dict(simulate.ROBOT_MOTION))):
        for case in ("5 s late", "other rec"):
            res, nh, ref = [], 0, 0
            for seed in range(seeds):
                r = simulate.simulate_hinge(duration=60.0, seed=seed, **extra)
                if case == "5 s late":
                    s = round(5 * r.rate)
                    args = (r.gyr1[:-s], r.acc1[:-s], r.gyr2[s:], r.acc2[s:])
                else:
                    o = simulate.simulate_hinge(duration=60.0, seed=seed + 100, **extra)
                    args = (r.gyr1, r.acc1, o.gyr2, o.acc2)
                ax = _estimate(*args, r.rate, limit)
                res.append(ax.residual_rms_deg)
                nh += not ax.hinge_pair
                ref += not ax.identifiable
            cells = " ".join(f"{x:5.1f}" for x in res)
            print(f"{name:8s} {case:10s}  {cells:36s}  {nh:3d}/{seeds:<3d}  {ref:3d}/{seeds}")


def diodem(root: Path, limit: float) -> None:
    from magfree.io.diodem import read_diodem

    pairs = [
        ("seg2", "seg3", "hinge"),
        ("seg3", "seg4", "hinge"),
        ("seg4", "seg5", "hinge"),
        ("seg1", "seg2", "free"),
        ("seg2", "seg4", "2 DoF"),
        ("seg3", "seg5", "2 DoF"),
        ("seg2", "seg5", "3 joints"),
        ("seg3", "seg4", "7 s late"),
    ]
    print(f"\nDIODEM trial1, residual limit {limit:g}°")
    print("imus      pair       kind      residual  hinge_pair  identifiable")
    for kind in ("rigid", "nonrigid"):
        f = read_diodem(root / f"imu_{kind}.csv")
        for a, b, what in pairs:
            g1, a1, g2, a2 = (
                f.vector(a, "gyr"),
                f.vector(a, "acc"),
                f.vector(b, "gyr"),
                f.vector(b, "acc"),
            )
            if what == "7 s late":
                s = round(7 * f.rate)
                g1, a1, g2, a2 = g1[:-s], a1[:-s], g2[s:], a2[s:]
            ax = _estimate(g1, a1, g2, a2, f.rate, limit)
            print(
                f"{kind:9s} {a}-{b}  {what:9s} {ax.residual_rms_deg:8.1f}  "
                f"{ax.hinge_pair!s:10s}  {ax.identifiable}"
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--limits", default=f"{AxisSettings().max_hinge_residual_deg:g},12")
    p.add_argument("--shared", type=Path, default=Path(__file__).parents[1] / ".." / "shared")
    args = p.parse_args()
    warnings.simplefilter("ignore")
    root = args.shared / "data" / "diodem" / "trial1"
    for limit in (float(x) for x in args.limits.split(",")):
        hinges(args.seeds, limit)
        non_hinges(min(args.seeds, 4), limit)
        if root.is_dir():
            diodem(root, limit)
        else:
            print(f"\n(DIODEM skipped: {root} not found)")


if __name__ == "__main__":
    main()
