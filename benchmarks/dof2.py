"""Two-degree-of-freedom joints on DIODEM trial1: accuracy beside the floor and qmt, and speed.

Usage: ``python benchmarks/dof2.py [--shared PATH] [--no-qmt] [--minutes M]``

Leaving out the middle sensor of the arm seg2 –x– seg3 –y– seg4 –z– seg5 gives two universal
joints (``shared/data/README.md``): seg2–seg4 (``j1 = x`` in seg2, ``j2 = y`` in seg4) and
seg3–seg5 (``j1 = y`` in seg3, ``j2 = z`` in seg5), for the rigid and the soft-tissue (foam)
sensors. Against the time-aligned truth (the rigid sensors' offset, :mod:`magfree.evaluation.sync`,
used for both groups; the helpers of ``benchmarks/accuracy.py``), mean / max error (deg) after
the first 5 s of

- ``floor``: the heading-oracle floor of the same offline 6D orientations (``floor_c``: of the
  online ones the causal tracker uses);
- ``offline``, ``causal``: ``magfree.track(..., dof=2)`` (``quat_rel``), and ``off_proj``,
  ``cau_proj``: its ``quat_rel_joint`` (projected onto the 2-DoF model, the sensors' motion
  beyond it removed: what a declared ``Settings(mount="soft")`` outputs); ``cau_given``: causal
  with the given axes kept (``Settings(axes_refine=False)``; ``causal`` refines them online,
  :mod:`magfree.tracking.online_two_axis_refine`, its verdict printed per case);
- ``qmt``: qmt's ``headingCorrection`` with the 2×3 joint and its working 2D method ``euler``
  on the same offline orientations; ``qmt_c``: on the online ones with each estimate held until
  the next (no look-ahead: the like-for-like causal comparison);
- ``middle``: the middle segment, seg3 (resp. seg4) truth relative to S1 against magfree's
  ``quat_middle``; ``mid_floor``: ``R(j1, α)`` with α taken from the truth itself (how far the
  real middle segment is from a rotation about the nominal axis);
- the causal start: when the causal output begins, and whether it was restarted on the other
  branch of δ (``magfree.stages.heading_two_axis_watch``).

RING is not installable here; its figures in the summary are quoted from issue 15.
Simulated universal joints (``--sim-seeds``, 3 min at 40 Hz each; ``--no-sim`` leaves them
out) beside DIODEM, the same columns without truth offsets: exact axes, soft tissue
(``wobble_rms`` 0.03 rad of each sensor's wobble on its segment), axes 2° and 4° off the real
ones (the first turned about their common normal) and both (soft tissue, axes 2° off), with how
many seeds had their axes refined causally: whether what helps on DIODEM helps where the
truth is exact.
Speed: ``track`` with ``dof=2`` (offline also without the angle estimate) against the hinge
tracker (``dof=1``) on the same arrays (the rigid seg2/seg4 signals tiled to ``--minutes`` at
40 Hz, and a simulated universal joint of that length at 100 Hz), offline and causal (both also
without the angle estimate), best of 5 interleaved, and ``HingeTracker.update`` per sample (one
minute), best of 3; in CPU time of the process (single-threaded code; the wall clock of a
shared machine counts the other jobs too).

The table's ``axes angle`` is the angle between the axes estimated from the motion (± its
std, and whether it was used, ``magfree.stages.two_axis_angle``); ``off_nominal`` is the
offline error with the given (nominal) angle, ``Settings(axes_angle_estimate=False)``, and
``off_given`` the offline error with the given axes (not refined from the motion,
``Settings(axes_refine=False)``; ``magfree.stages.two_axis_refine``). Below the table, per case,
the refinement and the fixed axes that best fit the optical truth itself (its residual and the
quarters' scatter: how well the real joint fits one two-axis joint with fixed axes; the truth
is in the marker frames, so any IMU-to-marker misalignment enters the estimate's distance).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import magfree
from magfree import quat
from magfree.evaluation import evaluate
from magfree.inputs.quality import MagfreeWarning
from magfree.io.diodem import read_diodem
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes_sign import angle_deg
from magfree.stages.two_axis import TwoAxisJoint

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy  # the DIODEM helpers of benchmarks/accuracy.py

CASES = (
    ("seg2", "seg4", "seg3", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ("seg3", "seg5", "seg4", (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
)
GROUPS = (("rigid", "rigid"), ("nonrigid", "soft"))
RING = {"rigid": (4.68, 3.78), "soft": (8.71, 5.58)}  # (quat_rel, middle) mean °, issue 15
# the speed in CPU time of this process: the code is single-threaded, and on a machine shared
# with other jobs the wall clock counts their time too
CLOCK = time.process_time
COLUMNS = (
    "floor",
    "off_nominal",
    "off_given",
    "offline",
    "off_proj",
    "qmt",
    "floor_c",
    "cau_given",
    "causal",
    "cau_proj",
    "qmt_c",
    "middle",
    "mid_floor",
)


def run_case(root: Path, imu, omc, offset_s: float, case, use_qmt: bool) -> dict:
    a, b, mid, j1, j2 = case
    g1, a1 = imu.vector(a, "gyr"), imu.vector(a, "acc")
    g2, a2 = imu.vector(b, "gyr"), imu.vector(b, "acc")
    qt = accuracy.truth_on_imu_timebase(omc, a, b, imu.rate, imu.n, offset_s)
    q_mid = accuracy.truth_on_imu_timebase(omc, a, mid, imu.rate, imu.n, offset_s)

    def score(q, truth=qt):
        return evaluate.summarize(evaluate.orientation_error_deg(truth, q), imu.rate)

    off = magfree.track(g1, a1, g2, a2, imu.rate, axis1=j1, axis2=j2, dof=2)
    nominal = magfree.Settings(axes_angle_estimate=False)
    off_nom = magfree.track(g1, a1, g2, a2, imu.rate, j1, j2, dof=2, settings=nominal)
    given = magfree.Settings(axes_refine=False)
    off_given = magfree.track(g1, a1, g2, a2, imu.rate, j1, j2, dof=2, settings=given)
    cau = magfree.track(g1, a1, g2, a2, imu.rate, axis1=j1, axis2=j2, dof=2, causal=True)
    cau_given = magfree.track(g1, a1, g2, a2, imu.rate, j1, j2, dof=2, causal=True, settings=given)
    row = {
        "case": f"{a}-{b}",
        "floor": score(evaluate.oracle_quat_rel(off.quat1, off.quat2, qt)),
        "off_nominal": score(off_nom.quat_rel),
        "off_given": score(off_given.quat_rel),
        "offline": score(off.quat_rel),
        "off_proj": score(off.quat_rel_joint),
        "floor_c": score(evaluate.oracle_quat_rel(cau.quat1, cau.quat2, qt)),
        "cau_given": score(cau_given.quat_rel),
        "causal": score(cau.quat_rel),
        "cau_proj": score(cau.quat_rel_joint),
        "middle": score(off.quat_middle, q_mid),
    }
    row["angle"] = off.axes_angle
    found = np.isfinite(cau.quat_rel[:, 0])  # the causal start, and a restart on the other branch
    row["start_c"] = float(np.argmax(found)) / imu.rate if found.any() else float("nan")
    row["restart_c"] = any("restarted on the other branch" in m for m in cau.warnings)
    row["refinement"] = off.axes_refinement
    row["refinement_c"] = cau.axes_refinement
    row["truth_fit"] = truth_axes(qt, np.array(j1), np.array(j2))
    f = off.axes_refinement
    row["truth_fit_vs_estimate"] = (
        angle_deg(row["truth_fit"][0], f.estimate1),
        angle_deg(row["truth_fit"][1], f.estimate2),
    )
    joint = TwoAxisJoint(j1, j2)
    alpha_true = joint.angles_and_residual(qt)[0][:, 0]
    row["mid_floor"] = score(joint.quat_middle(alpha_true), q_mid)
    if use_qmt:
        axes = np.array([j1, j2])
        q = accuracy.qmt_1d_corr(g1, g2, off.quat1, off.quat2, imu.rate, axes, constraint="euler")
        row["qmt"] = score(q) if q is not None else None
        q = accuracy.qmt_1d_corr(
            g1, g2, cau.quat1, cau.quat2, imu.rate, axes, hold=True, constraint="euler"
        )
        row["qmt_c"] = score(q) if q is not None else None
    return row


def truth_axes(q_truth: np.ndarray, j1: np.ndarray, j2: np.ndarray, parts: int = 4):
    """The fixed axes that best fit the optical truth itself (``j1 · R_k j2 = cos θ``, least
    squares from the nominal axes): ``(axis1, axis2, angle_deg, rms_deg, quarters_deg)``, the
    residual's RMS (deg of ``cos``) and the largest angle between a quarter's fit and the
    whole's per axis: how far the real joint is from one two-axis joint with fixed axes."""
    ok = np.isfinite(q_truth).all(axis=1)
    R = quat.to_matrix(q_truth[ok][::4])

    def basis(j):
        u = np.cross(j, np.eye(3)[int(np.argmin(np.abs(j)))])
        u /= np.linalg.norm(u)
        return np.column_stack((u, np.cross(j, u)))

    e1, e2 = basis(j1), basis(j2)

    def axes(p):
        a1, a2 = j1 + e1 @ p[:2], j2 + e2 @ p[2:4]
        return a1 / np.linalg.norm(a1), a2 / np.linalg.norm(a2)

    def fit(Rs, p0):
        def res(p):
            a1, a2 = axes(p)
            return np.einsum("i,kij,j->k", a1, Rs, a2) - p[4]

        sol = least_squares(res, p0)
        return sol.x, res(sol.x)

    p, r = fit(R, np.zeros(5))
    a1, a2 = axes(p)
    worst = np.zeros(2)
    for rs in np.array_split(R, parts):
        b1, b2 = axes(fit(rs, p)[0])
        worst = np.maximum(worst, [angle_deg(a1, b1), angle_deg(a2, b2)])
    rms = float(np.degrees(np.sqrt(np.mean(r * r))))
    return a1, a2, float(np.degrees(np.arccos(np.clip(p[4], -1, 1)))), rms, worst


