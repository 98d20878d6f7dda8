"""One BLAS thread for the small linear algebra of the online axis estimate.

OpenBLAS splits matrix products of a few thousand rows over all cores and its threads then spin
for a while; for the axis estimate's small products that costs CPU time on every core
without shortening the wall time (``benchmarks/tuning.py`` measures both). threadpoolctl sets the
thread count of the BLAS libraries numpy loaded, for the duration of a ``with`` block only;
the limit holds for the whole process meanwhile, so numpy work in other threads runs on one
BLAS thread during those few milliseconds too.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

_controller: ThreadpoolController | None = None

P = ParamSpec("P")
R = TypeVar("R")


def one_blas_thread() -> AbstractContextManager[object]:
    """Context in which the BLAS libraries run single-threaded (restored on exit)."""
    global _controller
    if _controller is None:  # inspecting the loaded libraries is slow: once
        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")


def on_one_blas_thread(f: Callable[P, R]) -> Callable[P, R]:
    """``f`` run inside :func:`one_blas_thread` (a decorator)."""

    @functools.wraps(f)
    def wrapped(*args: P.args, **kwargs: P.kwargs) -> R:
        with one_blas_thread():
            return f(*args, **kwargs)

    return wrapped
