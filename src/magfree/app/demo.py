"""The main job on an embedded default: two simulated joints, KC against 6D and 9D (Table 1)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..evaluation import evaluate
from ..sim.simulate import Recording, simulate_hinge
from ..stages import joint
from ..tracking.track import track
from . import report

DURATION = 180.0  # s
RATE = 100.0  # Hz


@dataclass(frozen=True)
class DemoCase:
    """One simulated recording of the demo and how it was made."""

    name: str
    recording: Recording


def demo_cases(seed: int = 7) -> list[DemoCase]:
    """A mechanical hinge (rigid mounting) and a soft-tissue one (3° RMS sensor wobble).

    Both have disturbed indoor magnetometers, gyroscope bias with drift, and motion
    acceleration, at 100 Hz for 180 s; the seed makes them the same on every run.
    """
    # magnetic disturbances of a lab with steel furniture: dipoles of 0.3 × the earth field
    common = {
        "duration": DURATION,
        "rate": RATE,
        "magnetometer": True,
        "mag_dipole_strength": 0.3,
    }
    return [
        DemoCase("mechanical", simulate_hinge(seed=seed, **common)),
        DemoCase(
            "soft tissue",
            simulate_hinge(seed=seed + 1, wobble_rms=math.radians(3.0), **common),
        ),
    ]


def run_demo(out: Path) -> tuple[str, Path]:
    """Run KC (offline and causal), 6D and 9D on the demo cases; table text and figure path."""
    rows: list[evaluate.Row] = []
    fig, axes = plt.subplots(4, 2, figsize=(14, 9), constrained_layout=True)
    for col, case in enumerate(demo_cases()):
        rec = case.recording
        args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
        kc = track(*args)
        kc_causal = track(*args, causal=True)
        six = track(*args, method="6d", initial_quat_rel=rec.quat_rel[0])
        nine = track(*args, method="9d", mag1=rec.mag1, mag2=rec.mag2)
        floor = evaluate.oracle_quat_rel(kc.quat1, kc.quat2, rec.quat_rel)
        for label, q in (
            ("KC", kc.quat_rel),
            ("KC causal", kc_causal.quat_rel),
            ("6D", six.quat_rel),
            ("9D", nine.quat_rel),
            ("oracle floor", floor),
        ):
            err = evaluate.orientation_error_deg(rec.quat_rel, q)
            rows.append(evaluate.Row(case.name, label, evaluate.summarize(err, rec.rate)))
        report.plot_tracking(
            kc,
            truth_quat_rel=rec.quat_rel,
            baselines={"6D": six.quat_rel, "9D": nine.quat_rel},
            title=f"simulated {case.name} hinge, {rec.rate:g} Hz",
            axes=axes[:, col],
        )
    path = report.save(fig, out)
    table = evaluate.format_table(rows)
    return table, path


EXPORT_AXES = ("0.36,0.80,0.48", "-0.48,0.60,-0.64")
"""Hinge axes of the demo recordings in S1 and S2 (the simulator's defaults), for the CLI."""


def _case_folder(name: str) -> str:
    return name.replace(" ", "_")


def export_demo(folder: Path) -> str:
    """Write the demo recordings as CSV files into ``folder``; return what to run on them.

    Per recording ``folder/<name>/``: ``imu1.csv`` and ``imu2.csv`` (``t`` in s, ``gyr_*`` in rad/s,
    ``acc_*`` in m/s², ``mag_*`` in a.u.) and ``truth.csv`` (``t``, ``q_w..q_z`` = true
    ``q_S1_S2``, ``joint_angle_deg``); ``folder/README.txt`` repeats the commands returned.
    The truth's ``joint_angle_deg`` is the true ``q_S1_S2``'s angle with magfree's default zero
    (:func:`magfree.stages.joint.joint_angle` with the axes :data:`EXPORT_AXES`), the zero that
    ``magfree track`` writes with those axes, so the two files agree up to the tracking error.

    Raises
    ------
    ValueError
        When ``folder`` cannot be created or written.
    """
    from ..io.table import write_table

    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{folder}: cannot create the folder ({exc.strerror})") from None
    imu_names = ["t", *(f"{q}_{c}" for q in ("gyr", "acc", "mag") for c in "xyz")]
    imu_decimals = [6, *([9] * 3), *([7] * 3), *([7] * 3)]
    written = []
    for case in demo_cases():
        rec = case.recording
        sub = folder / _case_folder(case.name)
        sub.mkdir(exist_ok=True)
        for i, (gyr, acc, mag) in enumerate(
            ((rec.gyr1, rec.acc1, rec.mag1), (rec.gyr2, rec.acc2, rec.mag2)), start=1
        ):
            data = np.column_stack((rec.t, gyr, acc, mag))
            write_table(sub / f"imu{i}.csv", imu_names, data, imu_decimals)
        # the joint angle by magfree's own convention (docs/conventions.md) with the axes the
        # commands below give, so that `magfree track` output and this file share their zero
        angle = joint.joint_angle(rec.quat_rel, rec.axis1, rec.axis2)
        truth = np.column_stack((rec.t, rec.quat_rel, np.degrees(angle)))
        write_table(
            sub / "truth.csv",
            ["t", "q_w", "q_x", "q_y", "q_z", "joint_angle_deg"],
            truth,
            [6, 9, 9, 9, 9, 6],
        )
        written.append(sub)
    text = export_text(folder)
    try:
        (folder / "README.txt").write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{folder}: cannot write README.txt ({exc.strerror})") from None
    return text


def export_text(folder: Path) -> str:
    """The commands to try on an exported demo folder."""
    d = folder.as_posix()
    a1, a2 = EXPORT_AXES
    axes = f"--axis1 {a1} --axis2 {a2}"
    return "\n".join(
        [
            f"wrote simulated recordings to {d}/mechanical and {d}/soft_tissue "
            "(imu1.csv, imu2.csv, truth.csv; 100 Hz, 180 s)",
            "try:",
            f"  magfree track {d}/mechanical/imu1.csv {d}/mechanical/imu2.csv {axes} "
            f"-o knee.csv --report knee.png --truth {d}/mechanical/truth.csv",
            f"  magfree evaluate {d}/mechanical/imu1.csv {d}/mechanical/imu2.csv {axes} "
            f"--truth {d}/mechanical/truth.csv --markdown table.md",
            f"  magfree batch {d} {axes} --out-dir results --report",
        ]
    )


def _format_rows_note() -> str:
    return (
        "mean / max error of the relative orientation q_S1_S2 (deg) after the first 5 s;\n"
        "6D: known initial pose; 9D: VQF with disturbed magnetometers; floor: δ from the truth"
    )


def main_text(table: str, path: Path) -> str:
    """What ``magfree demo`` prints."""
    return f"{table}\n\n{_format_rows_note()}\nfigure: {path}"
