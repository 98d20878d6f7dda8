"""The report figure of ``magfree track --report`` and its summary figures."""

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pytest

import magfree
from magfree.app import report
from magfree.evaluation import evaluate
from magfree.sim.simulate import simulate_hinge

from ..conftest import NOISE_FREE
from ..io.files import recording


@pytest.fixture(scope="module")
def tracked():
    rec = recording()
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    return rec, r


@pytest.fixture(scope="module")
def damaged(tracked):
    """The result with 100 samples without estimate and 100 more with an uncertain δ."""
    rec, r = tracked
    q = r.quat_rel.copy()
    q[100:200] = np.nan
    rating = r.rating.copy()
    rating[300:400] = 0.1
    return rec, replace(r, quat_rel=q, rating=rating)


def test_figures_are_the_numbers_of_the_result(damaged):
    rec, r = damaged
    f = report.figures(r, rec.t, rec.quat_rel, truth_offset_s=0.012)
    assert f.samples == len(rec.t) == 1000 and f.rate == rec.rate
    assert f.duration == pytest.approx(20.0)  # 1000 samples of 20 ms
    angle = np.degrees(r.joint_angle)
    assert (f.angle_min_deg, f.angle_max_deg) == (np.nanmin(angle), np.nanmax(angle))
    assert f.missing_fraction == pytest.approx(0.1)
    assert f.certain_fraction == pytest.approx(np.mean(r.rating >= report.UNCERTAIN_RATING))
    assert f.certain_fraction <= 0.9  # the 100 uncertain samples are not certain
    res = np.degrees(r.residual)
    assert f.residual_median_deg == pytest.approx(np.median(res[np.isfinite(res)]))
    # the error against the truth: the convention of magfree.evaluation (after 5 s)
    err = evaluate.summarize(evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel), rec.rate)
    assert f.error == err and f.error.mean < 1.0
    # the floor on the samples that have an estimate, so the excess compares like with like
    floor = evaluate.orientation_error_deg(
        rec.quat_rel, evaluate.oracle_quat_rel(r.quat1, r.quat2, rec.quat_rel)
    )
    floor[100:200] = np.nan
    assert f.floor == evaluate.summarize(floor, rec.rate)
    assert f.excess_deg == pytest.approx(f.error.mean - f.floor.mean)
    head, certain, error = f.lines()
    assert head == (
        f"1000 samples at 50 Hz (20.0 s); joint angle {f.angle_min_deg:.1f}° … "
        f"{f.angle_max_deg:.1f}°"
    )
    assert f"certain (rating ≥ 0.3) {100 * f.certain_fraction:.0f} %" in certain
    assert certain.endswith("; no estimate 10.0 %")
    assert f"mean {err.mean:.2f}°, max {err.max:.1f}°" in error
    assert f"floor {f.floor.mean:.2f}°, excess {f.excess_deg:.2f}°" in error
    assert error.endswith("truth time offset +12.0 ms")


def test_figures_without_truth_have_no_error_line(tracked):
    rec, r = tracked
    f = report.figures(r, rec.t, truth_offset_s=0.012)
    assert f.error is f.floor is f.truth_offset_s is None
    assert np.isnan(f.excess_deg)
    assert len(f.lines()) == 2 and not any("truth" in line for line in f.lines())
    assert "no estimate" not in f.lines()[1]  # nothing missing: not mentioned


def _panel(fig, ylabel: str):
    return next(ax for ax in fig.axes if ax.get_ylabel().startswith(ylabel))


