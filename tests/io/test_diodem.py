from pathlib import Path

import numpy as np
import pytest

from magfree import quat
from magfree.io.diodem import HINGE_PAIRS, DiodemFile, read_diodem, truth_offset
from magfree.sim.simulate import simulate_hinge

from ..conftest import require_diodem


def test_reads_the_real_imu_and_omc_files():
    root = require_diodem()
    imu = read_diodem(root / "imu_rigid.csv")
    assert imu.rate == 40.0 and imu.segments() == ["seg1", "seg2", "seg3", "seg4", "seg5"]
    acc = imu.vector("seg3", "acc")
    assert acc.shape == (imu.n, 3)
    assert 9.0 < np.linalg.norm(acc[:20], axis=1).mean() < 10.6  # m/s², at rest at the start
    omc = read_diodem(root / "omc.csv")
    q = omc.quat("seg2")
    assert omc.rate == 30.0 and q.shape == (omc.n, 4)
    ok = np.isfinite(q).all(axis=1)
    assert 0 < (~ok).sum() < omc.n  # occlusions are NaN rows
    assert np.allclose(np.linalg.norm(q[ok], axis=1), 1.0, atol=1e-6)


def test_crafted_file(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text(
        "# sampling frequency: 60\n# units\nseg1_acc_x,seg1_acc_y,seg1_acc_z\n1,2,3\n4,,6\n"
    )
    f = read_diodem(p)
    assert f.rate == 60.0
    v = f.vector("seg1", "acc")
    np.testing.assert_array_equal(v, [[1.0, 2.0, 3.0], [4.0, np.nan, 6.0]])  # empty field: NaN
    with pytest.raises(ValueError, match="no column 'seg1_gyr_x'"):
        f.vector("seg1", "gyr")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a,b\n1,2\n", "line 1 is not '# sampling frequency"),
        ("# sampling frequency: -3\n#\nseg1_acc_x\n1\n", "not positive"),
        ("# sampling frequency: 40\n#\nfoo,bar\n1,2\n", "line 3 is not a header"),
    ],
)
def test_bad_files_say_what_is_wrong(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_diodem(p)


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        read_diodem(tmp_path / "nope.csv")


def _files(lag_s: float) -> tuple[DiodemFile, DiodemFile]:
    """A simulated IMU file at 100 Hz (seg1, seg2) and an OMC file at 30 Hz whose clock runs
    ``lag_s`` late: its sample at time τ holds the orientations of IMU time τ − lag_s."""
    rec = simulate_hinge(duration=30.0, rate=100.0, seed=2)
    imu_cols, omc_cols = {}, {}
    t_omc = np.arange(int(30.0 * 30)) / 30.0
    for seg, gyr, q in (("seg1", rec.gyr1, rec.quat1), ("seg2", rec.gyr2, rec.quat2)):
        for i, c in enumerate("xyz"):
            imu_cols[f"{seg}_gyr_{c}"] = gyr[:, i]
        q_omc = quat.resample(rec.t, q, t_omc - lag_s)
        for i, c in enumerate("wxyz"):
            omc_cols[f"{seg}_quat_{c}"] = q_omc[:, i]
    imu = DiodemFile(path=Path("imu.csv"), rate=100.0, columns=imu_cols)
    return imu, DiodemFile(path=Path("omc.csv"), rate=30.0, columns=omc_cols)


def test_truth_offset_from_every_segment():
    imu, omc = _files(0.0286)
    found = truth_offset(imu, omc)
    assert found.ok and abs(found.checked() - 0.0286) < 1e-3
    assert abs(truth_offset(*_files(-0.0106)).checked() + 0.0106) < 1e-3
    no_quats = DiodemFile(path=Path("omc.csv"), rate=30.0, columns={"seg9_quat_w": np.ones(3)})
    with pytest.raises(ValueError, match="no segment with both gyroscope and OMC quaternion"):
        truth_offset(imu, no_quats)


def test_hinge_pairs_are_the_arm_chain():
    # seg1 –(free)– seg2 –(x)– seg3 –(y)– seg4 –(z)– seg5: neighbours, one unit axis each
    assert [(a, b) for a, b, _ in HINGE_PAIRS] == [
        ("seg2", "seg3"),
        ("seg3", "seg4"),
        ("seg4", "seg5"),
    ]
    assert [ax for _, _, ax in HINGE_PAIRS] == [tuple(r) for r in np.eye(3)]
