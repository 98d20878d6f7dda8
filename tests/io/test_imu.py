"""Column aliases, units and their checks, one- and two-file IMU CSVs, truth files."""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from magfree.inputs.quality import MagfreeWarning
from magfree.io import columns
from magfree.io.checks import DataWarning
from magfree.io.imu import Units, read_imu_csv, read_imu_pair_csv
from magfree.io.recording import RecordingSpec, load, load_truth

from .files import imu_table, recording, write_csv, write_pair


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("gyr_x", ("gyr", 0, None)),
        ("Gyr_X", ("gyr", 0, None)),
        ("gyro_y", ("gyr", 1, None)),
        ("GyroscopeZ", ("gyr", 2, None)),
        ("gx", ("gyr", 0, None)),
        ("accel_x", ("acc", 0, None)),
        ("Acc_Y", ("acc", 1, None)),
        ("acceleration.z", ("acc", 2, None)),
        ("ax", ("acc", 0, None)),
        ("Mag_Z", ("mag", 2, None)),
        ("magnetic field x", ("mag", 0, None)),
        ("gyr_x_dps", ("gyr", 0, "deg/s")),
        ("acc_z_g", ("acc", 2, "g")),
        ("FreeAcc_X", None),
        ("quat_w", None),
    ],
)
def test_vector_aliases(name, expected):
    assert columns.vector_component(columns.parse_name(name).key) == expected


def test_units_in_brackets_time_and_quaternion_names():
    p = columns.parse_name(" Gyr_X [deg/s] ")
    assert (p.key, p.unit) == ("gyr_x", "deg/s")
    assert columns.parse_name("acc_x (m/s²)").unit == "m/s^2"
    assert columns.time_column("timestamp") == "s"
    assert columns.time_column("time_ms") == "ms"
    assert columns.time_column("gyr_x") is None
    assert [columns.quat_component(k) for k in ("q_w", "quat_x", "qy", "quaternion_3")] == [
        0,
        1,
        2,
        3,
    ]
    assert columns.strip_sensor_prefix("imu2_gyr_x") == (2, "gyr_x")


def test_reads_aliased_columns_in_other_units(tmp_path):
    rec = recording()
    d = imu_table(rec, 1)
    names = [
        "Time",
        "Gyr_X",
        "Gyr_Y",
        "Gyr_Z",
        "Acc_X",
        "Acc_Y",
        "Acc_Z",
        "Mag_X",
        "Mag_Y",
        "Mag_Z",
    ]
    data = d.copy()
    data[:, 0] *= 1000.0  # ms
    data[:, 1:4] = np.degrees(data[:, 1:4])
    data[:, 4:7] /= 9.80665
    p = write_csv(tmp_path / "x.csv", names, data)
    imu = read_imu_csv(p, Units(gyr="deg/s", acc="g", time="ms"))
    assert np.allclose(imu.gyr, rec.gyr1, atol=1e-8)
    assert np.allclose(imu.acc, rec.acc1, atol=1e-7)
    assert np.allclose(imu.t, rec.t, atol=1e-9)
    assert imu.names["gyr"] == ["Gyr_X", "Gyr_Y", "Gyr_Z"]


def test_header_units_are_used_and_must_agree_with_flags(tmp_path):
    rec = recording()
    data = imu_table(rec, 1)[:, :7].copy()
    data[:, 1:4] = np.degrees(data[:, 1:4])
    names = ["t", "gyr_x [deg/s]", "gyr_y [deg/s]", "gyr_z [deg/s]", "acc_x", "acc_y", "acc_z"]
    p = write_csv(tmp_path / "h.csv", names, data)
    assert np.allclose(read_imu_csv(p).gyr, rec.gyr1, atol=1e-8)
    with pytest.raises(ValueError, match="header says the gyroscope is in deg/s"):
        read_imu_csv(p, Units(gyr="rad/s"))


@pytest.mark.parametrize(
    ("transform", "message"),
    [
        (lambda d: d.__setitem__((slice(None), slice(1, 4)), np.degrees(d[:, 1:4])), "deg/s"),
        (lambda d: d.__setitem__((slice(None), slice(4, 7)), d[:, 4:7] / 9.81), "--acc-unit g"),
        (lambda d: d.__setitem__((slice(None), slice(4, 7)), d[:, 4:7] * 102), "--acc-unit mg"),
    ],
)
def test_units_that_contradict_the_numbers_stop(tmp_path, transform, message):
    data = imu_table(recording(), 1)[:, :7].copy()
    transform(data)
    p = write_csv(tmp_path / "u.csv", ["t", "gx", "gy", "gz", "ax", "ay", "az"], data)
    with pytest.raises(ValueError, match=message) as info:
        read_imu_csv(p)
    text = str(info.value)
    assert str(p) in text and ("gx..gz" in text or "ax..az" in text) and "\n" not in text
    read_imu_csv(p, Units(check=False))  # the check can be switched off


