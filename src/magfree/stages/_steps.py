"""A long computation done in bounded steps: :class:`Stepwise`.

The online axis estimate runs for tens of milliseconds. Done in steps of one pass over its
samples each, it can be advanced one step per incoming sample, so that no single
``HingeTracker.update`` stalls; the batch path runs it to the end and counts its steps, so that
both paths take the result over at the same sample.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, nullcontext
from typing import Generic, TypeVar

T = TypeVar("T")


class Stepwise(Generic[T]):
    """A computation in bounded steps: :meth:`step` does the next one, :attr:`result` holds
    the outcome once :attr:`done`.

    Parameters
    ----------
    pieces : iterator
        The computation: each ``next`` does one step's work; the last step stores the outcome
        with :meth:`finish` (and ends the iterator).
    context : callable, optional
        Each step runs inside a fresh ``context()`` (left between steps).
    """

    def __init__(
        self,
        pieces: Callable[[Stepwise[T]], Iterator[None]],
        context: Callable[[], AbstractContextManager[object]] = nullcontext,
    ) -> None:
        self._pieces = pieces(self)
        self._context = context
        self.done = False
        self._result: T | None = None

    def finish(self, result: T) -> None:
        """Store the outcome (the computation's last act)."""
        self._result = result
        self.done = True

    @property
    def result(self) -> T:
        """The outcome; only once :attr:`done`."""
        if not self.done:
            raise RuntimeError("Stepwise.result: the computation has not ended")
        return self._result  # type: ignore[return-value]

    def step(self) -> bool:
        """Do the next step; True when the computation has ended with it."""
        with self._context():
            next(self._pieces, None)
        return self.done

    def run(self) -> int:
        """Do the remaining steps; the number of :meth:`step` calls they took."""
        calls = 1
        while not self.step():
            calls += 1
        return calls
