"""The refinement's cost (A1) from per-chunk moments equals the sample-by-sample one."""

import numpy as np
import pytest

from magfree.sim.simulate import simulate_hinge
from magfree.stages import axes_moments
from magfree.stages.axes import HingeAxisEstimator
from magfree.stages.axes_problem import _Problem

FIELDS = ("slow_residual", "costs", "delta", "S", "grad", "chunk_grad", "delta_sens", "B1", "B2")


@pytest.fixture(scope="module")
def problem():
    rec = simulate_hinge(duration=120.0, rate=100.0, seed=5)
    est = HingeAxisEstimator(rec.rate)
    est.update_batch(rec.gyr1, rec.acc1, rec.gyr2, rec.acc2)
    chunks = est.kept_chunks()
    prob = _Problem(chunks, est.decimated_rate)
    _, mom = axes_moments.problems(chunks, est.decimated_rate)
    rng = np.random.default_rng(1)
    axes = []
    for j in (rec.axis1, rec.axis2):  # a few degrees off the hinge: a nonzero gradient
        v = np.asarray(j, float) + 0.05 * rng.standard_normal(3)
        axes.append(v / np.linalg.norm(v))
    return chunks, prob, mom, axes


def _close(a, b):
    for f in FIELDS:
        x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
        scale = max(float(np.max(np.abs(x))), 1e-3)
        assert np.max(np.abs(x - y)) <= 1e-11 * scale, f


def test_linearization_and_cost_as_sample_by_sample(problem):
    _, prob, mom, (j1, j2) = problem
    _close(prob.linearize(j1, j2), mom.linearize(j1, j2))
    assert mom.cost(j1, j2) == pytest.approx(prob.cost(j1, j2), rel=1e-10)
    assert float(np.max(np.abs(prob.linearize(j1, j2).grad))) > 1e-3  # not at the optimum


def test_subset_as_the_problem_on_those_chunks(problem):
    chunks, prob, mom, (j1, j2) = problem
    part = np.array([1, 2, 5, 8, 9])
    _close(prob.subset(chunks, part).linearize(j1, j2), mom.subset(part).linearize(j1, j2))


def test_refinement_reaches_the_same_axes(problem):
    _, prob, mom, (j1, j2) = problem
    a, b = prob.refine(j1, j2, 20), mom.refine(j1, j2, 20)
    a.run()
    b.run()
    np.testing.assert_allclose(a.result[0], b.result[0], atol=1e-9)
    np.testing.assert_allclose(a.result[1], b.result[1], atol=1e-9)


def test_cached_parts_give_the_same_problem(problem):
    chunks, _, mom, (j1, j2) = problem
    cache = {}
    axes_moments.problems(chunks[:-3], 50.0, cache)  # an earlier check: fewer chunks
    assert len(cache) == len(chunks) - 3
    prob, again = axes_moments.problems(chunks, 50.0, cache)
    assert len(cache) == len(chunks)
    # each part its own arrays: a view would keep a whole earlier batch alive in the cache
    assert all(x.base is None for p in cache.values() for x in (p.R1, p.R2, p.moments))
    a, b = mom.linearize(j1, j2), again.linearize(j1, j2)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert prob.m == sum(len(c.data) for c in chunks)
