"""Per-sample stages in cache-sized blocks.

A numpy expression over a long recording allocates one temporary per operation. Above a few
hundred kilobytes each temporary is fresh memory (page faults) and the operands no longer fit
in the cache, so a stage over a long recording can cost more than in blocks of a few thousand,
and its peak memory grows with the recording (``benchmarks/tuning.py`` measures the time for
eq. (1) on this machine).
Stages that are independent from sample to sample therefore run block by block into
preallocated outputs.
"""

from __future__ import annotations

from collections.abc import Iterator

SIZE = 4096  # samples per block: its temporaries stay in the cache (benchmarks/tuning.py)


def slices(n: int, size: int = SIZE) -> Iterator[slice]:
    """Consecutive slices of at most ``size`` samples covering ``range(n)``."""
    for a in range(0, n, size):
        yield slice(a, min(n, a + size))
