"""Per-sample stages in cache-sized blocks.

A numpy expression over a long recording allocates one temporary per operation. Above a few
hundred kilobytes each temporary is fresh memory (page faults) and the operands no longer fit
in the cache, so a stage over 60 000 samples costs two to three times what it costs in blocks
of a few thousand (measured for eq. (1): 3.9 ms in one piece, 1.4 ms in blocks of 4096).
Stages that are independent from sample to sample therefore run block by block into
preallocated outputs.
"""

from __future__ import annotations

from collections.abc import Iterator

SIZE = 4096  # samples per block (fastest measured: 4096 to 8192)


def slices(n: int, size: int = SIZE) -> Iterator[slice]:
    """Consecutive slices of at most ``size`` samples covering ``range(n)``."""
    for a in range(0, n, size):
        yield slice(a, min(n, a + size))
