from contextlib import contextmanager

import pytest

from magfree.stages._steps import Stepwise


def _three_steps(sw):
    yield
    yield
    sw.finish("done")


def _one_step(sw):
    sw.finish(7)
    yield  # pragma: no cover - a computation that ends in its first step


def test_run_sets_the_result_and_returns_the_steps_it_took():
    sw = Stepwise(_three_steps)
    assert sw.run() == 3 and sw.done and sw.result == "done"
    assert Stepwise(_one_step).run() == 1


def test_step_by_step_and_no_result_before_the_end():
    sw = Stepwise(_three_steps)
    assert not sw.step()
    with pytest.raises(RuntimeError, match="has not ended"):
        _ = sw.result
    assert not sw.step()
    assert sw.step() and sw.result == "done"


def test_each_step_runs_in_a_fresh_context():
    entered = []

    @contextmanager
    def context():
        entered.append(True)
        yield

    assert Stepwise(_three_steps, context).run() == 3
    assert len(entered) == 3
