"""Every twin of the heading filter held to the others (the model: VQF's one comparison test).

Pairs of ``heading_filter`` (one window in floats / all windows as arrays), then the whole flow
of ``CausalHeading`` per sample (``update``), in chunks (``update_batch_steps``: its per-window
loop for short chunks, its scans for long ones) and the offline forward pass (``window_sums`` →
``reference`` → ``solve_windows`` → ``kalman_filter``, as ``estimate_heading`` runs it before
smoothing), with and without Gauss-Newton steps and rest phases.
"""

import itertools

import numpy as np
import pytest

import magfree
from magfree import quat
from magfree.stages import constraint, heading, heading_filter
from magfree.stages.hinge import Hinge

from ..hinge_data import perfect_hinge


def _params(rate, **kw):
    return magfree.Settings(**kw).heading_params(rate)


def test_scalar_and_vectorised_steps_agree(rng):
    p = _params(100.0, gauss_newton_steps=2)
    m = 300
    Z = rng.normal(size=m) + 1j * rng.normal(size=m)
    Z[40:60] *= 1e-6  # windows with almost no information
    W = np.abs(Z) * rng.uniform(1.0, 2.0, m)
    for S0, ref0 in ((0j, None), (0.3 - 2j, 7.0)):
        S, ref = heading_filter.reference(Z, p.ref_lambda, S0, ref0)
        s, r, refs = S0, ref0, []
        for Zk in Z.tolist():
            s, r = heading_filter.reference_step(s, r, Zk, p.ref_lambda)
            refs.append(r)
        np.testing.assert_allclose(refs, ref, rtol=0, atol=1e-12)
        assert abs(s - S[-1]) < 1e-12 * abs(S[-1])
    y, info = heading_filter.solve_windows(Z, W, ref, None, None, p)
    ones = [
        heading_filter.solve_window(Zk, Wk, rk, p) for Zk, Wk, rk in zip(Z, W, ref, strict=True)
    ]
    np.testing.assert_allclose(np.array(ones), np.stack((y, info), axis=1), rtol=1e-13, atol=1e-12)
    # with Gauss-Newton steps on the exact residuals: one window against all at once
    j = constraint.unit_axis([0.2, 0.5, 0.8])
    q1, q2, _, _ = perfect_hinge(rng, 5 * p.block, j, j, 0.4)
    q2 = quat.normalize(q2 + 0.02 * rng.normal(size=q2.shape))
    A, B = Hinge(j, j).quat_parts(q1, q2)
    Zw, Ww = heading.window_sums(Hinge(j, j).measurements(q1, q2), p)
    yw, iw = heading_filter.solve_windows(Zw, Ww, np.angle(Zw), A, B, p)
    for k in range(5):
        sl = slice(k * p.block, (k + 1) * p.block)
        yk, ik = heading_filter.solve_window(Zw[k], Ww[k], np.angle(Zw[k]), p, (A[sl], B[sl]))
        assert abs(yk - yw[k]) < 1e-12 and abs(ik - iw[k]) < 1e-9 * iw[k]
    # the Kalman step against the scans
    x, P = heading_filter.kalman_filter(y, info, p, 0.1, heading_filter.INITIAL_VARIANCE)
    xk, Pk, xs, Ps = 0.1, heading_filter.INITIAL_VARIANCE, [], []
    for yk, ik in zip(y.tolist(), info.tolist(), strict=True):
        xk, Pk = heading_filter.kalman_step(xk, Pk, yk, ik, p.q)
        xs.append(xk)
        Ps.append(Pk)
    np.testing.assert_allclose(xs, x, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Ps, P, rtol=1e-10)
    # the rating of a float and of an array
    assert heading_filter.rating_from_variance(float(P[7]), p) == pytest.approx(
        heading_filter.rating_from_variance(P, p)[7], rel=1e-15
    )


@pytest.mark.parametrize("gn", [0, 1])
def test_per_sample_chunks_and_offline_forward_pass_agree(rng, gn):
    j1 = constraint.unit_axis([0.3, -0.4, 0.85])
    j2 = constraint.unit_axis([0.9, 0.1, -0.4])
    rate = 100.0
    p = _params(rate, gauss_newton_steps=gn)
    n = 90 * p.block + 3  # > _LOOP_WINDOWS windows in one chunk: the scans run too
    q1, q2, _, _ = perfect_hinge(rng, n, j1, j2, 2.9)  # near ±π: unwrapping matters
    q2 = quat.normalize(q2 + 0.05 * rng.normal(size=q2.shape))
    q2[300:340] = np.nan  # a dropout: z = 0 there
    rest = np.zeros(n, bool)
    rest[500:700] = True
    hinge = Hinge(j1, j2)
    # per sample
    one = heading.CausalHeading(p, Hinge(j1, j2))
    x1, P1 = np.empty(n), np.empty(n)
    for k in range(n):
        zr, zi = hinge.measurement_1(tuple(q1[k].tolist()), tuple(q2[k].tolist()))
        one.update(zr, zi, q1[k], q2[k], bool(rest[k]))
        x1[k] = one.x if one.ref is not None else np.nan
        P1[k] = one.P
    # in chunks: 1, 7, many windows at once (scans), a few windows (loop), the rest
    edges = [0, 1, 8, 8 + 80 * p.block, 8 + 83 * p.block + 5, n]
    ch = heading.CausalHeading(p, Hinge(j1, j2))
    out = [ch.update_batch(q1[a:b], q2[a:b], rest[a:b]) for a, b in itertools.pairwise(edges)]
    x2 = np.concatenate([x for x, _ in out])
    P2 = np.concatenate([v for _, v in out])
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(P2, P1, rtol=1e-9)
    assert abs(ch.x - one.x) < 1e-9 and abs(ch.P - one.P) < 1e-9 * one.P
    # the offline forward pass: the state after window i holds from its last sample on
    z = heading.sample_measurements(q1, q2, hinge)
    Z, W = heading.window_sums(z, p, rest)
    ref = heading_filter.reference(Z, p.ref_lambda)[1]
    A = B = None
    if gn:
        A, B = hinge.quat_parts(q1[: len(Z) * p.block], q2[: len(Z) * p.block])
    y, info = heading_filter.solve_windows(Z, W, ref, A, B, p)
    x, P = heading_filter.kalman_filter(y, info, p, float(ref[0]), heading_filter.INITIAL_VARIANCE)
    ends = (np.arange(len(Z)) + 1) * p.block - 1
    np.testing.assert_allclose(x1[ends], x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(P1[ends], P, rtol=1e-9)
    assert np.isnan(x1[: p.block - 1]).all()
