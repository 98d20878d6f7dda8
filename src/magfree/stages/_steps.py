"""A long computation done in bounded steps: :class:`Stepwise`.

The online axis estimate runs for tens of milliseconds. Done in steps of one pass over its
samples each, it can be advanced one step per incoming sample, so that no single
``HingeTracker.update`` stalls; the batch path runs it to the end and counts its steps, so that
both paths take the result over at the same sample.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import Any, Generic, TypeVar

T = TypeVar("T")
U = TypeVar("U")

Phase = Callable[[], bool]  # one piece of work; True: pause after it, False: the computation ended


def _ended() -> bool:
    """The phase of a computation that has ended."""
    return False


class Stepwise(Generic[T]):
    """A computation in bounded steps: :meth:`step` does the next one, :attr:`result` holds
    the outcome once :attr:`done`.

    A subclass writes the computation as *phases*, methods without arguments that do one
    bounded piece of work and end with one of

    - ``return self.pause(phase)``: the step ends here, the next one starts with ``phase``;
    - ``return phase()``: go on with ``phase`` in the same step;
    - ``return self.call(sub, then)``: run the computation ``sub`` (a :class:`Stepwise`) as part
      of this one, its steps being this one's; in the step in which ``sub`` ends,
      ``then(sub.result)`` goes on;
    - ``return self.finish(result)``: the computation ends with ``result``.

    The first phase is :meth:`start`.

    Parameters
    ----------
    context : callable, optional
        Each :meth:`step` runs inside a fresh ``context()`` (left between steps); :meth:`run`
        does all its steps inside one.
    """

    def __init__(self, context: Callable[[], AbstractContextManager[object]] = nullcontext) -> None:
        self._context = context
        self._next: Phase = self.start
        self.done = False
        self._result: T | None = None

    def start(self) -> bool:
        """The first phase."""
        raise NotImplementedError

    def pause(self, phase: Phase) -> bool:
        """End this step; the next starts with ``phase``."""
        self._next = phase
        return True

    def finish(self, result: T) -> bool:
        """End the computation with ``result``."""
        self._result = result
        self.done = True
        # the phases are bound methods and closures of self: dropping the last one breaks the
        # reference cycle, so that the computation's arrays are freed when it is no longer
        # referenced (not only at the next full garbage collection: online, checks of given
        # axes held tens of MB that way)
        self._next = _ended
        return False

    def call(self, sub: Stepwise[U], then: Callable[[U], bool]) -> bool:
        """Run ``sub`` to its end as part of this computation, then ``then(sub.result)``."""

        # kept on self, not in a closure that refers to itself (a reference cycle that kept
        # each computation's arrays until a full garbage collection)
        self._sub: Stepwise[Any] | None = sub
        self._then: Callable[[Any], bool] | None = then
        return self._resume()

    def _resume(self) -> bool:
        """The phase of :meth:`call`: the next step of the computation called."""
        sub, then = self._sub, self._then
        assert sub is not None and then is not None
        if sub._next():
            return self.pause(self._resume)
        self._sub = self._then = None
        return then(sub.result)

    @property
    def result(self) -> T:
        """The outcome; only once :attr:`done`."""
        if not self.done:
            raise RuntimeError("Stepwise.result: the computation has not ended")
        return self._result  # type: ignore[return-value]

    def step(self) -> bool:
        """Do the next step; True when the computation has ended (with it or before)."""
        if self.done:
            return True
        with self._context():
            self._next()
        return self.done

    def run(self) -> int:
        """Do the remaining steps, all inside one ``context()`` (entering it costs more than
        a small step); the number of :meth:`step` calls they would have taken."""
        calls = 1
        with self._context():
            while not self.done:
                self._next()
                if not self.done:
                    calls += 1
        return calls
