"""The online axis estimate at each refresh: when it converges, how far off it is then (issue 13).

Usage: ``python benchmarks/axes_online.py [--shared PATH] [--seeds N] [--log NAME]
[--provisional DEG] [--not-hinge-seeds N]``

``HingeTracker`` without axes is fed in pieces of 0.1 s; each new online estimate
(``HingeTracker.axes``) is logged at the piece in which it is taken over (time resolution
0.1 s) with its axis standard deviation, whether it has converged
(``HingeAxisEstimator.is_converged``) and its error against reference axes (angles in degrees,
the pair flipped together so that axis1 points along the reference; axis2 then shows a wrong
sign pairing as an error near 180°):

- DIODEM trial1, rigid and soft-tissue IMUs: reference sensor axes derived from the optical
  truth (``benchmarks/axes.py``, ``reference_axes``);
- OpenAXES circles: the offline estimate of the whole recording (no truth axes in the files;
  certainty 0.68–0.75), so the figures are the online estimate's distance from the offline one;
  circle-200 (not a hinge pair) must never converge;
- simulated: the robot-like class of ``benchmarks/axes.py`` (``simulate.ROBOT_MOTION`` and its
  variants, 125 Hz, 37 s, ``--seeds`` seeds each) and the default motion (60 s, 100 Hz), against
  the simulator's axes.

Per recording: the time (s) the tracker first used a provisional estimate
(``HingeTracker.axes_provisional``, ``AxisSettings.provisional_std_deg``) and the largest error
of a provisional estimate in use; the time of the first converged estimate and the motion onset,
the error of that estimate (largest of the two axes) and the largest error of any converged
estimate after it; for the simulated classes the count of recordings whose online estimate in
use (converged or provisional) has the wrong sign pairing at some refresh (a confident wrong
answer online; ``benchmarks/axes.py`` checks the offline estimate of the whole recording only),
with the time and the deciding sign source of the first wrong one, and the count of converged
refreshes per deciding source, right and wrong. ``--log NAME`` prints every refresh of the
recordings whose name contains NAME (C converged, P in use provisionally). ``--provisional
DEG`` sets ``AxisSettings.provisional_std_deg`` (default: the library's, 6; 0 turns provisional
axes off).

Last, pairs that are *not* a hinge (:func:`not_hinge`): simulated robot-like and human-like,
``--not-hinge-seeds`` seeds each (default 20), the sensors of two recordings, one recording out
of sync by 0.5–5 s, a 3-DoF joint and both sensors on one segment; OpenAXES circle-200 (files
not recorded together), the circles with one IMU shifted by 0.5, 2 and 5 s, and the IMUs of two
circles mixed. None may get any online output (provisional or converged); the table counts the
pairs with output and those the tracker said were not a hinge pair or moved as one. Exit 1 when
one has output.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from magfree import HingeTracker, quat
from magfree.io.diodem import HINGE_PAIRS, read_diodem
from magfree.settings import Settings
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes import AxisSettings, HingeAxes, HingeAxisEstimator

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy  # the DIODEM helpers of benchmarks/accuracy.py
import axes as bench_axes  # reference axes, OpenAXES loader, the robot-like cases

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
PIECE_S = 0.1


@dataclass
class Refresh:
    """One online estimate taken over: time (s), the estimate, converged, errors (deg), and
    whether the tracker uses it provisionally (``HingeTracker.axes_provisional``)."""

    t: float
    est: HingeAxes
    converged: bool
    err: tuple[float, float]
    provisional: bool = False


def pair_errors(est: HingeAxes, r1: np.ndarray | None, r2: np.ndarray | None):
    """Angles (deg) of axis1, axis2 from the reference, the pair flipped together to match r1."""
    if r1 is None or r2 is None or not np.all(np.isfinite(est.axis1)):
        return math.nan, math.nan
    s = 1.0 if est.axis1 @ r1 >= 0 else -1.0

    def ang(u: np.ndarray, v: np.ndarray) -> float:
        c = float(u @ v) / (np.linalg.norm(u) * np.linalg.norm(v))
        return math.degrees(math.acos(min(1.0, max(-1.0, c))))

    return ang(s * est.axis1, r1), ang(s * est.axis2, r2)


# AxisSettings.provisional_std_deg of the runs (set by --provisional; default the library's)
PROVISIONAL_DEG = [AxisSettings().provisional_std_deg]


def refreshes(g1, a1, g2, a2, rate: float, r1=None, r2=None) -> list[Refresh]:
    """Every online estimate of ``HingeTracker`` without axes, in pieces of ``PIECE_S``."""
    settings = Settings()
    settings = replace(
        settings, axes=replace(settings.axes, provisional_std_deg=PROVISIONAL_DEG[0])
    )
    judge = HingeAxisEstimator(rate, settings.axes)
    tracker = HingeTracker(rate, settings=settings)
    step = max(1, round(PIECE_S * rate))
    out: list[Refresh] = []
    last = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(0, len(g1), step):
            sl = slice(i, i + step)
            tracker.update_batch(g1[sl], a1[sl], g2[sl], a2[sl])
            est = tracker.axes
            if est is not None and est is not last:
                last = est
                err = pair_errors(est, r1, r2)
                conv = judge.is_converged(est)
                in_use = np.allclose(np.abs(tracker.axis1 @ est.axis1), 1.0)
                prov = tracker.axes_provisional and in_use
                out.append(Refresh(tracker.n / rate, est, conv, err, bool(prov)))
    return out


def summary(
    name: str,
    log: list[Refresh],
    onset: float,
    show: bool,
    sources: dict[str, list[int]] | None = None,
) -> bool:
    """Print one row (and the log when ``show``); True if a converged estimate had the wrong
    sign pairing (axis2 error above 90°). ``sources``: per deciding sign source, the counts of
    converged refreshes with the right and the wrong pairing, added to."""
    conv = [r for r in log if r.converged]
    t_conv = conv[0].t if conv else math.nan
    e_conv = max(conv[0].err) if conv else math.nan
    e_after = max((max(r.err) for r in conv), default=math.nan)
    prov = [r for r in log if r.provisional]
    t_prov = prov[0].t if prov else math.nan
    e_prov = max((max(r.err) for r in prov), default=math.nan)
    used = sorted(conv + prov, key=lambda r: r.t)
    wrong_at = [r for r in used if r.err[1] > 90.0]
    wrong = bool(wrong_at)
    first = wrong_at[0].est if wrong else None
    note = (
        f"  WRONG PAIRING at {wrong_at[0].t:.1f} s (by {first.sign_source}, t "
        f"{first.sign_margin:.1f})"
        if first is not None
        else ""
    )
    print(
        f"{name:<26}{bench_axes.fmt(t_prov, 7, 1)}{bench_axes.fmt(e_prov, 9, 1)}"
        f"{bench_axes.fmt(t_conv, 7, 1)}{bench_axes.fmt(onset, 7, 1)}"
        f"{bench_axes.fmt(e_conv, 9, 1)}{bench_axes.fmt(e_after, 10, 1)}{note}"
    )
    if sources is not None:
        for r in conv:
            sources.setdefault(r.est.sign_source, [0, 0])[r.err[1] > 90.0] += 1
    if show:
        for r in log:
            std = r.est.axis_std_deg
            print(
                f"{'':4}{r.t:6.1f} s  {'C' if r.converged else 'P' if r.provisional else ' '}  "
                f"err {r.err[0]:6.1f} "
                f"{r.err[1]:6.1f}  std {std[0]:6.1f} {std[1]:6.1f}  chunks {r.est.chunks_used:2d}"
                f"  residual {r.est.residual_rms_deg:4.1f}  {r.est.message[:60]}"
            )
    return wrong


HEAD = (
    f"{'recording':<26}{'prov s':>7}{'err prov':>9}{'conv s':>7}{'onset':>7}{'err conv':>9}"
    f"{'err after':>10}"
)


def real(root: Path, show: str | None) -> None:
    lag = accuracy.aligned_offset(root / "diodem" / "trial1")
    omc = read_diodem(root / "diodem" / "trial1" / "omc.csv")
    print("## DIODEM trial1: online estimate against the reference sensor axes\n")
    print(HEAD)
    for kind in ("rigid", "nonrigid"):
        imu = read_diodem(root / "diodem" / "trial1" / f"imu_{kind}.csv")
        t_imu = np.arange(imu.n) / imu.rate
        t_omc = np.arange(omc.n) / omc.rate
        for a, b, _axis in HINGE_PAIRS:
            g1, a1 = imu.vector(a, "gyr"), imu.vector(a, "acc")
            g2, a2 = imu.vector(b, "gyr"), imu.vector(b, "acc")
            qa = quat.resample(t_omc, omc.quat(a), t_imu + lag)
            qb = quat.resample(t_omc, omc.quat(b), t_imu + lag)
            r1, r2 = bench_axes.reference_axes(g1, g2, qa, qb, imu.rate)
            name = f"{kind} {a}-{b}"
            log = refreshes(g1, a1, g2, a2, imu.rate, r1, r2)
            onset = bench_axes.motion_onset_s(g1, g2, imu.rate)
            summary(name, log, onset, show is not None and show in name)
    print("\n## OpenAXES: online estimate against the offline one of the whole recording\n")
    print(HEAD)
    rate = bench_axes.OPENAXES_RATE
    folders = [root / "openaxes" / n for n in bench_axes.OPENAXES]
    folders.append(root / "openaxes-unsynced" / bench_axes.UNSYNCED)
    for folder in folders:
        d = bench_axes.load_openaxes(folder)
        g1, a1, g2, a2 = d["gyr_carpus"], d["acc_carpus"], d["gyr_radius"], d["acc_radius"]
        off = bench_axes.quiet_estimate(g1, a1, g2, a2, rate)
        r1, r2 = (off.axis1, off.axis2) if off.identifiable else (None, None)
        log = refreshes(g1, a1, g2, a2, rate, r1, r2)
        onset = bench_axes.motion_onset_s(g1, g2, rate)
        summary(folder.name, log, onset, show is not None and show in folder.name)
    print()


def simulated(seeds: int, show: str | None) -> None:
    print(f"## Simulated: online estimate against the simulator's axes ({seeds} seeds per case)\n")
    print(HEAD)
    wrong: dict[str, int] = {}
    sources: dict[str, list[int]] = {}
    for case, over in bench_axes.ROBOT_CASES.items():
        wrong[case] = 0
        for seed in range(seeds):
            rec = simulate_hinge(
                rate=125.0, duration=37.0, seed=seed, **{**simulate.ROBOT_MOTION, **over}
            )
            name = f"robot: {case} {seed}"
            log = refreshes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
            wrong[case] += summary(name, log, 0.0, show is not None and show in name, sources)
    for seed in range(min(seeds, 4)):
        rec = simulate_hinge(duration=60.0, rate=100.0, seed=seed)
        name = f"default 60 s {seed}"
        log = refreshes(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
        summary(name, log, 0.0, show is not None and show in name)
    print("\nrobot-like cases, recordings with an estimate in use (converged or provisional) of")
    print("the wrong pairing:")
    for case, n in wrong.items():
        print(f"  {case:<20}{n:>3} of {seeds}")
    print("\nrobot-like cases, converged refreshes by the evidence that decided the pairing:")
    for src, (right, bad) in sorted(sources.items()):
        print(f"  {src:<24}{right:>5} right{bad:>5} wrong")
    print()


SHIFTS_S = (0.5, 1.0, 2.0, 3.0, 5.0)  # s: out of sync by these, one per seed in turn


def not_hinge_cases(seeds: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Simulated pairs that are not a hinge, robot-like (125 Hz, 37 s) and human-like (the
    default motion, 100 Hz, 60 s), ``seeds`` of each kind: the sensors of two recordings
    (seeds s, s + 100), one recording out of sync by ``SHIFTS_S`` (in turn), a 3-DoF joint
    (0.4 rad RMS of free rotation on both segments) and both sensors on segment 1."""
    out = {}
    for label, kw in (
        ("robot", {"rate": 125.0, "duration": 37.0, **simulate.ROBOT_MOTION}),
        ("human", {"rate": 100.0, "duration": 60.0}),
    ):
        for seed in range(seeds):
            a = simulate_hinge(seed=seed, **kw)
            b = simulate_hinge(seed=seed + 100, **kw)
            ball = simulate_hinge(seed=seed, wobble_rms=0.4, **kw)
            same = simulate_hinge(seed=seed, axis1=(0, 0, 1), lever1=(0.1, 0.1, 0.1), **kw)
            shift = SHIFTS_S[seed % len(SHIFTS_S)]
            k = round(shift * kw["rate"])
            out[f"{label}|two recordings|{seed}"] = (a.gyr1, a.acc1, b.gyr2, b.acc2, kw["rate"])
            out[f"{label}|out of sync|{seed}"] = (
                a.gyr1[k:],
                a.acc1[k:],
                a.gyr2[:-k],
                a.acc2[:-k],
                kw["rate"],
            )
            out[f"{label}|3-DoF joint|{seed}"] = (
                ball.gyr1,
                ball.acc1,
                ball.gyr2,
                ball.acc2,
                kw["rate"],
            )
            out[f"{label}|one segment|{seed}"] = (a.gyr1, a.acc1, same.gyr1, same.acc1, kw["rate"])
    return out


