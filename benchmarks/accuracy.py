"""Accuracy on the real recordings in ../shared/data: KC (offline, causal), 6D, 9D, oracle floor.

Usage: ``python benchmarks/accuracy.py [--shared PATH] [--qmt]``

Prints, per DIODEM group (rigid / nonrigid IMUs) and hinge pair, mean / max error (deg) after
the first 5 s (``shared/data/README.md``), the heading-oracle floor and KC's excess over it,
against the time-aligned truth: the optical truth's time offset is estimated from the rigid
IMUs' gyroscopes and the OMC segment orientations (:mod:`magfree.evaluation.sync`, all five
segments) and
applied to both groups (the soft-tissue sensors share the rigid sensors' clock; estimated from
them directly the foam's own delay biases it, so that figure is printed only for comparison).
With ``--qmt`` (``pip install '.[bench]'``) the reference implementation's
``headingCorrection`` (1d_corr) runs on the same offline VQF orientations (``qmt``) and on the
online ones the causal tracker uses (``qmt_online``); qmt interpolates between its estimates
(up to 1 s ahead), so ``qmt_causal`` holds each estimate instead: the like-for-like causal
comparison.
The causal excess is over the floor of the online orientations; the summary also gives it over
the README's floor (offline VQF), which includes the online filter's own inclination errors.

Both declared mountings (``Settings.mount``) are scored on every pair: ``rigid`` (the default,
``quat_rel`` of eq. 1: the columns ``kc``, ``kc_causal`` and the baselines) and ``soft``
(``quat_rel`` projected onto the hinge: ``soft``, ``soft_causal``), each offline and causal —
on the rigid sensors and on the soft-tissue ones alike, so that the price of declaring the wrong
mount shows too. The floor bounds corrections of the heading only; a soft mount can go below it.

First, without any recording: the simulated RepoIMU-like pendulum (``simulate.PENDULUM_MOTION``:
a planar double pendulum swinging about a fixed horizontal pivot, 100 Hz, 60 s, given axes; 10
seeds), offline and causal, over its heading-oracle floor (issue 11's target: offline within
0.1° of the floor).

With ``--estimated``, also the axes estimated from the motion (issue 13's DIODEM target: offline
≤ 0.3° rigid / ≤ 1.0° soft tissue above the floor, no pair worse than qmt + Olsson or RING):
offline, both mounts declared, beside qmt's 1d_corr with Olsson's axes (``benchmarks/axes.py``
has the causal figures and the axes' angles). qmt's 1d_corr takes one axis for both sensors
(Olsson's axis1), which for DIODEM's nominally aligned sensors is near the nominal segment axes.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import magfree
from magfree import quat
from magfree.app.runner import compare
from magfree.evaluation import evaluate
from magfree.inputs.quality import MagfreeWarning
from magfree.io.diodem import HINGE_PAIRS, read_diodem, truth_offset
from magfree.io.recording import RecordingSpec, load
from magfree.io.truth import read_truth_diodem_file
from magfree.sim.simulate import PENDULUM_MOTION, SimConfig, simulate_hinge
from magfree.stages import joint


def truth_on_imu_timebase(
    omc, a: str, b: str, rate: float, n: int, offset_s: float = 0.0
) -> np.ndarray:
    """``q_truth = inverse(q_a) ⊗ q_b`` slerped from the OMC rate onto the IMU samples, the
    truth for IMU time ``t`` read at ``t + offset_s``."""
    t_imu = np.arange(n) / rate + offset_s
    t_omc = np.arange(omc.n) / omc.rate
    qa = quat.resample(t_omc, omc.quat(a), t_imu)
    qb = quat.resample(t_omc, omc.quat(b), t_imu)
    return quat.multiply(quat.conj(qa), qb)


def qmt_1d_corr(
    gyr1, gyr2, q1, q2, rate, axis, hold: bool = False, constraint: str = "1d_corr"
) -> np.ndarray | None:
    """qmt's headingCorrection (1d_corr) on the given orientations, or None without qmt.

    qmt estimates δ once per second on a backward window and interpolates linearly between the
    estimates, so each sample also uses the next estimate (up to 1 s ahead). ``hold``: instead
    hold each estimate until the next one (strictly causal). ``axis`` ``(3,)`` for a hinge, or
    ``(2, 3)`` (one axis per row) with ``constraint="euler"``, qmt's working 2D method.
    """
    try:
        import qmt
    except ImportError:
        return None
    t = np.arange(len(q1)) / rate
    settings = {"constraint": constraint}
    axis = np.asarray(axis, float)
    if not hold:
        out = qmt.headingCorrection(gyr1, gyr2, q1, q2, t, axis, None, estSettings=settings)
        return quat.multiply(quat.conj(q1), out[0])
    debug = qmt.headingCorrection(
        gyr1, gyr2, q1, q2, t, axis, None, estSettings=settings, debug=True
    )[-1]
    starts = np.asarray(debug["starts"])
    delta_est = np.asarray(debug["uninterpolated"]["deltaFilt"]).ravel()
    k = np.clip(np.searchsorted(starts, np.arange(len(q1)), side="right") - 1, 0, None)
    delta = delta_est[k]
    return joint.relative_orientation(q1, q2, delta)


def aligned_offset(root: Path) -> float:
    """The truth's time offset of the recording in ``root`` (from the rigid IMUs), s."""
    return truth_offset(
        read_diodem(root / "imu_rigid.csv"), read_diodem(root / "omc.csv")
    ).checked()


