"""Long computations as generators that yield between bounded pieces of work.

The online axis estimate runs for tens of milliseconds. Written as a generator that yields
after each pass over its samples, it can be advanced one step per incoming sample, so that no
single ``HingeTracker.update`` stalls; the batch path runs the same generator to the end and
counts its steps, so that both paths take the result over at the same sample.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from contextlib import AbstractContextManager
from typing import TypeVar

T = TypeVar("T")

Steps = Generator[None, None, T]  # yields None between steps, returns the result


def drain(steps: Steps[T]) -> tuple[T, int]:
    """Run ``steps`` to the end: its result and the number of ``next`` calls it took."""
    calls = 0
    while True:
        calls += 1
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value, calls


def each_within(steps: Steps[T], context: Callable[[], AbstractContextManager[object]]) -> Steps[T]:
    """``steps`` with each step run inside a fresh ``context()`` (left between steps)."""
    while True:
        with context():
            try:
                next(steps)
            except StopIteration as stop:
                return stop.value
        yield
