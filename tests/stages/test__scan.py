import numpy as np

from magfree.stages import _scan


def _affine_loop(a, b, x0):
    out, x = [], x0
    for ak, bk in zip(a, b, strict=True):
        x = ak * x + bk
        out.append(x)
    return np.array(out)


def _mobius_loop(m, p0):
    out, p = [], p0
    for m11, m12, m21, m22 in zip(*m, strict=True):
        p = (m11 * p + m12) / (m21 * p + m22)
        out.append(p)
    return np.array(out)


def test_affine_scan_matches_loop(rng):
    for n in (1, 2, 3, 17, 1000):
        a = rng.uniform(0.0, 1.0, n)
        b = rng.normal(size=n)
        assert np.allclose(
            _scan.affine_scan(a, b, 0.7), _affine_loop(a, b, 0.7), rtol=1e-10, atol=1e-12
        )


def test_mobius_scan_matches_kalman_covariance_loop(rng):
    n, q = 5000, 1e-4
    info = rng.uniform(0, 50, n)
    info[1000:3000] = 0.0  # a long phase without information: the variance grows linearly
    info[4000:4300] = 1e9  # very sure windows: the products must neither overflow nor underflow
    m = (np.ones(n), q * np.ones(n), info, 1 + info * q)
    got = _scan.mobius_scan(*m, 10.0)
    ref = _mobius_loop(m, 10.0)
    assert np.allclose(got, ref, rtol=1e-9)
    assert np.isclose(got[2999] - got[999], 2000 * q, rtol=1e-6)
