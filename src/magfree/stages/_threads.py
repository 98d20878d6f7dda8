"""One BLAS thread for the small linear algebra of the online axis estimate.

OpenBLAS splits matrix products of a few thousand rows over all cores and its threads then spin
for a while; for the axis estimate's products (a few ms each) that doubles the CPU time on a
2-core machine without shortening the wall time (measured: 5 min of causal tracking with online
axes, 3.2 s wall either way, 6.2 s CPU with two threads, 3.2 s with one). threadpoolctl sets the
thread count of the BLAS libraries numpy loaded, for the duration of a ``with`` block only;
the limit holds for the whole process meanwhile, so numpy work in other threads runs on one
BLAS thread during those few milliseconds too.
"""

from __future__ import annotations

from contextlib import AbstractContextManager

from threadpoolctl import ThreadpoolController

_controller: ThreadpoolController | None = None


def one_blas_thread() -> AbstractContextManager[object]:
    """Context in which the BLAS libraries run single-threaded (restored on exit)."""
    global _controller
    if _controller is None:  # inspecting the loaded libraries takes ~2 ms: once
        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")