def openaxes_not_hinge(root: Path) -> dict[str, tuple[np.ndarray, ...]]:
    """OpenAXES pairs that are not a hinge: circle-200 (files not recorded together), each
    circle with the radius IMU shifted by 0.5, 2 and 5 s, and the carpus IMU of one circle with
    the radius IMU of the next (mixed)."""
    rate = bench_axes.OPENAXES_RATE
    d = {n: bench_axes.load_openaxes(root / "openaxes" / n) for n in bench_axes.OPENAXES}
    u = bench_axes.load_openaxes(root / "openaxes-unsynced" / bench_axes.UNSYNCED)
    out = {
        f"openaxes|unsynced|{bench_axes.UNSYNCED}": (
            u["gyr_carpus"],
            u["acc_carpus"],
            u["gyr_radius"],
            u["acc_radius"],
            rate,
        )
    }
    names = list(d)
    for i, n in enumerate(names):
        x = d[n]
        for shift in (0.5, 2.0, 5.0):
            k = round(shift * rate)
            out[f"openaxes|shifted|{n} {shift:g} s"] = (
                x["gyr_carpus"][k:], x["acc_carpus"][k:], x["gyr_radius"][:-k],
                x["acc_radius"][:-k], rate,
            )  # fmt: skip
        y = d[names[(i + 1) % len(names)]]
        m = min(len(x["gyr_carpus"]), len(y["gyr_radius"]))
        out[f"openaxes|mixed|{n} + {names[(i + 1) % len(names)]}"] = (
            x["gyr_carpus"][:m], x["acc_carpus"][:m], y["gyr_radius"][:m], y["acc_radius"][:m],
            rate,
        )  # fmt: skip
    return out


