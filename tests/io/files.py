"""Short simulated recordings written as CSV files, for the reader and CLI tests."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from magfree.io.table import write_table
from magfree.sim.simulate import Recording, simulate_hinge

IMU_NAMES = ["t", *(f"{q}_{c}" for q in ("gyr", "acc", "mag") for c in "xyz")]
IMU_DECIMALS = [6, *([9] * 6), *([7] * 3)]


@lru_cache(maxsize=4)
def recording(duration: float = 20.0, rate: float = 50.0, seed: int = 4) -> Recording:
    """A short simulated hinge with magnetometers (cached: the tests do not change it)."""
    return simulate_hinge(duration=duration, rate=rate, seed=seed, magnetometer=True)


def imu_table(rec: Recording, sensor: int) -> np.ndarray:
    """``(N, 10)``: t, gyr, acc, mag of one sensor."""
    gyr, acc, mag = (
        (rec.gyr1, rec.acc1, rec.mag1) if sensor == 1 else (rec.gyr2, rec.acc2, rec.mag2)
    )
    return np.column_stack((rec.t, gyr, acc, mag))


def write_pair(folder: Path, rec: Recording | None = None) -> tuple[Path, Path, Path]:
    """``imu1.csv``, ``imu2.csv`` and ``truth.csv`` of ``rec`` in ``folder``."""
    rec = rec or recording()
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for sensor in (1, 2):
        p = folder / f"imu{sensor}.csv"
        write_table(p, IMU_NAMES, imu_table(rec, sensor), IMU_DECIMALS)
        paths.append(p)
    truth = write_table(
        folder / "truth.csv",
        ["t", "q_w", "q_x", "q_y", "q_z"],
        np.column_stack((rec.t, rec.quat_rel)),
        [6, 9, 9, 9, 9],
    )
    return paths[0], paths[1], truth


def write_csv(path: Path, names: list[str], data: np.ndarray) -> Path:
    """A CSV file with 9 decimals everywhere."""
    return write_table(path, names, data, [9] * len(names))


def axis_args(rec: Recording | None = None) -> list[str]:
    """``--axis1 X,Y,Z --axis2 X,Y,Z`` of ``rec``."""
    rec = rec or recording()
    return [
        "--axis1",
        ",".join(f"{v:.12g}" for v in rec.axis1),
        "--axis2",
        ",".join(f"{v:.12g}" for v in rec.axis2),
    ]
