"""Hinge-axis estimation (issues 5, 13): accuracy, sign pairing, refusal, online convergence.

Usage: ``python benchmarks/axes.py [--shared PATH] [--no-qmt] [--seeds N]``

Prints tables (angles in degrees):

- simulated recordings (``magfree.sim.simulate``): axis errors against the truth, the sign check
  (``q_S1_S2`` maps ``axis2`` onto ``axis1``), certainty and run time (one minute at 100 Hz and
  1000 Hz); the failure class of issue 13 (slow, robot-like motion with the hinge axis within a
  few degrees of horizontal, ``simulate.ROBOT_MOTION``, 125 Hz, 37 s): how many seeds get the
  right pairing, how many are refused as not identifiable, how many a confident wrong one (the
  target: none); pairs that are not a hinge (refused); unexciting motion (flagged);
- OpenAXES circles (robot, mounting unknown): the joint-angle error with zero and sign free
  (``joint_angle_error``: θ_est = twist of ``q_S1_S2`` about axis1, θ_true = twist of the
  encoder truth about its principal axis, error |θ_est − s·θ_true − c| with s = ±1 and c the
  median, mean after 5 s) of magfree offline and causal (axes estimated online; the causal
  figure after the later of 5 s and the convergence), beside qmt with Olsson's axes
  (``qmt.jointAxisEstHingeOlsson`` into ``qmt.headingCorrection``, 1d_corr, on the same
  offline VQF orientations) and magfree with Olsson's axes, and the time of convergence;
- OpenAXES circle-200 (IMU files not from one hinge at one time): refused offline and online;
- DIODEM trial1, rigid and soft-tissue IMUs, axes estimated: mean / max orientation error after
  5 s against the time-aligned truth (offset estimated from the rigid IMUs,
  magfree.evaluation.sync),
  offline and causal, the heading-oracle floor on the same offline orientations, qmt with
  Olsson's axes, RING (figures of ``shared/data/README.md``), the time of online convergence,
  and the axes against the nominal ones and against reference sensor axes derived from the
  truth (below).

Without qmt (``pip install '.[bench]'``; ``--no-qmt`` skips it) the peer columns are empty;
without ``../shared/data`` the real-data sections are skipped.

Reference sensor axes (DIODEM; an estimate of the truth, not an input to the method): the
hinge axis of the optical truth, fitted in the segment frames as the axis that ``q_truth`` maps
onto itself best, carried into each sensor frame by the sensor-to-segment rotation that best
aligns the gyroscope with the angular velocity of the truth (orthogonal Procrustes).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import vqf

import magfree
from magfree import quat
from magfree.evaluation import evaluate
from magfree.io.diodem import HINGE_PAIRS, read_diodem
from magfree.sim import simulate
from magfree.sim.simulate import simulate_hinge
from magfree.stages.axes import HingeAxes, HingeAxisWarning, estimate_hinge_axes

sys.path.insert(0, str(Path(__file__).resolve().parent))
import accuracy  # the DIODEM helpers of benchmarks/accuracy.py

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
OPENAXES = ("circle-100", "circle-150", "circle-250")
UNSYNCED = "circle-200"
OPENAXES_RATE = 125.0
# RING (axis given), DIODEM trial1, aligned truth, mean error per pair (shared/data/README.md)
RING = {"rigid": (5.16, 2.41, 2.47), "nonrigid": (8.65, 2.84, 3.93)}
TARGET_EXCESS = {"rigid": 0.3, "nonrigid": 1.0}
TARGET_CONVERGE_S = 10.0
TARGET_SIM_AXIS = 1.0
TARGET_TIME = 0.5
# the robot-like failure class of issue 13: simulate.ROBOT_MOTION with these overrides
ROBOT_CASES: dict[str, dict] = {
    "robot": {},
    "axis within 0.6°": {"axis_tilt_amplitude": 0.01},
    "base nearly still": {"heading_amplitude": 0.1, "axis_tilt_amplitude": 0.02},
    "faster joint": {"joint_band": (0.05, 0.3), "translation_amplitude": 0.3},
    "axis2 flipped": {"axis2": (0.48, -0.60, 0.64)},
}


# --- helpers --------------------------------------------------------------------------------------


def line_angle(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between the lines of two vectors, deg (signs ignored)."""
    c = abs(float(u @ v)) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.degrees(math.acos(min(1.0, c)))


