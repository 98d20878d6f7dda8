"""Vendor exports (magfree.io.exports via read_table): files written here after each vendor's
documented layout, small, from a simulated hinge."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from magfree.inputs.quality import MagfreeWarning
from magfree.io.imu import Units, read_imu_csv
from magfree.io.table import read_table

from .files import recording

N = 300


def _rows(columns: list[np.ndarray], sep: str, fmt: str = "{:.6f}") -> str:
    rows = zip(*columns, strict=True)
    return "".join(sep.join(fmt.format(v) for v in row) + "\n" for row in rows)


def _read(path, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MagfreeWarning)
        imu = read_imu_csv(path, Units(**kw))
    return imu, [str(w.message) for w in caught if issubclass(w.category, MagfreeWarning)]


def test_xsens_mt_manager_text_export(tmp_path):
    rec = recording()
    # MT Manager: '//' preamble, tab-separated, PacketCounter, SampleTimeFine (10 kHz ticks,
    # here wrapping past 2^32), Acc in m/s², Gyr in rad/s
    ticks = (2**32 - 1500 + np.arange(N) * 200) % 2**32  # 50 Hz = 200 ticks of 100 µs
    pre = (
        "// General information:\n//  MT Manager version: 2022.2.0\n"
        "// Device information:\n//  DeviceId: 00B42D4F\n// Update Rate: 50.0Hz\n"
        "// Filter Profile: human (46.1)\n// Coordinate system: ENU\n"
    )
    head = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n"
    cols = [np.arange(N), ticks, *rec.acc1[:N].T, *rec.gyr1[:N].T]
    p = tmp_path / "MT_012005D6_009-001_00B421E6.txt"
    p.write_text(pre + head + _rows(cols, "\t"))
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)
    np.testing.assert_allclose(imu.acc, rec.acc1[:N], atol=1e-6)
    np.testing.assert_allclose(np.diff(imu.t), 0.02, atol=1e-9)  # unwrapped, in s
    assert imu.rate == 50.0
    (note,) = notes
    assert "Xsens MT Manager" in note and "skipped 7 preamble line(s)" in note
    assert "SampleTimeFine (100 µs ticks)" in note and "1 counter wrap" in note


def test_xsens_mt_manager_export_with_empty_sample_time(tmp_path):
    rec = recording()
    pre = "// Start Time: Unknown\n// Update Rate: 50.0Hz\n"
    head = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n"
    body = "".join(
        f"{k:05d}\t\t" + "\t".join(f"{v:.6f}" for v in (*rec.acc1[k], *rec.gyr1[k])) + "\n"
        for k in range(N)
    )
    p = tmp_path / "mt.txt"
    p.write_text(pre + head + body)
    imu, notes = _read(p)
    assert imu.t is None and imu.rate == 50.0  # the rate from '// Update Rate'
    assert "SampleTimeFine is empty" in notes[0]


def test_movella_dot_csv_export(tmp_path):
    rec = recording()
    # DOT: 'sep=,' and key lines, a copyright line and a blank line; SampleTimeFine in µs;
    # Gyr in deg/s, Acc in m/s²
    us = 2974023062 + np.arange(N) * 20000
    pre = (
        "sep=,\nDeviceTag:,knee\nFirmwareVersion:,2.0.0\nAppVersion:,2023.0\n"
        "OutputRate:,50Hz\nStartTime: ,2023-08-30_17:05:05_000 GMT+2\n© Movella 2005-2023\n\n"
    )
    head = (
        "PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n"
    )
    euler = np.zeros((3, N))
    cols = [np.arange(N), us, *euler, *rec.acc2[:N].T, *np.degrees(rec.gyr2[:N]).T]
    p = tmp_path / "knee_D4CA6EF17860_20230830_170505.csv"
    p.write_text(pre + head + _rows(cols, ","))
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr2[:N], atol=1e-7)  # deg/s read as such
    assert imu.rate == 50.0  # 'OutputRate:,50Hz'
    np.testing.assert_allclose(np.diff(imu.t), 0.02, atol=1e-9)
    (note,) = notes
    assert "Movella DOT" in note and "deg/s" in note and "skipped 7 preamble line(s)" in note


def test_opensim_sto_with_vector_cells(tmp_path):
    rec = recording()
    # OpenSim storage: metadata up to 'endheader', tab-separated, Vec3 cells 'x,y,z'
    head = "DataRate=50.000000\nDataType=Vec3\nversion=3\nOpenSimVersion=4.4\nendheader\n"
    names = "time\tgyr\tacc\n"
    body = "".join(
        f"{rec.t[k]:.4f}\t"
        + ",".join(f"{v:.6f}" for v in rec.gyr1[k])
        + "\t"
        + ",".join(f"{v:.6f}" for v in rec.acc1[k])
        + "\n"
        for k in range(N)
    )
    p = tmp_path / "femur_imu.sto"
    p.write_text(head + names + body)
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)
    np.testing.assert_allclose(imu.t, rec.t[:N], atol=1e-4)
    assert imu.rate == 50.0 and "OpenSim storage" in notes[0] and "gyr_x" in notes[0]


def test_opensense_table_of_one_quantity_is_refused_with_what_it_lacks(tmp_path):
    # an OpenSense acceleration table: one Vec3 column per IMU, no gyroscope
    head = "DataRate=50\nDataType=Vec3\nendheader\ntime\tfemur_imu\ttibia_imu\n"
    body = "".join(f"{k / 50:.2f}\t0,0,9.81\t0,0,9.81\n" for k in range(20))
    p = tmp_path / "walk_accelerations.sto"
    p.write_text(head + body)
    with pytest.raises(ValueError) as info:
        _read(p)
    msg = str(info.value)
    assert "\n" not in msg and "OpenSim storage" in msg and "no gyroscope column for x" in msg
    assert "found: time time" in msg and "missing: gyroscope x, gyroscope y" in msg
    assert "femur_imu_x" in msg


def test_pandas_index_column_and_comment_preamble(tmp_path):
    rec = recording()
    cols = [np.arange(N), rec.t[:N], *rec.gyr1[:N].T, *rec.acc1[:N].T]
    for first in ("", "Unnamed: 0"):
        p = tmp_path / "pandas.csv"
        head = f"{first},t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n"
        p.write_text("// exported by my logger\n// subject 7\n" + head + _rows(cols, ","))
        imu, notes = _read(p)
        np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)
        assert "unnamed index" in notes[0] and "skipped 2 preamble line(s)" in notes[0]
        with pytest.warns(MagfreeWarning, match="unnamed index"):
            assert read_table(p).names[0] == "t"


def test_plain_hash_comments_stay_silent(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("# sampling frequency: 50\n# made here\nt,a\n0,1\n0.02,2\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        table = read_table(p)
    assert table.rate_comment() == 50.0 and table.n == 2


def test_missing_columns_say_what_was_found(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("t,acc_x,acc_y,acc_z,gyr_x\n0,0,0,9.8,0\n0.02,0,0,9.8,0\n")
    with pytest.raises(ValueError) as info:
        _read(p)
    msg = str(info.value)
    assert "found: gyroscope gyr_x; accelerometer acc_x, acc_y, acc_z; time t" in msg
    assert "missing: gyroscope y, gyroscope z" in msg


def _sto_table(path, t, columns: dict[str, np.ndarray]) -> None:
    """An OpenSim Vec3 table as STOFileAdapter lays it out: metadata, endheader, tab/comma."""
    head = "DataRate=50.000000\nDataType=Vec3\nversion=3\nOpenSimVersion=4.4\nendheader\n"
    names = "time\t" + "\t".join(columns) + "\n"
    body = "".join(
        f"{t[k]:.4f}\t"
        + "\t".join(",".join(f"{v:.7f}" for v in x[k]) for x in columns.values())
        + "\n"
        for k in range(len(t))
    )
    path.write_text(head + names + body)


def test_opensense_pair_of_tables(tmp_path):
    from magfree.io.recording import RecordingSpec, load

    rec = recording()
    g = tmp_path / "walk_angular_velocity.sto"
    a = tmp_path / "walk_linear_accelerations.sto"
    still = np.zeros_like(rec.gyr1)
    _sto_table(g, rec.t, {"pelvis_imu": still, "femur_imu": rec.gyr1, "tibia_imu": rec.gyr2})
    _sto_table(
        a, rec.t, {"pelvis_imu": still + [0, 0, 9.81], "femur_imu": rec.acc1, "tibia_imu": rec.acc2}
    )
    with pytest.raises(ValueError, match="--segments A,B"):  # three IMUs: which two?
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MagfreeWarning)
            load(RecordingSpec((g, a)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        aligned = load(RecordingSpec((a, g), segments=("femur_imu", "tibia_imu")))
    np.testing.assert_allclose(aligned.gyr1, rec.gyr1, atol=1e-6)
    np.testing.assert_allclose(aligned.acc2, rec.acc2, atol=1e-6)
    with pytest.raises(ValueError, match="give its angular-velocity and its linear-acc"):
        with warnings.catch_warnings():  # one table alone: say what else is needed
            warnings.simplefilter("ignore", MagfreeWarning)
            load(RecordingSpec((g,)))
    with pytest.raises(ValueError, match="no IMU column 'knee_imu'"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MagfreeWarning)
            load(RecordingSpec((g, a), segments=("femur_imu", "knee_imu")))


def _xsens_without_preamble(path, rec, step: int, gyr: np.ndarray) -> None:
    """An Xsens-family export saved without its preamble, comma-separated."""
    ticks = 1000 + np.arange(N) * step
    head = "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n"
    path.write_text(head + _rows([np.arange(N), ticks, *rec.acc1[:N].T, *gyr.T], ","))


def test_xsens_export_without_preamble_is_told_by_its_sample_time_step(tmp_path):
    rec = recording()
    # MT Manager exported comma-separated with the header option off: 100 µs ticks, rad/s; it
    # must not be taken for a DOT file (which would divide the gyroscope by 57)
    p = tmp_path / "mt.csv"
    _xsens_without_preamble(p, rec, 200, rec.gyr1[:N])  # 50 Hz in 100 µs ticks
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)
    np.testing.assert_allclose(np.diff(imu.t), 0.02, atol=1e-9)
    assert "Xsens MT Manager" in notes[0]
    # a DOT file without its preamble: µs, deg/s
    p = tmp_path / "dot.csv"
    _xsens_without_preamble(p, rec, 20000, np.degrees(rec.gyr1[:N]))  # 50 Hz in µs
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)
    np.testing.assert_allclose(np.diff(imu.t), 0.02, atol=1e-9)
    assert "Movella DOT" in notes[0]


def test_slash_comments_alone_do_not_make_an_xsens_file(tmp_path):
    rec = recording()
    p = tmp_path / "logger.csv"
    head = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n"
    cols = [rec.t[:N], *rec.gyr1[:N].T, *rec.acc1[:N].T]
    p.write_text("// my logger v2\n// subject 7\n" + head + _rows(cols, ","))
    imu, notes = _read(p)
    np.testing.assert_allclose(imu.gyr, rec.gyr1[:N], atol=1e-6)  # as given: rad/s
    with pytest.warns(MagfreeWarning, match="skipped 2 preamble"):
        assert read_table(p).format is None
    (note,) = notes
    assert "skipped 2 preamble line(s)" in note and "Xsens" not in note and "rad/s" not in note


def test_dot_sensor_fusion_export_says_free_acceleration_is_not_the_accelerometer(tmp_path):
    # the DOT's sensor-fusion modes export orientation and free acceleration only
    pre = "sep=,\nDeviceTag:,knee\nMeasurement Mode:,Sensor fusion Mode - Extended(Quaternion)\n\n"
    head = (
        "PacketCounter,SampleTimeFine,Quat_W,Quat_X,Quat_Y,Quat_Z,FreeAcc_X,FreeAcc_Y,FreeAcc_Z\n"
    )
    body = "".join(f"{k},{3343444552 + 16667 * k},1,0,0,0,0.01,0.02,-0.04\n" for k in range(20))
    p = tmp_path / "knee.csv"
    p.write_text(pre + head + body)
    with pytest.raises(ValueError) as info:
        _read(p)
    msg = str(info.value)
    assert "\n" not in msg and "FreeAcc_X.. is free acceleration, gravity removed" in msg


def test_sample_time_fine_wrap_next_to_a_missing_value():
    from magfree.io import exports

    ticks = np.array([2**32 - 200, 2**32 - 100, np.nan, 100, 200.0])  # the wrap at a blank
    data = np.column_stack((np.arange(5), ticks, np.zeros(5)))
    names, out, notes = exports.convert(
        "xsens-mt", ["PacketCounter", "SampleTimeFine", "Gyr_X"], data
    )
    t = out[:, names.index("time [s]")]
    np.testing.assert_allclose(np.diff(t[[0, 1, 3, 4]]), [0.01, 0.02, 0.01], atol=1e-9)
    assert np.isnan(t[2]) and "1 counter wrap" in notes[0]