def not_hinge(seeds: int, root: Path | None) -> bool:
    """Feed each pair that is not a hinge to ``HingeTracker`` without axes; count the pairs
    with any output, on provisional or converged axes. True when none has output."""
    print(
        f"## Pairs that are not a hinge: any online output? ({seeds} seeds per simulated kind; "
        f"provisional_std_deg {PROVISIONAL_DEG[0]:g})\n"
    )
    cases = not_hinge_cases(seeds)
    if root is not None and (root / "openaxes-unsynced").is_dir():
        cases.update(openaxes_not_hinge(root))
    settings = Settings()
    settings = replace(
        settings, axes=replace(settings.axes, provisional_std_deg=PROVISIONAL_DEG[0])
    )
    rows: dict[tuple[str, str], list[int]] = {}
    told: dict[tuple[str, str], int] = {}
    for name, (g1, a1, g2, a2, rate) in cases.items():
        family, kind, _ = name.split("|")
        tr = HingeTracker(rate, settings=settings)
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            out = tr.update_batch(g1, a1, g2, a2)
        row = rows.setdefault((family, kind), [0, 0, 0, 0])
        row[0] += 1
        finite = np.isfinite(out[:, 0])
        if finite.any():
            row[1] += 1
            first = int(np.argmax(finite)) / rate
            conv = tr.axes_converged_at
            row[2 if conv is None or first < conv else 3] += 1
            print(f"  OUTPUT: {name.replace('|', ' ')} from {first:.1f} s (converged {conv})")
        if any(
            ("not a hinge pair" in str(w.message) or "move as one" in str(w.message)) for w in said
        ):
            told[(family, kind)] = told.get((family, kind), 0) + 1
    print(
        f"\n{'pairs':<30}{'n':>4}{'output':>8}{'on prov.':>10}{'on conv.':>10}"
        f"{'said so (not a hinge / as one)':>32}"
    )
    total = 0
    for (family, kind), (n, with_out, prov, conv) in rows.items():
        total += with_out
        said = told.get((family, kind), 0)
        print(f"{family + ' ' + kind:<30}{n:>4}{with_out:>8}{prov:>10}{conv:>10}{said:>32}")
    print(f"\npairs with output: {total} of {len(cases)}\n")
    return total == 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=SHARED, help="the shared folder (with data/)")
    ap.add_argument("--seeds", type=int, default=10, help="seeds per simulated robot-like case")
    ap.add_argument("--log", default=None, help="print every refresh of recordings matching")
    ap.add_argument(
        "--provisional",
        type=float,
        default=PROVISIONAL_DEG[0],
        help="AxisSettings.provisional_std_deg (deg; default the library's, %(default)g)",
    )
    ap.add_argument(
        "--not-hinge-seeds",
        type=int,
        default=20,
        help="seeds per kind of simulated pair that is not a hinge (0: skip that section)",
    )
    args = ap.parse_args(argv)
    PROVISIONAL_DEG[0] = args.provisional
    root = args.shared / "data"
    have = (root / "diodem" / "trial1").is_dir() and (root / "openaxes").is_dir()
    if have:
        real(root, args.log)
    else:
        print(f"no recordings at {root}; real-data sections skipped\n")
    simulated(args.seeds, args.log)
    ok = True
    if args.not_hinge_seeds > 0:
        ok = not_hinge(args.not_hinge_seeds, root if have else None)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