def test_missing_and_duplicated_columns(tmp_path):
    data = imu_table(recording(), 1)[:, :7]
    p = write_csv(tmp_path / "m.csv", ["t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "w"], data)
    with pytest.raises(ValueError, match="no accelerometer column for z") as info:
        read_imu_csv(p)
    assert "the header has: t, gyr_x" in str(info.value)
    p = write_csv(
        tmp_path / "d.csv", ["t", "gyr_x", "Gyro_X", "gyr_z", "acc_x", "acc_y", "az"], data
    )
    with pytest.raises(ValueError, match="'gyr_x' and 'Gyro_X' both name gyr_x"):
        read_imu_csv(p)


def test_single_file_with_both_sensors(tmp_path):
    rec = recording()
    names = ["time"] + [f"IMU{s}_{q}_{c}" for s in (1, 2) for q in ("Gyr", "Acc") for c in "XYZ"]
    data = np.column_stack((rec.t, rec.gyr1, rec.acc1, rec.gyr2, rec.acc2))
    p = write_csv(tmp_path / "both.csv", names, data)
    imu1, imu2 = read_imu_pair_csv(p)
    assert np.allclose(imu1.gyr, rec.gyr1) and np.allclose(imu2.acc, rec.acc2)
    assert np.array_equal(imu1.t, imu2.t) and imu1.mag is None
    aligned = load(RecordingSpec((p,)))
    assert aligned.n == len(rec.t)


def test_nan_rows_are_kept_and_reported_by_line(tmp_path):
    rec = recording()
    data = imu_table(rec, 1)
    data[100:150, 2] = np.nan
    p1 = write_csv(
        tmp_path / "a.csv", ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"], data
    )
    p2 = write_csv(
        tmp_path / "b.csv",
        ["t", "gx", "gy", "gz", "ax", "ay", "az", "mx", "my", "mz"],
        imu_table(rec, 2),
    )
    with pytest.warns(
        DataWarning, match=r"50 sample\(s\) missing or NaN in gx..gz \(lines 102–151"
    ):
        aligned = load(RecordingSpec((p1, p2)))
    assert np.isnan(aligned.gyr1[100:150, 1]).all() and aligned.n == len(rec.t)


def test_truth_file_with_and_without_time(tmp_path):
    rec = recording()
    a, b, truth = write_pair(tmp_path)
    spec = RecordingSpec((a, b))
    aligned = load(spec)
    q = load_truth(truth, spec, aligned)
    assert np.allclose(q, rec.quat_rel, atol=1e-8)
    p = write_csv(tmp_path / "q.csv", ["qw", "qx", "qy", "qz"], rec.quat_rel)
    assert np.allclose(load_truth(p, spec, aligned), rec.quat_rel, atol=1e-8)
    p = write_csv(tmp_path / "n.csv", ["q_w", "q_x", "q_y", "q_z"], 2 * rec.quat_rel)
    with pytest.raises(ValueError, match="not unit quaternions"):
        load_truth(p, spec, aligned)


def test_units_reject_unknown_names():
    with pytest.raises(ValueError, match="--gyr-unit: unknown unit"):
        Units(gyr="rpm")


_HEADER_WORDS = ["t", "time", "gyr_x", "gyr_y", "gyr_z", "Acc_X", "acc_y", "acc_z", "mag_x", "q"]
_CELLS = ["0", "1.5", "-2", "9.81", "", "nan", "NA", "1e40", "x", "0.01", "400"]


@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(st.sampled_from(_HEADER_WORDS), min_size=1, max_size=9),
    st.lists(st.lists(st.sampled_from(_CELLS), min_size=1, max_size=10), max_size=8),
)
def test_fuzz_imu_reader_and_time_base(tmp_path, header, rows):
    p = tmp_path / "f.csv"
    p.write_text(",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MagfreeWarning)  # DataWarning and the rest
            aligned = load(RecordingSpec((p, p), rate=10.0))
    except ValueError as exc:
        assert "\n" not in str(exc)
    else:
        assert aligned.gyr1.shape == (aligned.n, 3)
