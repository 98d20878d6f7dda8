import numpy as np

import magfree
from magfree import quat
from magfree.stages import constraint, heading, heading_filter
from magfree.stages.hinge import Hinge

from ..hinge_data import perfect_hinge


def _params(rate=100.0, **kw):
    return magfree.Settings(**kw).heading_params(rate)


def _kalman_loop(y, info, q, x0, p0):
    x, P, xs, Ps = x0, p0, [], []
    for yk, ik in zip(y, info, strict=True):
        Pp = P + q
        S = Pp + (1 / ik if ik > 0 else np.inf)
        K = Pp / S
        x = x + K * (yk - x)
        P = (1 - K) * Pp
        xs.append(x)
        Ps.append(P)
    return np.array(xs), np.array(Ps)


def _rts_loop(x, P, q):
    xs, Ps = x.copy(), P.copy()
    for k in range(len(x) - 2, -1, -1):
        C = P[k] / (P[k] + q)
        xs[k] = x[k] + C * (xs[k + 1] - x[k])
        Ps[k] = P[k] + C**2 * (Ps[k + 1] - (P[k] + q))
    return xs, Ps


def test_kalman_filter_and_smoother_match_the_textbook_loops(rng):
    p = _params()
    m = 3000
    y = np.cumsum(rng.normal(scale=0.01, size=m)) + rng.normal(scale=0.05, size=m)
    info = rng.uniform(0, 500, m)
    info[1000:1500] = 0.0
    x, P = heading_filter.kalman_filter(y, info, p, 0.3, heading.INITIAL_VARIANCE)
    xr, Pr = _kalman_loop(y, info, p.q, 0.3, heading.INITIAL_VARIANCE)
    assert np.allclose(x, xr, atol=1e-10) and np.allclose(P, Pr, rtol=1e-9)
    xs, Ps = heading_filter.rts_smoother(x, P, p)
    xsr, Psr = _rts_loop(x, P, p.q)
    assert np.allclose(xs, xsr, atol=1e-10) and np.allclose(Ps, Psr, rtol=1e-8)
    # no information: held causally, interpolated by the smoother, variance grows
    assert np.allclose(x[1000:1500], x[999])
    assert P[1499] > P[999] + 400 * p.q


def test_window_solution_is_the_global_minimum_of_eq3(rng):
    j1 = constraint.unit_axis([0.2, 0.3, 0.9])
    j2 = constraint.unit_axis([1.0, -0.2, 0.1])
    p = _params(gauss_newton_steps=3)
    for delta in (-3.0, -1.0, 0.5, 2.9):
        q1, q2, _, _ = perfect_hinge(rng, 20 * p.block, j1, j2, delta)
        est = heading.estimate_heading(q1, q2, Hinge(j1, j2), p)
        assert np.allclose(np.angle(np.exp(1j * (est.window_delta - delta))), 0, atol=1e-8)
        assert np.allclose(np.angle(np.exp(1j * (est.delta - delta))), 0, atol=1e-8)
        # and it is a minimum of the Euler cost: nudging δ raises it
        frames = constraint.HingeFrames.from_axes(j1, j2)
        A, B = constraint.hinge_quat_parts(q1, q2, frames)
        cost = [
            np.sum(np.square(constraint.residuals(A, B, delta + d)[:2])) for d in (-0.01, 0, 0.01)
        ]
        assert cost[1] < cost[0] and cost[1] < cost[2]


def test_vertical_axis_carries_no_information_and_delta_is_held(rng):
    j = np.array([0.0, 0.0, 1.0])
    p = _params()
    n = 40 * p.block
    q1, q2, _, _ = perfect_hinge(rng, n, j, j, 1.0)
    # keep sensor frames' z axis vertical in the middle half: the hinge axis is vertical there
    yaw1 = quat.rot_z(rng.uniform(-3, 3, n))
    yaw2 = quat.rot_z(rng.uniform(-3, 3, n))
    mid = slice(n // 4, 3 * n // 4)
    q1[mid] = yaw1[mid]
    q2[mid] = yaw2[mid]
    est = heading.estimate_heading(q1, q2, Hinge(j, j), p)
    assert np.allclose(est.observability[mid], 0, atol=1e-12)
    assert np.all(est.rating[mid][p.block * 5 : -p.block * 5] < est.rating[: n // 8].mean())
    assert np.allclose(np.angle(np.exp(1j * (est.delta - 1.0))), 0, atol=1e-6)  # no jump


def test_rest_counts_a_fraction_of_its_information(rng):
    j = constraint.unit_axis([1.0, 0.2, 0.1])
    p = _params()
    n = 200 * p.block
    q1, q2, _, _ = perfect_hinge(rng, n, j, j, 0.2)
    rest = np.zeros(n, bool)
    rest[n // 2 :] = True
    est = heading.estimate_heading(q1, q2, Hinge(j, j), p, rest)
    moving = heading.estimate_heading(q1, q2, Hinge(j, j), p)
    assert est.rating[-10 * p.block] < moving.rating[-10 * p.block]
    assert np.allclose(np.angle(np.exp(1j * (est.delta - 0.2))), 0, atol=1e-8)


def test_causal_update_batch_in_pieces_equals_whole(rng):
    j = constraint.unit_axis([0.4, 0.4, 0.8])
    p = _params(rate=90.9, gauss_newton_steps=1)
    q1, q2, _, _ = perfect_hinge(rng, 777, j, j, -2.5)
    whole = heading.CausalHeading(p, Hinge(j, j)).update_batch(q1, q2)
    parts = heading.CausalHeading(p, Hinge(j, j))
    cuts = ((0, 1), (1, 7), (7, 300), (300, 777))
    pieces = [parts.update_batch(q1[a:b], q2[a:b]) for a, b in cuts]
    x_parts = np.concatenate([x for x, _ in pieces])
    assert np.allclose(x_parts, whole[0], atol=1e-12, equal_nan=True)
    assert np.allclose(np.concatenate([v for _, v in pieces]), whole[1], rtol=1e-12)
    # before the first window ends: no estimate (NaN), prior variance
    assert np.isnan(whole[0][0]) and whole[1][0] == heading.INITIAL_VARIANCE
    assert np.isnan(whole[0][: p.block - 1]).all()  # the first window ends at sample block - 1
    assert np.isfinite(whole[0][p.block - 1 :]).all()
    # the steps behind update_batch: values held for counts that add up to the chunk
    steps = heading.CausalHeading(p, Hinge(j, j))
    x, P, counts = steps.update_batch_steps(q1, q2)
    assert counts.sum() == len(q1) and len(x) == len(P) == len(counts)
    assert np.allclose(np.repeat(x, counts), whole[0], atol=1e-12, equal_nan=True)
