"""Two-axis joints on the real DIODEM recordings (skipped when ../shared is absent).

Guards the README's 2-DoF figures through the package's own evaluation (``magfree evaluate
--dof 2``'s rows) against the time-aligned truth; the full table, with qmt and the middle
segment, is printed by ``benchmarks/dof2.py``.
"""

import numpy as np
import pytest

import magfree
from magfree import evaluate
from magfree.app.runner import compare
from magfree.io.recording import RecordingSpec, load
from magfree.io.truth import read_truth_diodem_file

from .conftest import diodem_truth_offset, qmt_quat_rel, require_diodem

# the universal joints of the arm without its middle sensor: (S1, S2, axis1, axis2)
CASES = (
    ("seg2", "seg4", (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    ("seg3", "seg5", (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
)


def _cases(root, kind):
    """Per universal joint: the recording, the aligned truth, its axes and ``compare``'s means."""
    omc = root / "omc.csv"
    offset = diodem_truth_offset(root)
    for a, b, j1, j2 in CASES:
        aligned = load(RecordingSpec(inputs=(root / f"imu_{kind}.csv",), segments=(a, b)))
        truth = read_truth_diodem_file(omc, (a, b)).synced(aligned, offset).quat_rel
        rows = {r.method: r.summary.mean for r in compare(aligned, truth, j1, j2, a + b, dof=2)}
        yield aligned, truth, j1, j2, rows


@pytest.mark.filterwarnings("ignore::magfree.inputs.quality.MagfreeWarning")
@pytest.mark.parametrize("kind", ["rigid", "nonrigid"])
def test_two_axis_joints_beat_qmt_euler_offline(kind):
    root = require_diodem()
    pytest.importorskip("qmt", reason="qmt not installed (pip install '.[bench]')")
    for aligned, truth, j1, j2, rows in _cases(root, kind):
        # qmt's 2D euler on the same offline orientations, in this run
        kc = magfree.track(
            aligned.gyr1, aligned.acc1, aligned.gyr2, aligned.acc2, aligned.rate, j1, j2, dof=2
        )
        q = qmt_quat_rel(aligned, kc, [j1, j2], "euler")
        qmt_mean = evaluate.summarize(evaluate.orientation_error_deg(truth, q), aligned.rate)
        assert rows["KC"] < qmt_mean.mean


@pytest.mark.filterwarnings("ignore::magfree.inputs.quality.MagfreeWarning")
@pytest.mark.parametrize("kind", ["rigid", "nonrigid"])
def test_two_axis_joints_near_their_floor(kind):
    root = require_diodem()
    means = [
        (rows["KC"], rows["floor"], rows["KC causal"], rows["floor causal"])
        for *_, rows in _cases(root, kind)
    ]
    kc, floor, kc_causal, floor_causal = np.mean(means, axis=0)
    # measured (README): excess over the floor offline 1.46° rigid, 1.87° soft tissue; causal
    # (over the online orientations' floor) 1.65° and 2.51°
    offline, causal = (1.7, 1.9) if kind == "rigid" else (2.1, 2.8)
    assert kc - floor < offline
    assert kc_causal - floor_causal < causal