COMPARED = {
    "floor": "floor",
    "kc": "KC",
    "kc_causal": "KC causal",
    "floor_causal": "floor causal",
    "6d": "6D + initial pose",
    "9d": "9D",
}
"""Columns that are the rows of ``magfree evaluate`` (``magfree.app.runner.compare``)."""


def pair_recording(root: Path, kind: str, a: str, b: str, offset_s: float):
    """Segments ``a``, ``b`` of ``imu_{kind}.csv`` as ``magfree evaluate`` reads them
    (``Aligned``), and their truth on its samples, read ``offset_s`` late."""
    aligned = load(RecordingSpec(inputs=(root / f"imu_{kind}.csv",), segments=(a, b)))
    truth = read_truth_diodem_file(root / "omc.csv", (a, b)).synced(aligned, offset_s).quat_rel
    return aligned, truth


def run_group(root: Path, kind: str, use_qmt: bool, offset_s: float | None = None) -> list[dict]:
    """Rows per hinge pair; ``offset_s``: the truth's time offset (default: estimated)."""
    if offset_s is None:
        offset_s = aligned_offset(root)
    rows = []
    for a, b, axis in HINGE_PAIRS:
        rec, qt = pair_recording(root, kind, a, b, offset_s)
        row = {"pair": f"{a}-{b}"}
        table = {r.method: r.summary for r in compare(rec, qt, axis, axis, row["pair"])}
        row.update({key: table[method] for key, method in COMPARED.items()})

        def score(q_rel, qt=qt, rate=rec.rate):
            return evaluate.summarize(evaluate.orientation_error_deg(qt, q_rel), rate)

        g1, a1, g2, a2 = rec.gyr1, rec.acc1, rec.gyr2, rec.acc2
        t0 = time.perf_counter()
        kc = magfree.track(g1, a1, g2, a2, rec.rate, axis, axis)
        row["time"] = time.perf_counter() - t0
        kcc = magfree.track(g1, a1, g2, a2, rec.rate, axis, axis, causal=True)
        # the declared soft mount: q_S1_S2 projected onto the hinge (Settings.mount)
        soft = magfree.Settings(mount="soft")
        kcs = magfree.track(g1, a1, g2, a2, rec.rate, axis, axis, settings=soft)
        kcsc = magfree.track(g1, a1, g2, a2, rec.rate, axis, axis, causal=True, settings=soft)
        row["soft"] = score(kcs.quat_rel_segments)
        row["soft_causal"] = score(kcsc.quat_rel_segments)
        # the given (nominal) axes as given, not refined from the motion: the figures before
        # the refinement (magfree.stages.axes_refine), and how far it moved them
        nominal = magfree.Settings(axes_refine=False)
        row["given"] = score(
            magfree.track(g1, a1, g2, a2, rec.rate, axis, axis, settings=nominal).quat_rel
        )
        row["given_causal"] = score(
            magfree.track(g1, a1, g2, a2, rec.rate, axis, axis, True, settings=nominal).quat_rel
        )
        row["refined"] = _refined_words(kc.axes_refinement)
        row["refined_causal"] = _refined_words(kcc.axes_refinement)
        if use_qmt:
            q_qmt = qmt_1d_corr(g1, g2, kc.quat1, kc.quat2, rec.rate, axis)
            row["qmt"] = score(q_qmt) if q_qmt is not None else None
            # the same on the online (causal) orientations: the like-for-like causal comparison
            q_qmt = qmt_1d_corr(g1, g2, kcc.quat1, kcc.quat2, rec.rate, axis)
            row["qmt_online"] = score(q_qmt) if q_qmt is not None else None
            # ... and with each estimate held until the next one (no look-ahead): causal
            q_qmt = qmt_1d_corr(g1, g2, kcc.quat1, kcc.quat2, rec.rate, axis, hold=True)
            row["qmt_causal"] = score(q_qmt) if q_qmt is not None else None
        rows.append(row)
    return rows