def _speed_inputs(imu, minutes: float):
    """The speed inputs: DIODEM's rigid seg2/seg4 signals tiled to ``minutes`` (40 Hz) and a
    simulated universal joint of that length at 100 Hz; each with its axes."""
    n = int(minutes * 60 * imu.rate)
    tiled = [
        np.ascontiguousarray(np.resize(imu.vector(s, k), (n, 3)))
        for s in ("seg2", "seg4")
        for k in ("gyr", "acc")
    ]
    yield f"DIODEM tiled, {imu.rate:g} Hz", tiled, imu.rate, (1.0, 0, 0), (0, 1.0, 0)
    rec = simulate_hinge(duration=60.0 * minutes, rate=100.0, seed=3, dof=2)
    arrays = [rec.gyr1, rec.acc1, rec.gyr2, rec.acc2]
    yield "simulated, 100 Hz", arrays, rec.rate, tuple(rec.axis1), tuple(rec.axis2)


def speed(imu, minutes: float) -> list[tuple[str, dict]]:
    """Best-of-5 seconds (the runs interleaved) of track() dof=2 (also without the angle
    estimate) and dof=1 on the same arrays, offline and causal, and of HingeTracker.update."""
    out = []
    no_angle = magfree.Settings(axes_angle_estimate=False)
    # the hinge runs time the tracker on a two-axis joint's arrays: its input checks would
    # refuse them as no hinge (inputs.hinge_match), so they are left out of those runs
    hinge = magfree.Settings(check_units=False)
    for name, arrays, rate, j1, j2 in _speed_inputs(imu, minutes):
        runs = {
            (False, 1): dict(axis1=j1, axis2=j1, settings=hinge),
            (False, 2): dict(axis1=j1, axis2=j2, dof=2),
            (False, "2-"): dict(axis1=j1, axis2=j2, dof=2, settings=no_angle),
            (True, 1): dict(axis1=j1, axis2=j1, causal=True, settings=hinge),
            (True, 2): dict(axis1=j1, axis2=j2, dof=2, causal=True),
            (True, "2-"): dict(axis1=j1, axis2=j2, dof=2, causal=True, settings=no_angle),
        }
        best = dict.fromkeys(runs, np.inf)
        for _ in range(5):
            for key, kw in runs.items():
                t0 = CLOCK()
                magfree.track(*arrays, rate, **kw)
                best[key] = min(best[key], CLOCK() - t0)
        k = int(60 * rate)  # per sample: one minute through HingeTracker.update()
        rows = [tuple(a[i] for a in arrays) for i in range(k)]
        for dof, axes in ((1, (j1, j1)), (2, (j1, j2))):
            b = np.inf
            for _ in range(3):
                tr = magfree.HingeTracker(rate, *axes, hinge if dof == 1 else None, dof=dof)
                t0 = CLOCK()
                for row in rows:
                    tr.update(*row)
                b = min(b, CLOCK() - t0)
            best[("update", dof)] = b / k
        out.append((name, best))
    return out