def test_report_shows_the_result_and_the_truth(tracked):
    rec, r = tracked
    t = rec.t + 3.0
    fig = report.plot_report(r, t, rec.quat_rel, title="imu1.csv + imu2.csv", truth_offset_s=0.012)
    title = "\n".join(text.get_text() for text in fig.texts)
    assert title.startswith("imu1.csv + imu2.csv  ·  KC offline")
    assert "axis1 (0.360, 0.800, 0.480) in S1" in title and "— given" in title
    assert "joint angle zero: default (hinge frames coincide)" in title
    for line in report.figures(r, t, rec.quat_rel, 0.012).lines():
        assert line in title
    # the joint angle, estimated and true, in degrees over the times given
    ax = _panel(fig, "joint angle")
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["joint angle"].get_xdata(), t)
    np.testing.assert_allclose(lines["joint angle"].get_ydata(), np.degrees(r.joint_angle))
    true = magfree.joint.joint_angle(rec.quat_rel, r.axis1, r.axis2)
    np.testing.assert_allclose(lines["truth"].get_ydata(), np.degrees(true))
    assert ax.get_xlim() == (t[0], t[-1])
    # δ unwrapped, the residual in degrees; the rating on its own axis with its best value
    (delta,) = _panel(fig, "heading offset").get_lines()
    np.testing.assert_allclose(np.radians(delta.get_ydata()), np.unwrap(r.heading_offset))
    (res,) = _panel(fig, "constraint").get_lines()
    np.testing.assert_allclose(res.get_ydata(), np.degrees(r.residual))
    rating_ax = _panel(fig, "rating")
    np.testing.assert_array_equal(rating_ax.get_lines()[0].get_ydata(), r.rating)
    best = report.best_rating(rec.rate, causal=False)
    assert any(f"best possible {best:.2f}" in text.get_text() for text in rating_ax.texts)
    # the error panel: the error and the floor with their means, as the figures say
    err_ax = _panel(fig, "orientation")
    f = report.figures(r, t, rec.quat_rel)
    kc = next(ln for ln in err_ax.get_lines() if ln.get_label().startswith("magfree"))
    assert kc.get_label() == f"magfree: mean {f.error.mean:.2f}°"
    np.testing.assert_allclose(
        kc.get_ydata(), evaluate.orientation_error_deg(rec.quat_rel, r.quat_rel)
    )
    labels = [ln.get_label() for ln in err_ax.get_lines()]
    assert f"heading-oracle floor: mean {f.floor.mean:.2f}°" in labels
    dashed = [ln.get_ydata()[0] for ln in err_ax.get_lines() if ln.get_linestyle() == "--"]
    assert f.error.mean in dashed and f.floor.mean in dashed
    plt.close(fig)


@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".pdf", b"%PDF")])
def test_report_file_is_written(tracked, tmp_path, suffix, magic):
    rec, r = tracked
    fig = report.plot_report(r, rec.t)
    assert len(fig.axes) == 4  # no truth: no error panel (angle, δ with the rating, residual)
    assert not any(ax.get_ylabel().startswith("orientation") for ax in fig.axes)
    path = report.save(fig, tmp_path / f"r{suffix}")
    assert path.read_bytes()[:4] == magic and path.stat().st_size > 5_000
    assert not plt.fignum_exists(fig.number)  # saved and closed


def test_report_marks_missing_and_uncertain_spans(damaged):
    rec, r = damaged
    fig = report.plot_report(r, rec.t)
    ax = fig.axes[0]
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert "no estimate" in labels and "δ uncertain (rating < 0.3)" in labels
    spans = {p.get_label(): p.get_x() for p in ax.patches if not p.get_label().startswith("_")}
    half = 0.5 / rec.rate
    # each span covers its samples, half a sample interval either side
    missing = next(p for p in ax.patches if p.get_label() == "no estimate")
    uncertain = next(p for p in ax.patches if p.get_label().startswith("δ uncertain"))
    assert missing.get_x() == pytest.approx(rec.t[100] - half)
    assert missing.get_x() + missing.get_width() == pytest.approx(rec.t[199] + half)
    assert uncertain.get_x() == pytest.approx(rec.t[300] - half)
    assert uncertain.get_x() + uncertain.get_width() == pytest.approx(rec.t[399] + half)
    assert len(spans) == 2  # one span each: nothing else is shaded
    plt.close(fig)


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