def _refined_words(ref) -> str:
    """How far the refinement moved the nominal axes (deg, axis1/axis2), or "kept"."""
    if ref is None or not np.isfinite(ref.moved_deg).all():
        return "kept"
    moved = "/".join(f"{m:.1f}" for m in ref.moved_deg)
    what = "" if ref.refined else (" contradicted" if ref.contradicted else " not identified")
    return f"{moved}±{np.max(ref.std_deg):.1f}{' kept' + what if not ref.refined else ''}"


def pendulum(use_qmt: bool, seeds: range = range(10)) -> None:
    """The simulated RepoIMU-like pendulum: mean error and floor per seed, offline and causal."""
    print(
        "simulated RepoIMU-like pendulum (simulate.PENDULUM_MOTION, 100 Hz, 60 s, given axes); "
        "mean / max error in deg after the first 5 s"
    )
    print(f"{'seed':<6}{'floor':>14}{'kc':>14}{'floor c':>14}{'kc causal':>14}{'qmt':>16}")
    ex, exc = [], []
    for seed in seeds:
        # both sensors mounted alike (the hinge along the same coordinates in S1 and S2), as
        # RepoIMU's, and as qmt's 1d_corr needs (it takes one axis for both sensors)
        rec = simulate_hinge(
            duration=60.0, rate=100.0, seed=seed, axis2=SimConfig().axis1, **PENDULUM_MOTION
        )
        g1, a1, g2, a2 = rec.gyr1, rec.acc1, rec.gyr2, rec.acc2
        cells = []
        for causal in (False, True):
            r = magfree.track(g1, a1, g2, a2, rec.rate, rec.axis1, rec.axis2, causal=causal)
            floor = evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
            for q in (floor, r.quat_rel):
                cells.append(
                    evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, q), 100.0)
                )
            if not causal and use_qmt:
                q_qmt = qmt_1d_corr(g1, g2, r.quat1, r.quat2, rec.rate, rec.axis1)
        qmt_cell = "—"
        if use_qmt and q_qmt is not None:
            qmt_cell = str(
                evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, q_qmt), 100.0)
            )
        ex.append(cells[1].mean - cells[0].mean)
        exc.append(cells[3].mean - cells[2].mean)
        print(f"{seed:<6}" + "".join(f"{c!s:>14}" for c in cells) + f"{qmt_cell:>16}")
    print(
        f"excess over the floor: offline mean {np.mean(ex):.3f}° (worst {np.max(ex):.3f}°), "
        f"causal mean {np.mean(exc):.3f}° (worst {np.max(exc):.3f}°); target offline ≤ 0.1°: "
        f"{'met' if np.max(ex) <= 0.1 else 'not met'}\n"
    )