SIM_CASES = (
    ("exact axes", {}, 0.0),
    ("soft tissue (wobble 0.03 rad)", {"wobble_rms": 0.03}, 0.0),
    ("axes 2° off", {}, 2.0),
    ("axes 4° off", {}, 4.0),
    ("soft tissue, axes 2° off", {"wobble_rms": 0.03}, 2.0),
)
SIM_COLUMNS = ("floor", "offline", "off_proj", "floor_c", "cau_given", "causal", "cau_proj")


def sim_case(seed: int, overrides: dict, off_deg: float) -> dict[str, float]:
    """One simulated universal joint (3 min, 40 Hz): the mean errors of ``SIM_COLUMNS``."""
    rec = simulate_hinge(duration=180.0, rate=40.0, seed=seed, dof=2, **overrides)
    a1, a2 = np.asarray(rec.axis1), np.asarray(rec.axis2)
    if off_deg:  # the first axis turned about the common normal of the two
        n = np.cross(a1, a2)
        a1 = quat.rotate(quat.from_axis_angle(n / np.linalg.norm(n), np.radians(off_deg)), a1)

    def score(q) -> float:
        return evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, q), rec.rate).mean

    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, a1, a2)
    off = magfree.track(*args, dof=2)
    cau = magfree.track(*args, dof=2, causal=True)
    given = magfree.Settings(axes_refine=False)
    cau_given = magfree.track(*args, dof=2, causal=True, settings=given)
    return {
        "refined_c": float(cau.axes_refinement.refined),
        "floor": score(evaluate.oracle_quat_rel(off.quat1, off.quat2, rec.quat_rel)),
        "offline": score(off.quat_rel),
        "off_proj": score(off.quat_rel_joint),
        "floor_c": score(evaluate.oracle_quat_rel(cau.quat1, cau.quat2, rec.quat_rel)),
        "cau_given": score(cau_given.quat_rel),
        "causal": score(cau.quat_rel),
        "cau_proj": score(cau.quat_rel_joint),
    }