def quiet_estimate(*args, **kwargs) -> HingeAxes:
    """``estimate_hinge_axes`` with its warning turned into the result's message."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HingeAxisWarning)
        return estimate_hinge_axes(*args, **kwargs)


def timed(fn, repeat: int = 3):
    """``(result, median run time in s)`` of ``fn()``."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def offline_6d(gyr: np.ndarray, acc: np.ndarray, rate: float) -> np.ndarray:
    """Offline VQF 6D orientation with VQF's defaults (what the tracker uses)."""
    return np.asarray(vqf.offlineVQF(gyr, acc, None, 1.0 / rate)["quat6D"])


def olsson(acc1, acc2, gyr1, gyr2) -> tuple[np.ndarray, np.ndarray] | None:
    """qmt's Olsson et al. (2020) axes, signs as qmt gives them, or None without qmt."""
    try:
        import qmt
    except ImportError:
        return None
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        j1, j2 = qmt.jointAxisEstHingeOlsson(acc1, acc2, gyr1, gyr2)
    return np.ravel(j1), np.ravel(j2)


def hinge_axis_of(q_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hinge axes ``(j_a, j_b)`` in the frames of ``q_rel = q_a⁻¹ ⊗ q_b`` ``(N, 4)``.

    The least-squares hinge: ``j_b`` maximises ``|Σ R_t j_b|`` (top right singular vector of the
    mean rotation matrix), ``j_a`` is the normalised ``mean(R_t) j_b``.
    """
    R = quat.to_matrix(q_rel[np.isfinite(q_rel).all(axis=1)]).mean(axis=0)
    j_b = np.linalg.svd(R)[2][0]
    j_a = R @ j_b
    return j_a / np.linalg.norm(j_a), j_b


def mounting(gyr: np.ndarray, q_seg: np.ndarray, rate: float) -> np.ndarray:
    """``R_S_seg`` (3×3): rotation from the segment frame to the sensor frame.

    Orthogonal Procrustes between the gyroscope and the angular velocity of the truth
    orientation ``q_seg`` (segment in the lab), both in their body frames, over moving samples.
    """
    w = quat.to_rotvec(quat.multiply(quat.conj(q_seg[:-1]), q_seg[1:])) * rate
    g = 0.5 * (gyr[:-1] + gyr[1:])
    ok = np.isfinite(w).all(axis=1) & np.isfinite(g).all(axis=1) & (np.linalg.norm(w, axis=1) > 0.3)
    U, _, Vt = np.linalg.svd(g[ok].T @ w[ok])
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def reference_axes(
    gyr1: np.ndarray, gyr2: np.ndarray, q_seg1: np.ndarray, q_seg2: np.ndarray, rate: float
) -> tuple[np.ndarray, np.ndarray]:
    """Reference hinge axes in the sensor frames from the truth (see the module docstring)."""
    j_a, j_b = hinge_axis_of(quat.multiply(quat.conj(q_seg1), q_seg2))
    return mounting(gyr1, q_seg1, rate) @ j_a, mounting(gyr2, q_seg2, rate) @ j_b


def orient_like(j1: np.ndarray, j2: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flip the pair ``(j1, j2)`` together so that ``j1`` points along ``ref``."""
    return (j1, j2) if j1 @ ref >= 0 else (-j1, -j2)


def fmt(x: float, width: int = 6, prec: int = 2) -> str:
    return f"{x:{width}.{prec}f}" if np.isfinite(x) else f"{'—':>{width}}"


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


# --- metrics ------------------------------------------------------------------------------------


def wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2.0 * np.pi) - np.pi