def estimated_axes(root: Path, kind: str, offset_s: float, use_qmt: bool) -> None:
    """Axes estimated from the motion, offline, mount rigid and soft, per pair (issue 13)."""
    print(f"## {kind}, axes estimated from the motion (offline; excess over the floor)")
    print(
        f"{'pair':<10}{'floor':>14}{'mount rigid':>14}{'mount soft':>14}{'qmt+Olsson':>14}"
        f"{'RING':>7}{'ex rigid':>9}{'ex soft':>9}"
    )
    from axes import RING, olsson  # benchmarks/axes.py (which imports this module)

    ex, exs, worse = [], [], []
    for (a, b, _), ring in zip(HINGE_PAIRS, RING[kind], strict=True):
        rec, qt = pair_recording(root, kind, a, b, offset_s)
        g1, a1, g2, a2 = rec.gyr1, rec.acc1, rec.gyr2, rec.acc2

        def score(q_rel, qt=qt, rate=rec.rate):
            return evaluate.summarize(evaluate.orientation_error_deg(qt, q_rel), rate)

        r = magfree.track(g1, a1, g2, a2, rec.rate)
        rs = magfree.track(g1, a1, g2, a2, rec.rate, settings=magfree.Settings(mount="soft"))
        floor = score(evaluate.oracle_quat_rel(r.quat1, r.quat2, qt))
        rig, soft = score(r.quat_rel), score(rs.quat_rel_segments)
        peer, cell = ring, "—"
        if use_qmt:
            o1, _ = olsson(a1, a2, g1, g2)
            q_qmt = score(qmt_1d_corr(g1, g2, r.quat1, r.quat2, rec.rate, o1))
            peer, cell = min(peer, q_qmt.mean), str(q_qmt)
        ex.append(rig.mean - floor.mean)
        exs.append(soft.mean - floor.mean)
        worse.append(min(rig.mean, soft.mean) > peer)
        print(
            f"{a}-{b:<6}{floor!s:>14}{rig!s:>14}{soft!s:>14}{cell:>14}{ring:>7.2f}"
            f"{ex[-1]:>9.2f}{exs[-1]:>9.2f}"
        )
    target = 0.3 if kind == "rigid" else 1.0
    print(
        f"average excess: mount rigid {np.mean(ex):.2f}°, mount soft {np.mean(exs):.2f}° "
        f"(target ≤ {target:g}°); pairs worse than qmt+Olsson or RING under both mounts: "
        f"{sum(worse)} of {len(worse)}{'' if use_qmt else ' (RING only: no --qmt)'}\n"
    )


