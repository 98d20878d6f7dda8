"""Accuracy on the real DIODEM recordings (skipped when ../shared is absent).

These guard the figures in the README against regressions; the full table is printed by
``benchmarks/accuracy.py``.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from .conftest import require_diodem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


# these judge accuracy; the warnings the recordings cause (phases with the hinge axis vertical)
# are the tests of magfree.inputs.quality's business
@pytest.mark.filterwarnings("ignore::magfree.inputs.quality.MagfreeWarning")
@pytest.mark.parametrize("kind", ["rigid", "nonrigid"])
def test_kc_beats_qmt_and_stays_near_the_floor(kind):
    root = require_diodem()
    import accuracy  # benchmarks/accuracy.py

    offset = accuracy.aligned_offset(root)
    assert abs(offset - 0.0286) < 0.5e-3  # the optical truth runs 28.6 ms late
    try:
        import qmt  # noqa: F401
    except ImportError:
        has_qmt = False
    else:
        has_qmt = True
    rows = accuracy.run_group(root, kind, use_qmt=has_qmt, offset_s=offset)
    excess = [r["kc"].mean - r["floor"].mean for r in rows]
    excess_causal = [r["kc_causal"].mean - r["floor_causal"].mean for r in rows]
    assert np.mean(excess) < 0.8
    assert np.mean(excess_causal) < 1.3
    if has_qmt:  # qmt in the same run: within 0.1° of it or below on every pair
        assert all(r["kc"].mean < r["qmt"].mean + 0.1 for r in rows)
        assert rows[2]["kc"].mean < rows[2]["qmt"].mean - 2.0
    # the baselines are far worse, as in the paper's Table 1
    assert all(r["6d"].mean > r["kc"].mean + 2 for r in rows)
