from magfree.stages import _blocks


def test_slices_cover_the_range_in_order_without_overlap():
    for n in (0, 1, 4095, 4096, 4097, 10_000):
        covered = [i for sl in _blocks.slices(n) for i in range(n)[sl]]
        assert covered == list(range(n))
        assert all(sl.stop - sl.start <= _blocks.SIZE for sl in _blocks.slices(n))
    assert [(s.start, s.stop) for s in _blocks.slices(5, size=2)] == [(0, 2), (2, 4), (4, 5)]