def main(argv: list[str] | None = None) -> int:
    warnings.simplefilter("ignore", MagfreeWarning)  # the tables say what matters here
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared"
    )
    ap.add_argument("--qmt", action="store_true", help="also run qmt headingCorrection (1d_corr)")
    ap.add_argument("--no-pendulum", action="store_true", help="skip the simulated pendulum")
    ap.add_argument(
        "--estimated", action="store_true", help="also the axes estimated from the motion"
    )
    args = ap.parse_args(argv)
    if not args.no_pendulum:
        pendulum(args.qmt)
    root = args.shared / "data" / "diodem" / "trial1"
    if not root.is_dir():
        print(f"accuracy: no recordings at {root}; nothing to measure", file=sys.stderr)
        return 0
    offset = aligned_offset(root)
    omc = read_diodem(root / "omc.csv")
    for kind in ("rigid", "nonrigid"):
        est = truth_offset(read_diodem(root / f"imu_{kind}.csv"), omc)
        print(f"truth time offset from the {kind} IMUs: {est}")
    print(
        f"DIODEM trial1, known axes, truth read at IMU time + {1e3 * offset:.1f} ms (from the "
        "rigid IMUs, both groups); mean / max error in deg after the first 5 s\n"
    )
    for kind in ("rigid", "nonrigid"):
        rows = run_group(root, kind, args.qmt, offset)
        cols = ["floor", "kc", "kc_causal", "floor_causal", "soft", "soft_causal"]
        cols += ["given", "given_causal", "6d", "9d"] + (
            ["qmt", "qmt_online", "qmt_causal"] if args.qmt else []
        )
        print(f"## {kind} (kc: mount rigid; soft: mount soft)")
        print(
            f"{'pair':<10}"
            + "".join(f"{c:>14}" for c in cols)
            + f"{'excess':>8}{'excess c':>9}{'soft ex':>8}{'soft exc':>9}"
        )
        for row in rows:
            cells = "".join(f"{str(row[c]) if row.get(c) else '—':>14}" for c in cols)
            ex = row["kc"].mean - row["floor"].mean
            exc = row["kc_causal"].mean - row["floor_causal"].mean
            sx = row["soft"].mean - row["floor"].mean
            sxc = row["soft_causal"].mean - row["floor_causal"].mean
            print(f"{row['pair']:<10}{cells}{ex:>8.2f}{exc:>9.2f}{sx:>8.2f}{sxc:>9.2f}")
            print(
                f"{'':<10}axes refined (moved deg axis1/axis2 ± std): offline {row['refined']}, "
                f"causal {row['refined_causal']}"
            )
        ex = np.mean([r["kc"].mean - r["floor"].mean for r in rows])
        exc = np.mean([r["kc_causal"].mean - r["floor_causal"].mean for r in rows])
        exc_off = np.mean([r["kc_causal"].mean - r["floor"].mean for r in rows])
        gx = np.mean([r["given"].mean - r["floor"].mean for r in rows])
        gxc = np.mean([r["given_causal"].mean - r["floor_causal"].mean for r in rows])
        hx = np.mean([r["soft"].mean - r["floor"].mean for r in rows])
        hxc = np.mean([r["soft_causal"].mean - r["floor_causal"].mean for r in rows])
        below = sum(r["soft"].mean < r["floor"].mean for r in rows)
        below_c = sum(r["soft_causal"].mean < r["floor_causal"].mean for r in rows)
        line = (
            f"average excess over the floor, mount rigid: offline {ex:.2f}°, causal {exc:.2f}° "
            f"({exc_off:.2f}° over the offline floor); mount soft: offline {hx:.2f}°, causal "
            f"{hxc:.2f}°, below the floor on {below} (offline) and {below_c} (causal) of "
            f"{len(rows)} pairs; the nominal axes not refined (mount rigid) {gx:.2f}° offline, "
            f"{gxc:.2f}° causal"
        )
        if args.qmt and all(r.get("qmt") for r in rows):
            qx = np.mean([r["qmt"].mean - r["floor"].mean for r in rows])
            line += f"; qmt 1d_corr {qx:.2f}° over the floor; below qmt on every pair"
            for name, off, cau in (("rigid", "kc", "kc_causal"), ("soft", "soft", "soft_causal")):
                beats = all(r[off].mean < r["qmt"].mean for r in rows)
                beats_c = all(r[cau].mean < r["qmt_causal"].mean for r in rows)
                line += f", mount {name}: offline {beats}, causal (qmt_causal) {beats_c}"
        print(line + "\n")
    if args.estimated:
        for kind in ("rigid", "nonrigid"):
            estimated_axes(root, kind, offset, args.qmt)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
