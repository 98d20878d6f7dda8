import numpy as np

from magfree import quat
from magfree.evaluation import evaluate

from ..hinge_data import perfect_hinge


def test_oracle_floor_is_exact_for_exact_orientations(rng):
    j = np.array([1.0, 0.0, 0.0])
    q1, q2, q_rel, _ = perfect_hinge(rng, 100, j, j, 0.8)
    assert np.allclose(np.angle(np.exp(1j * (evaluate.oracle_heading(q1, q2, q_rel) - 0.8))), 0)
    floor = evaluate.oracle_quat_rel(q1, q2, q_rel)
    assert np.allclose(evaluate.orientation_error_deg(q_rel, floor), 0, atol=1e-5)


def test_summary_skips_the_start_and_missing_truth():
    e = np.concatenate((np.full(500, 100.0), np.ones(500)))
    e[700] = np.nan
    s = evaluate.summarize(e, rate=100.0)
    assert s.mean == 1.0 and s.max == 1.0 and s.samples == 499
    assert np.isnan(evaluate.summarize(np.full(10, np.nan), 100.0).mean)


def test_error_metrics(rng):
    a = quat.from_axis_angle([0, 0, 1.0], np.full(3, 0.5))
    b = quat.from_axis_angle([0, 0, 1.0], np.full(3, 0.6))
    assert np.allclose(evaluate.orientation_error_deg(a, b), np.degrees(0.1))
    assert np.allclose(evaluate.magnitude_error_deg(a, -b), np.degrees(0.1))


def test_table_formats():
    rows = [
        evaluate.Row("rec A", "KC", evaluate.ErrorSummary(1.234, 5.67, 10)),
        evaluate.Row("rec A", "6D", evaluate.ErrorSummary(10.0, 20.0, 10)),
        evaluate.Row("rec B", "KC", evaluate.ErrorSummary(2.0, 3.0, 10)),
    ]
    text = evaluate.format_table(rows)
    assert "1.23 / 5.7" in text and "—" in text
    md = evaluate.format_table(rows, markdown=True)
    assert md.splitlines()[0] == "| recording | KC | 6D |"
