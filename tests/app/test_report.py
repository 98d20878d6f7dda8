"""The report figure of ``magfree track --report`` and its summary figures."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

import magfree
from magfree.app import report
from magfree.sim.simulate import simulate_hinge

from ..io.files import recording


@pytest.fixture(scope="module")
def tracked():
    rec = recording()
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    return rec, r


def test_figures_summarise_the_result(tracked):
    rec, r = tracked
    f = report.figures(r, rec.t, rec.quat_rel)
    assert f.samples == len(rec.t) and f.rate == rec.rate
    assert f.angle_min_deg <= f.angle_max_deg and 0.0 <= f.certain_fraction <= 1.0
    assert f.error is not None and f.floor is not None
    assert f.error.mean < 5.0 and f.excess_deg == pytest.approx(f.error.mean - f.floor.mean)
    lines = f.lines()
    assert len(lines) == 3 and "error vs truth" in lines[2]
    assert len(report.figures(r, rec.t).lines()) == 2


@pytest.mark.parametrize(("suffix", "with_truth"), [(".png", True), (".pdf", False)])
def test_report_file_is_written(tracked, tmp_path, suffix, with_truth):
    rec, r = tracked
    fig = report.plot_report(
        r, rec.t + 3.0, rec.quat_rel if with_truth else None, title="imu1.csv + imu2.csv"
    )
    assert len(fig.axes) == (5 if with_truth else 4)  # panels + the rating's twin axis
    path = report.save(fig, tmp_path / f"r{suffix}")
    assert path.stat().st_size > 5_000


def test_report_marks_missing_and_uncertain_spans(tracked, tmp_path):
    rec, r = tracked
    q = r.quat_rel.copy()
    q[100:200] = np.nan
    rating = r.rating.copy()
    rating[300:400] = 0.1
    from dataclasses import replace

    fig = report.plot_report(replace(r, quat_rel=q, rating=rating), rec.t)
    labels = [h.get_label() for h in fig.axes[0].get_legend().legend_handles]
    assert "no estimate" in labels and "δ uncertain (rating < 0.3)" in labels
    report.save(fig, tmp_path / "m.png")


def test_plot_tracking_stays_readable_on_long_recordings():
    rec = simulate_hinge(duration=90.0, rate=100.0, seed=4)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    fig = report.plot_tracking(r, truth_quat_rel=rec.quat_rel, baselines={"6D": rec.quat_rel})
    ax_j, ax_d, ax_r, ax_e = fig.axes[:4]
    lo, hi = ax_j.get_xlim()
    assert hi - lo == pytest.approx(report.ZOOM_SECONDS)  # the joint angle: a readable window
    assert "zoom" in ax_j.get_ylabel()
    assert ax_r.get_xlim() == ax_d.get_xlim() == ax_e.get_xlim()  # the rest: the whole recording
    assert ax_d.get_xlim()[1] - ax_d.get_xlim()[0] > 80.0
    # long traces are binned (each pixel column's range and mean), not 9000 points
    assert all(len(line.get_xdata()) <= report.MAX_POINTS for line in ax_r.get_lines())
    rating_axis = fig.axes[4]  # the twin axis of δ
    assert any("best possible" in text.get_text() for text in rating_axis.texts)
    labels = [t.get_text() for t in ax_e.get_legend().get_texts()]
    assert labels[-2].startswith("magfree (KC)") and labels[-1].startswith("heading-oracle")
    plt.close(fig)
