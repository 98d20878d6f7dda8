import gc
import weakref
from contextlib import contextmanager, nullcontext

import pytest

from magfree.stages._steps import Stepwise


class _Count(Stepwise[str]):
    """Three steps: pause, pause, then a sub-computation of two steps whose result ends it."""

    def __init__(self, context=None):
        super().__init__(context or nullcontext)
        self.log = []

    def start(self):
        self.log.append("a")
        return self.pause(self._b)

    def _b(self):
        self.log.append("b")
        return self.pause(self._c)

    def _c(self):
        return self.call(_Two(self.log), lambda r: self.finish(f"done after {r}"))


class _Two(Stepwise[str]):
    def __init__(self, log):
        super().__init__()
        self.log = log

    def start(self):
        self.log.append("sub 1")  # runs in the step that called it
        return self.pause(lambda: self.log.append("sub 2") or self.finish("sub"))


def test_run_sets_the_result_and_returns_the_steps_it_took():
    sw = _Count()
    assert sw.run() == 4 and sw.done and sw.result == "done after sub"
    assert sw.log == ["a", "b", "sub 1", "sub 2"]


def test_step_by_step_and_no_result_before_the_end():
    sw = _Count()
    assert not sw.step()
    with pytest.raises(RuntimeError, match="has not ended"):
        _ = sw.result
    assert not sw.step()
    assert not sw.step() and sw.log[-1] == "sub 1"  # the sub-computation's first step
    assert sw.step() and sw.result == "done after sub"
    assert sw.step() and sw.log == ["a", "b", "sub 1", "sub 2"]  # nothing runs twice


def test_each_step_runs_in_a_fresh_context_and_run_in_one():
    entered = []

    @contextmanager
    def context():
        entered.append(True)
        yield

    sw = _Count(context)
    assert not sw.step() and not sw.step()
    assert len(entered) == 2
    assert sw.run() == 2  # the remaining steps, inside one context
    assert len(entered) == 3


def test_an_ended_computation_is_freed_without_the_garbage_collector():
    # no reference cycle is left (phases are bound methods, call() resumes a sub-computation):
    # online, each check of given axes held its arrays until a full collection
    gc.disable()
    try:
        steps = _Count()
        steps.run()
        sub = weakref.ref(steps)
        del steps
        assert sub() is None
    finally:
        gc.enable()