def twist(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Twist angle (rad) of each ``q (N, 4)`` about the unit axis ``u``."""
    return wrap(2.0 * np.arctan2(q[:, 1:] @ u, q[:, 0]))


def principal_axis(q: np.ndarray) -> np.ndarray:
    """Dominant direction of the rotation vectors of ``q (N, 4)``."""
    rv = quat.to_rotvec(q[np.isfinite(q).all(axis=1)])
    return np.linalg.svd(rv, full_matrices=False)[2][0]


def joint_angle_error(
    q_est: np.ndarray, axis1: np.ndarray, q_truth: np.ndarray, rate: float, skip: float = 5.0
) -> float:
    """Joint-angle error with zero and sign free (issue 13), mean after ``skip`` s, deg.

    θ_est = twist of ``q_est`` about ``axis1``; θ_true = twist of ``q_truth`` about its principal
    axis; error = |θ_est − s·θ_true − c|, s = ±1 and c = median(θ_est − s·θ_true), the better s.
    """
    th_e = twist(q_est, axis1 / np.linalg.norm(axis1))
    th_t = twist(q_truth, principal_axis(q_truth))
    t = np.arange(len(q_est)) / rate
    sel = (t >= skip) & np.isfinite(th_e) & np.isfinite(th_t)
    if not sel.any():
        return float("nan")
    best = math.inf
    for s in (1.0, -1.0):
        d = wrap(th_e[sel] - s * th_t[sel])
        centre = float(np.angle(np.mean(np.exp(1j * d))))  # the median about the circular mean
        c = centre + float(np.median(wrap(d - centre)))
        best = min(best, float(np.degrees(np.mean(np.abs(wrap(d - c))))))
    return best


def first_output_s(q_rel: np.ndarray, rate: float) -> float:
    """Time of the first output sample of a causal run, s (NaN without output)."""
    ok = np.isfinite(q_rel[:, 0])
    return float(np.argmax(ok) / rate) if ok.any() else float("nan")


def converged_s(res: magfree.TrackResult) -> float:
    """Time the online axes converged in a causal run, s: from its note when its output began
    on provisional axes ("converged from X s"), else its first output."""
    for w in res.warnings:
        if "on provisional axes" in w and "converged from " in w:
            return float(w.split("converged from ")[1].split(" s")[0])
    return first_output_s(res.quat_rel, res.rate)


def motion_onset_s(g1: np.ndarray, g2: np.ndarray, rate: float) -> float:
    """First sample at which either gyroscope turns faster than 0.1 rad/s, s."""
    moving = (np.linalg.norm(g1, axis=1) > 0.1) | (np.linalg.norm(g2, axis=1) > 0.1)
    return float(np.argmax(moving) / rate)


def track_or_reason(g1, a1, g2, a2, rate: float, causal: bool):
    """``(TrackResult, "")`` of ``magfree.track`` without axes, or ``(None, reason)``."""
    try:
        return magfree.track(g1, a1, g2, a2, rate, causal=causal), ""
    except ValueError as exc:
        return None, str(exc)


def short(reason: str, width: int = 150) -> str:
    return reason if len(reason) <= width else reason[: width - 1] + "…"


# --- simulated ------------------------------------------------------------------------------------


def simulated() -> dict[str, bool]:
    print("## Simulated recordings (magfree.sim.simulate), 60 s")
    print(
        "axis errors against the truth (deg), sign check mean((q_rel·axis2)·axis1), certainty, "
        "run time: total (with 6D fusion) / with the orientations given\n"
    )
    configs = {
        "default": {},
        "wobble 0.03 rad": {"wobble_rms": 0.03},
        "mounting A": {"axis1": (0.0, 0.0, 1.0), "axis2": (1.0, 0.0, 0.0)},
        "mounting B": {"axis1": (-0.7, 0.1, 0.7), "axis2": (0.2, -0.9, 0.4)},
        "elevation 45°": {"axis_elevation": math.radians(45.0)},
    }
    head = f"{'config':<16}{'rate':>6}{'seed':>5}{'err1':>7}{'err2':>7}{'sign':>7}{'cert':>6}"
    print(head + f"{'ident':>7}{'std1':>6}{'std2':>6}{'t total':>9}{'t quats':>9}")
    worst_err, worst_time, all_signs, all_ident = 0.0, 0.0, True, True
    for name, over in configs.items():
        for rate in (100.0, 1000.0):
            for seed in (0, 1) if rate == 100.0 else (0,):
                rec = simulate_hinge(rate=rate, seed=seed, **over)
                args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rate)
                ax, t_total = timed(lambda args=args: quiet_estimate(*args))
                q1, q2 = offline_6d(rec.gyr1, rec.acc1, rate), offline_6d(rec.gyr2, rec.acc2, rate)
                _, t_quats = timed(
                    lambda args=args, q1=q1, q2=q2: quiet_estimate(*args, quat1=q1, quat2=q2)
                )
                e1, e2 = line_angle(ax.axis1, rec.axis1), line_angle(ax.axis2, rec.axis2)
                sign = float(np.mean(quat.rotate(rec.quat_rel, ax.axis2) @ ax.axis1))
                worst_err = max(worst_err, e1, e2)
                worst_time = max(worst_time, t_total)
                all_signs &= sign > 0.9
                all_ident &= ax.identifiable
                print(
                    f"{name:<16}{rate:>6.0f}{seed:>5d}{e1:>7.2f}{e2:>7.2f}{sign:>+7.2f}"
                    f"{ax.certainty:>6.2f}{ax.identifiable!s:>7}{ax.axis_std_deg[0]:>6.2f}"
                    f"{ax.axis_std_deg[1]:>6.2f}{t_total:>9.3f}{t_quats:>9.3f}"
                )
    print("\nunexciting motion (should all be identifiable=False, low certainty):")
    dull = {
        "rest": {"phases": (("rest", 60.0),)},
        "vertical axis": {"phases": (("vertical", 60.0),)},
        "frozen joint": {"phases": (("nojoint", 60.0),)},
        "segment 1 fixed": {"heading_amplitude": 0.0, "tilt_amplitude": 0.0},
        "seg 1 fixed, vertical": {
            "heading_amplitude": 0.0,
            "tilt_amplitude": 0.0,
            "axis_elevation": math.pi / 2,
        },
        "seg 1 heading only": {"tilt_amplitude": 0.0},
    }
    all_dull = True
    for name, over in dull.items():
        for seed in (0, 1):
            rec = simulate_hinge(rate=100.0, seed=seed, **over)
            ax = quiet_estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, 100.0)
            e1, e2 = line_angle(ax.axis1, rec.axis1), line_angle(ax.axis2, rec.axis2)
            all_dull &= not ax.identifiable
            print(
                f"  {name:<22} seed {seed}: identifiable {ax.identifiable!s:<5} certainty "
                f"{ax.certainty:.2f}  (errors {e1:5.1f} {e2:5.1f})  {ax.message[:70]}"
            )
    print()
    return {
        f"simulated: axes within {TARGET_SIM_AXIS:g}° (worst {worst_err:.2f}°)": worst_err
        <= TARGET_SIM_AXIS,
        "simulated: signs consistent with the truth": all_signs,
        "simulated: all identifiable": all_ident,
        f"simulated: ≤ {TARGET_TIME:g} s per minute with fusion (worst {worst_time:.3f} s)": (
            worst_time <= TARGET_TIME
        ),
        "simulated: unexciting motion flagged": all_dull,
    }


# --- simulated: the failure class of issue 13, not-a-hinge pairs -------------------------------


def robot_class(seeds: int) -> dict[str, bool]:
    print("## Simulated robot-like motion (simulate.ROBOT_MOTION, 125 Hz, 37 s)")
    print("per case: seeds with the right pairing / refused as not identifiable / wrong\n")
    cases = ROBOT_CASES
    wrong_total = 0
    print(f"{'case':<20}{'right':>7}{'refused':>9}{'wrong':>7}  deciding evidence")
    for name, over in cases.items():
        right = refused = wrong = 0
        sources: dict[str, int] = {}
        for seed in range(seeds):
            rec = simulate_hinge(
                rate=125.0, duration=37.0, seed=seed, **{**simulate.ROBOT_MOTION, **over}
            )
            ax = quiet_estimate(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate)
            sign = float(np.mean(quat.rotate(rec.quat_rel, ax.axis2) @ ax.axis1))
            if not ax.identifiable:
                refused += 1
            elif sign > 0.9:
                right += 1
            else:
                wrong += 1
            sources[ax.sign_source] = sources.get(ax.sign_source, 0) + 1
        wrong_total += wrong
        print(f"{name:<20}{right:>7}{refused:>9}{wrong:>7}  {sources}")
    print()
    return {f"simulated robot-like: no confident wrong pairing ({wrong_total})": wrong_total == 0}


def not_hinge_pairs() -> dict[str, bool]:
    print("## Simulated pairs that are not a hinge (offline and causal must refuse)\n")
    a = simulate_hinge(duration=60.0, rate=100.0, seed=0)
    b = simulate_hinge(duration=60.0, rate=100.0, seed=10)
    ball = simulate_hinge(duration=60.0, rate=100.0, seed=0, wobble_rms=0.4)
    same = simulate_hinge(
        duration=60.0, rate=100.0, seed=0, axis1=(0, 0, 1), lever1=(0.1, 0.1, 0.1)
    )
    cases = {
        "files of two recordings": (a.gyr1, a.acc1, b.gyr2, b.acc2),
        "out of sync by 3 s": (a.gyr1[300:], a.acc1[300:], a.gyr2[:-300], a.acc2[:-300]),
        "3-DoF joint": (ball.gyr1, ball.acc1, ball.gyr2, ball.acc2),
        "sensors on one segment": (a.gyr1, a.acc1, same.gyr1, same.acc1),
    }
    ok = True
    for name, arrays in cases.items():
        for causal in (False, True):
            res, why = track_or_reason(*arrays, 100.0, causal)
            ok &= res is None
            mode = "causal " if causal else "offline"
            print(
                f"  {name:<24}{mode}: {'REFUSED ' + short(why, 120) if res is None else 'tracked'}"
            )
    print()
    return {"simulated non-hinge pairs refused offline and causal": ok}


# --- OpenAXES -----------------------------------------------------------------------------------


def load_openaxes(folder: Path) -> dict[str, np.ndarray]:
    def table(name: str) -> np.ndarray:
        return np.loadtxt(folder / name, delimiter=",", skiprows=1)

    out = {}
    for link in ("carpus", "radius"):
        imu = table(f"imu_{link}.csv")[:, 1:]  # first column: row index
        out[f"acc_{link}"] = np.ascontiguousarray(imu[:, 0:3])
        out[f"gyr_{link}"] = np.ascontiguousarray(imu[:, 3:6])
        out[f"q_{link}"] = table(f"truth_{link}.csv")[:, 1:5]
    return out


def openaxes(root: Path, use_qmt: bool) -> dict[str, bool]:
    print("## OpenAXES circles: axes estimated, joint-angle error (zero and sign free), deg")
    print(
        "sensor 1 = carpus, sensor 2 = radius, q_truth = inverse(q_carpus) ⊗ q_radius; causal: "
        "after the later of 5 s and the first output; output: first causal output (s, on "
        "provisional or converged axes), converged: when the axes converged, and motion onset\n"
    )
    head = (
        f"{'recording':<12}{'offline':>9}{'causal':>9}{'output':>8}{'converged':>11}{'onset':>7}"
        f"{'cert':>6}"
    )
    if use_qmt:
        head += f"{'qmt+Olsson':>12}{'mf+Olsson':>11}"
    print(head)
    checks = {}
    rate = OPENAXES_RATE
    for name in OPENAXES:
        d = load_openaxes(root / "openaxes" / name)
        g1, a1, g2, a2 = d["gyr_carpus"], d["acc_carpus"], d["gyr_radius"], d["acc_radius"]
        qt = quat.multiply(quat.conj(d["q_carpus"]), d["q_radius"])
        off, why = track_or_reason(g1, a1, g2, a2, rate, False)
        cau, why_c = track_or_reason(g1, a1, g2, a2, rate, True)
        e_off = joint_angle_error(off.quat_rel, off.axis1, qt, rate) if off else math.nan
        out = first_output_s(cau.quat_rel, rate) if cau else math.nan
        conv = converged_s(cau) if cau else math.nan
        e_cau = (
            joint_angle_error(cau.quat_rel, cau.axis1, qt, rate, max(5.0, out)) if cau else math.nan
        )
        onset = motion_onset_s(g1, g2, rate)
        cert = off.axes.certainty if off else math.nan
        row = (
            f"{name:<12}{fmt(e_off, 9)}{fmt(e_cau, 9)}{fmt(out, 8, 1)}{fmt(conv, 11, 1)}"
            f"{fmt(onset, 7, 1)}"
            f"{fmt(cert)}"
        )
        peers = [math.inf]
        if use_qmt and off is not None:
            o1, o2 = olsson(a1, a2, g1, g2)
            q_qmt = accuracy.qmt_1d_corr(g1, g2, off.quat1, off.quat2, rate, o1)
            e_qmt = joint_angle_error(q_qmt, o1, qt, rate)
            # Olsson's axes in magfree: qmt gives either sign of o2; the better pairing (the
            # wrong one is refused by the sign check of magfree.inputs.pairing)
            e_mf = math.inf
            for sg in (1.0, -1.0):
                try:
                    q_mf = magfree.track(g1, a1, g2, a2, rate, o1, sg * o2).quat_rel
                except ValueError:
                    continue
                e_mf = min(e_mf, joint_angle_error(q_mf, o1, qt, rate))
            peers = [e_qmt]
            row += f"{fmt(e_qmt, 12)}{fmt(e_mf, 11)}"
        print(row)
        if off is None or cau is None:
            print(f"{'':12}refused: {short(why or why_c)}")
        else:
            print(
                f"{'':12}axes {np.round(off.axis1, 3)}, {np.round(off.axis2, 3)}; "
                f"{off.axes.method}; online {cau.axes.method}"
            )
        best = min(peers)
        checks[f"OpenAXES {name}: offline ≤ qmt+Olsson ({e_off:.2f} vs {best:.2f})"] = (
            e_off <= best + 0.005
        )
        checks[f"OpenAXES {name}: causal, once converged, ≤ qmt+Olsson ({e_cau:.2f})"] = (
            e_cau <= best + 0.005
        )
        checks[f"OpenAXES {name}: online output ≤ {TARGET_CONVERGE_S:g} s of motion"] = (
            out - onset <= TARGET_CONVERGE_S
        )
        checks[f"OpenAXES {name}: online converged ≤ {TARGET_CONVERGE_S:g} s of motion"] = (
            conv - onset <= TARGET_CONVERGE_S
        )
    d = load_openaxes(root / "openaxes-unsynced" / UNSYNCED)
    g1, a1, g2, a2 = d["gyr_carpus"], d["acc_carpus"], d["gyr_radius"], d["acc_radius"]
    refused = True
    for causal in (False, True):
        res, why = track_or_reason(g1, a1, g2, a2, rate, causal)
        refused &= res is None
        mode = "causal" if causal else "offline"
        print(f"{UNSYNCED} ({mode}): {'REFUSED: ' + short(why) if res is None else 'TRACKED'}")
    checks[f"OpenAXES {UNSYNCED} (not a hinge pair): refused offline and causal"] = refused
    print()
    return checks


# --- DIODEM -------------------------------------------------------------------------------------


def diodem(root: Path, use_qmt: bool) -> dict[str, bool]:
    # the truth's time offset, estimated from the rigid IMUs (magfree.evaluation.sync),
    # as in accuracy.py
    lag = accuracy.aligned_offset(root)
    print(f"## DIODEM trial1: axes estimated, truth read at t + {lag * 1000:.1f} ms (estimated)")
    omc = read_diodem(root / "omc.csv")
    checks: dict[str, bool] = {}
    for kind in ("rigid", "nonrigid"):
        imu = read_diodem(root / f"imu_{kind}.csv")
        t_imu = np.arange(imu.n) / imu.rate
        t_omc = np.arange(omc.n) / omc.rate
        print(
            f"\n### {kind}: mean / max orientation error after 5 s (causal: from the first "
            "output, out s, on provisional or converged axes; conv s: converged); excess over the "
            "floor with the estimated (ex off), reference sensor (ex ref) and nominal segment "
            "axes (ex nom)\n"
        )
        head = (
            f"{'pair':<11}{'floor':>12}{'offline':>12}{'causal':>12}{'out s':>7}{'conv s':>7}"
            f"{'ex off':>7}"
            f"{'ex ref':>7}{'ex nom':>7}{'axes/nom':>10}{'axes/ref':>10}{'RING':>6}"
        )
        if use_qmt:
            head += f"{'qmt+Olsson':>12}"
        print(head)
        excess, worse = [], []
        for (a, b, axis), ring in zip(HINGE_PAIRS, RING[kind], strict=True):
            axis = np.asarray(axis, float)
            g1, a1 = imu.vector(a, "gyr"), imu.vector(a, "acc")
            g2, a2 = imu.vector(b, "gyr"), imu.vector(b, "acc")
            qt = accuracy.truth_on_imu_timebase(omc, a, b, imu.rate, imu.n, lag)
            qa = quat.resample(t_omc, omc.quat(a), t_imu + lag)
            qb = quat.resample(t_omc, omc.quat(b), t_imu + lag)
            r1, r2 = orient_like(*reference_axes(g1, g2, qa, qb, imu.rate), axis)

            def score(q_rel, skip=5.0, qt=qt, rate=imu.rate):
                return evaluate.summarize(evaluate.orientation_error_deg(qt, q_rel), rate, skip)

            off, why = track_or_reason(g1, a1, g2, a2, imu.rate, False)
            cau, why_c = track_or_reason(g1, a1, g2, a2, imu.rate, True)
            if off is None:
                print(f"{a}-{b:<6} refused: {short(why)}")
                worse.append(True)
                continue
            floor = score(evaluate.oracle_quat_rel(off.quat1, off.quat2, qt))
            s_off = score(off.quat_rel)
            out = first_output_s(cau.quat_rel, imu.rate) if cau else math.nan
            conv = converged_s(cau) if cau else math.nan
            s_cau = score(cau.quat_rel, max(5.0, out)) if cau else None
            j1, j2 = orient_like(off.axis1, off.axis2, axis)
            excess.append(s_off.mean - floor.mean)
            onset = motion_onset_s(g1, g2, imu.rate)
            checks[f"DIODEM {kind} {a}-{b}: online output ≤ {TARGET_CONVERGE_S:g} s of motion"] = (
                out - onset <= TARGET_CONVERGE_S
            )
            checks[
                f"DIODEM {kind} {a}-{b}: online converged ≤ {TARGET_CONVERGE_S:g} s of motion"
            ] = conv - onset <= TARGET_CONVERGE_S
            peer = ring
            # the reference and nominal axes as given (not refined from the motion: the
            # comparison is between axis choices)
            as_given = magfree.Settings(axes_refine=False)
            ex_ref, ex_nom = (
                score(
                    magfree.track(g1, a1, g2, a2, imu.rate, x1, x2, settings=as_given).quat_rel
                ).mean
                - floor.mean
                for x1, x2 in ((r1, r2), (axis, axis))
            )
            row = (
                f"{a}-{b:<6}{floor!s:>12}{s_off!s:>12}{s_cau!s:>12}{fmt(out, 7, 1)}"
                f"{fmt(conv, 7, 1)}"
                f"{excess[-1]:>7.2f}"
                f"{ex_ref:>7.2f}{ex_nom:>7.2f}"
                f"{max(line_angle(j1, axis), line_angle(j2, axis)):>10.2f}"
                f"{max(line_angle(j1, r1), line_angle(j2, r2)):>10.2f}{ring:>6.2f}"
            )
            if use_qmt:
                o1, _ = olsson(a1, a2, g1, g2)
                s_qmt = score(accuracy.qmt_1d_corr(g1, g2, off.quat1, off.quat2, imu.rate, o1))
                peer = min(peer, s_qmt.mean)
                row += f"{s_qmt!s:>12}"
            worse.append(s_off.mean > peer)
            print(row)
            if cau is not None and out < conv:
                print(f"{'':11}causal from convergence ({conv:.1f} s): {score(cau.quat_rel, conv)}")
            if cau is None:
                print(f"{'':11}causal refused: {short(why_c)}")
        mean_ex = float(np.mean(excess)) if excess else math.nan
        print(f"average excess over the floor, offline: {mean_ex:.2f}°")
        checks[f"DIODEM {kind}: offline excess ≤ {TARGET_EXCESS[kind]:g}° ({mean_ex:.2f}°)"] = (
            mean_ex <= TARGET_EXCESS[kind]
        )
        checks[f"DIODEM {kind}: no pair worse than qmt+Olsson or RING"] = not any(worse)
    print()
    return checks


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=SHARED)
    ap.add_argument("--no-qmt", action="store_true", help="skip the qmt (Olsson) comparison")
    ap.add_argument("--seeds", type=int, default=20, help="seeds per robot-like case")
    args = ap.parse_args(argv)
    use_qmt = not args.no_qmt
    if use_qmt:
        try:
            import qmt  # noqa: F401
        except ImportError:
            print("qmt not installed: no Olsson comparison (pip install '.[bench]')\n")
            use_qmt = False
    # the tracker's notes on unobservable phases are not what this benchmark is about
    warnings.simplefilter("ignore", UserWarning)
    checks = simulated()
    checks.update(robot_class(args.seeds))
    checks.update(not_hinge_pairs())
    data = args.shared / "data"
    if (data / "openaxes" / OPENAXES[0] / "imu_carpus.csv").is_file():
        checks.update(openaxes(data, use_qmt))
    else:
        print(f"OpenAXES: no recordings at {data / 'openaxes'}; skipped\n")
    if (data / "diodem" / "trial1" / "omc.csv").is_file():
        checks.update(diodem(data / "diodem" / "trial1", use_qmt))
    else:
        print(f"DIODEM: no recordings at {data / 'diodem' / 'trial1'}; skipped\n")
    print("## Targets (issues 5, 13)")
    for what, ok in checks.items():
        print(f"  {verdict(ok)}  {what}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