def sim_table(seeds: int) -> None:
    """The simulated cases' mean errors over ``seeds`` seeds, printed as a table."""
    print(
        f"\nsimulated universal joints, mean error (deg) over seeds 0–{seeds - 1}, 3 min, 40 Hz:\n"
    )
    print(f"| case | {' | '.join(SIM_COLUMNS)} | refined causally |")
    print("|" + "---|" * (len(SIM_COLUMNS) + 2))
    for name, overrides, off_deg in SIM_CASES:
        runs = [sim_case(seed, overrides, off_deg) for seed in range(seeds)]
        cells = " | ".join(f"{np.mean([r[c] for r in runs]):.2f}" for c in SIM_COLUMNS)
        refined = int(sum(r["refined_c"] for r in runs))
        print(f"| {name} | {cells} | {refined}/{seeds} |")


def _fmt(s) -> str:
    return "—" if s is None else f"{s.mean:.2f} / {s.max:.1f}"


def main(argv: list[str] | None = None) -> int:
    warnings.simplefilter("ignore", MagfreeWarning)  # the tables say what matters here
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--shared", type=Path, default=Path(__file__).resolve().parents[1].parent / "shared"
    )
    ap.add_argument("--no-qmt", action="store_true", help="leave out qmt's 2D euler")
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the speed input")
    ap.add_argument("--no-sim", action="store_true", help="leave out the simulated cases")
    ap.add_argument("--sim-seeds", type=int, default=3, help="seeds per simulated case")
    args = ap.parse_args(argv)
    root = args.shared / "data" / "diodem" / "trial1"
    if not (root / "omc.csv").is_file():
        print(f"DIODEM trial1 not found at {root}", file=sys.stderr)
        return 1
    omc = read_diodem(root / "omc.csv")
    offset = accuracy.aligned_offset(root)
    print(f"truth offset (rigid IMUs): {1000 * offset:.1f} ms, used for both groups")
    rows = {}
    for kind, label in GROUPS:
        imu = read_diodem(root / f"imu_{kind}.csv")
        rows[label] = [run_case(root, imu, omc, offset, c, not args.no_qmt) for c in CASES]
    head = f"| group | case | axes angle (deg) | {' | '.join(COLUMNS)} |"
    print("\nmean / max error, deg (after the first 5 s)\n")
    print(head)
    print("|" + "---|" * (len(COLUMNS) + 3))
    for label, group in rows.items():
        for r in group:
            cells = " | ".join(_fmt(r.get(c)) for c in COLUMNS)
            a = r["angle"]
            angle = f"{a.estimate_deg:.2f} ± {a.std_deg:.2f} ({a.method})"
            print(f"| {label} | {r['case']} | {angle} | {cells} |")
    print("\ncausal start (s; the global search on the first seconds, then watched):")
    for label, group in rows.items():
        for r in group:
            again = ", restarted on the other branch" if r["restart_c"] else ""
            print(f"  {label} {r['case']}: {r['start_c']:.1f}{again}")
    print("\naxes refined from the motion (offline, magfree.stages.two_axis_refine):")
    for label, group in rows.items():
        for r in group:
            f = r["refinement"]
            m, sd = f.moved_deg, f.std_deg
            print(
                f"  {label} {r['case']}: moved {m[0]:.2f}°, {m[1]:.2f}° ± {sd[0]:.2f}°, "
                f"{sd[1]:.2f}° ({f.method}) {f.reason}"
            )
            fc = r["refinement_c"]
            print(f"    causal (online, tracking.online_two_axis_refine): {fc.summary()}")
            t1, t2, ang, rms, worst = r["truth_fit"]
            tv = r["truth_fit_vs_estimate"]
            print(
                f"    the axes fitting the optical truth itself: {angle_deg(t1, f.given1):.2f}°, "
                f"{angle_deg(t2, f.given2):.2f}° off nominal, {ang:.2f}° apart, residual "
                f"{rms:.2f}° RMS, quarters up to {worst[0]:.2f}°, {worst[1]:.2f}° apart; the "
                f"estimate {tv[0]:.2f}°, {tv[1]:.2f}° from them"
            )
    print("\ngroup means (deg) and the targets of issue 15:")
    for label, group in rows.items():

        def mean(col, group=group):
            vals = [r[col].mean for r in group if r.get(col) is not None]
            return float(np.mean(vals)) if vals else float("nan")

        ring, ring_mid = RING[label]
        off_target = 1.0 if label == "rigid" else mean("floor") + 1.5
        cau_target = mean("floor") + (0.9 if label == "rigid" else 2.0)
        print(
            f"  {label}: floor {mean('floor'):.2f}, offline {mean('offline'):.2f} "
            f"(target ≤ {off_target:.2f}), projected {mean('off_proj'):.2f}, causal "
            f"{mean('causal'):.2f} (target ≤ {cau_target:.2f}; projected, mount soft "
            f"{mean('cau_proj'):.2f}), qmt euler {mean('qmt'):.2f} "
            f"(causal {mean('qmt_c'):.2f}), RING {ring:.2f} (from the issue); middle "
            f"{mean('middle'):.2f} (its truth floor {mean('mid_floor'):.2f}; target rigid ≤ 2.7, "
            f"RING {ring_mid:.2f} from the issue)"
        )
    print("\ncausal below qmt 2D euler causal (issue 15), per case:")
    for label, group in rows.items():
        for r in group:
            q = r.get("qmt_c")
            if q is None:
                continue
            print(
                f"  {label} {r['case']}: causal {r['causal'].mean:.2f} "
                f"({'below' if r['causal'].mean < q.mean else 'NOT below'}), mount soft "
                f"{r['cau_proj'].mean:.2f} "
                f"({'below' if r['cau_proj'].mean < q.mean else 'NOT below'}); qmt {q.mean:.2f}"
            )
    if not args.no_sim:
        sim_table(args.sim_seeds)
    imu = read_diodem(root / "imu_rigid.csv")
    for name, t in speed(imu, args.minutes):
        print(f"\nspeed, {args.minutes:g} min, {name} (best of 5):")
        for causal in (False, True):
            one, two = t[(causal, 1)], t[(causal, 2)]
            bare = t[(causal, "2-")]
            extra = f"; without the angle estimate {1000 * bare:.0f} ms, {bare / one:.2f}"
            print(
                f"  {'causal ' if causal else 'offline'}: hinge {1000 * one:.0f} ms, 2-DoF "
                f"{1000 * two:.0f} ms, ratio {two / one:.2f} (target ≤ 1.2){extra}"
            )
        one, two = t[("update", 1)], t[("update", 2)]
        print(
            f"  per sample (HingeTracker.update): hinge {1e6 * one:.1f} µs, 2-DoF "
            f"{1e6 * two:.1f} µs, ratio {two / one:.2f} (target ≤ 1.2)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
