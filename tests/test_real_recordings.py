"""Accuracy on the real DIODEM recordings (skipped when ../shared is absent).

These guard the README's figures against regressions through the package's own evaluation (the
rows of ``magfree evaluate``: KC offline and causal, their heading-oracle floors, 6D with the
initial pose, 9D), against the time-aligned truth; the full table, with qmt beside it, is printed
by ``benchmarks/accuracy.py``.
"""

import warnings

import numpy as np
import pytest

import magfree
from magfree.app.runner import compare
from magfree.inputs.quality import MagfreeWarning
from magfree.io import diodem
from magfree.io.recording import RecordingSpec, load
from magfree.io.truth import read_truth_diodem_file

from .conftest import qmt_quat_rel, require_diodem


# these judge accuracy; the warnings the recordings cause (phases with the hinge axis vertical)
# are the tests of magfree.inputs.quality's business
@pytest.fixture(scope="module", params=["rigid", "nonrigid"])
def pairs(request):
    """Per DIODEM hinge pair of one mounting: the recording, its aligned truth, the axis and
    the rows of ``magfree evaluate`` (mean errors)."""
    root = require_diodem()
    omc = root / "omc.csv"
    offset = diodem.truth_offset(
        diodem.read_diodem(root / "imu_rigid.csv"), diodem.read_diodem(omc)
    ).checked()
    assert abs(offset - 0.0286) < 0.5e-3  # the optical truth runs 28.6 ms late
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MagfreeWarning)
        for a, b, axis in diodem.HINGE_PAIRS:
            spec = RecordingSpec(inputs=(root / f"imu_{request.param}.csv",), segments=(a, b))
            aligned = load(spec)
            truth = read_truth_diodem_file(omc, (a, b)).synced(aligned, offset).quat_rel
            rows = {r.method: r.summary.mean for r in compare(aligned, truth, axis, axis, a + b)}
            out.append((aligned, truth, axis, rows))
    return out


def test_kc_stays_near_the_floor_and_beats_the_baselines(pairs):
    excess = [rows["KC"] - rows["floor"] for *_, rows in pairs]
    excess_causal = [rows["KC causal"] - rows["floor causal"] for *_, rows in pairs]
    for *_, rows in pairs:  # the baselines are far worse, as in the paper's Table 1
        assert rows["6D + initial pose"] > rows["KC"] + 2 and rows["9D"] > rows["KC"]
    assert np.mean(excess) < 0.8
    assert np.mean(excess_causal) < 1.3


@pytest.mark.filterwarnings("ignore::magfree.inputs.quality.MagfreeWarning")
def test_kc_beats_qmt(pairs):
    pytest.importorskip("qmt", reason="qmt not installed (pip install '.[bench]')")
    qmt_vs_kc = []
    for aligned, truth, axis, rows in pairs:
        kc = magfree.track(
            aligned.gyr1, aligned.acc1, aligned.gyr2, aligned.acc2, aligned.rate, axis, axis
        )
        q_qmt = qmt_quat_rel(aligned, kc, axis, "1d_corr")
        err = magfree.evaluate.orientation_error_deg(truth, q_qmt)
        qmt_vs_kc.append(magfree.evaluate.summarize(err, aligned.rate).mean - rows["KC"])
    # qmt in the same run: within 0.1° of it or below on every pair, far above on seg4-seg5
    assert min(qmt_vs_kc) > -0.1
    assert qmt_vs_kc[2] > 2.0