def test_report_draws_what_it_says(tmp_path):
    rec = simulate_hinge(duration=90.0, rate=100.0, seed=2)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    q = r.quat_rel.copy()
    q[1000:1200] = np.nan
    rating = r.rating.copy()
    rating[3000:3500] = 0.1
    rating[1000:1200] = 0.1  # uncertain and missing at once: shaded only as missing
    fig = report.plot_report(replace(r, quat_rel=q, rating=rating), rec.t, rec.quat_rel, "x")
    ax0 = fig.axes[0]
    labels = [h.get_label() for h in ax0.get_legend().legend_handles]
    assert {"truth", "joint angle", "zoom below", "no estimate"} <= set(labels)
    assert "δ uncertain (rating < 0.3)" in labels
    spans = [p for p in ax0.patches if p.get_label() == "δ uncertain (rating < 0.3)"]
    assert len(spans) == 1  # one span: 3000–3500 only (the missing span is not also orange)
    title = "\n".join(t.get_text() for t in fig.texts)  # the suptitle is one of them
    assert "axes: axis1" in title and "given" in title and "joint angle zero" in title
    zoom = fig.axes[1]
    assert zoom.get_xlim()[1] - zoom.get_xlim()[0] == pytest.approx(report.ZOOM_SECONDS)
    err_ax = next(ax for ax in fig.axes if ax.get_ylabel().startswith("orientation"))
    err_labels = [t.get_text() for t in err_ax.get_legend().get_texts()]
    assert any(s.startswith("heading-oracle floor: mean") for s in err_labels)
    floor_line = next(ln for ln in err_ax.lines if ln.get_label().startswith("heading-oracle"))
    kc_line = next(ln for ln in err_ax.lines if ln.get_label().startswith("magfree"))
    assert floor_line.get_zorder() > kc_line.get_zorder()  # the floor is drawn over the error
    assert len(kc_line.get_xdata()) <= report.MAX_POINTS  # long traces are binned
    # the floor's grey area reaches up to its line (the bins' mean), not to the bins' maxima
    (area,) = [c for c in err_ax.collections if c.get_zorder() == 3]
    top = max(path.vertices[:, 1].max() for path in area.get_paths())
    assert top == pytest.approx(np.nanmax(floor_line.get_ydata()), rel=1e-6)
    report.save(fig, tmp_path / "r.png")


@pytest.mark.parametrize("causal", [False, True])
def test_rating_on_a_perfect_hinge_reaches_its_stated_best(causal):
    rec = simulate_hinge(duration=60.0, seed=3, **NOISE_FREE)
    r = magfree.track(
        rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, causal=causal
    )
    best = report.best_rating(rec.rate, causal)
    assert 0.5 < best < 0.75  # documented: 0.71 offline, 0.57 causal
    assert np.nanmax(r.rating) == pytest.approx(best, abs=0.03)


def test_report_of_a_two_axis_joint_names_both_angles_and_draws_the_signed_residual(tracked):
    rec = simulate_hinge(duration=30.0, rate=50.0, seed=1, dof=2)
    r = magfree.track(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2, dof=2)
    beta = np.degrees(r.joint_angles[:, 1])
    f = report.figures(r, rec.t)
    assert f.angle2_range_deg == (np.nanmin(beta), np.nanmax(beta))
    assert f"angle2 β {np.nanmin(beta):.1f}° … {np.nanmax(beta):.1f}°" in f.lines()[0]
    assert report.figures(tracked[1]).angle2_range_deg is None  # a hinge: its one angle
    fig = report.plot_report(r, rec.t, rec.quat_rel, "x")
    labels = [h.get_label() for h in fig.axes[0].get_legend().legend_handles]
    assert {"angle1 α (about axis1)", "angle2 β (about axis2)"} <= set(labels)
    ax = _panel(fig, "residual γ")
    gamma = np.degrees(r.residual)
    assert gamma.min() < 0 < gamma.max()  # γ takes both signs here, and both are shown
    assert ax.get_ylim()[0] < gamma.min() and ax.get_ylim()[1] > gamma.max()
    plt.close(fig)


def test_report_scores_and_names_the_declared_soft_mount():
    rec = simulate_hinge(duration=30.0, rate=50.0, seed=2, wobble_rms=0.04)
    args = (rec.gyr1, rec.acc1, rec.gyr2, rec.acc2, rec.rate, rec.axis1, rec.axis2)
    soft = magfree.track(*args, settings=magfree.Settings(mount="soft"))
    f = report.figures(soft, rec.t, rec.quat_rel)
    want = evaluate.orientation_error_deg(rec.quat_rel, soft.quat_rel_segments)
    assert f.mount == "soft" and f.error == evaluate.summarize(want, rec.rate)
    assert f.error.mean < f.floor.mean  # the segments' truth: below the heading-oracle floor
    lines = f.lines()
    assert any(line.startswith("mount soft (declared)") for line in lines)
    assert any("error vs truth after 5 s (mount soft)" in line for line in lines)
    fig = report.plot_report(soft, rec.t, rec.quat_rel)
    title = "\n".join(t.get_text() for t in fig.texts)
    assert "mount: soft (declared)" in title
    plt.close(fig)
