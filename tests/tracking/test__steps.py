from magfree.tracking._steps import drain, each_within


def _three_steps():
    yield
    yield
    return "done"


def _no_yield():
    return 7
    yield  # a generator that ends at once


def test_drain_returns_the_result_and_the_calls_it_took():
    assert drain(_three_steps()) == ("done", 3)
    assert drain(_no_yield()) == (7, 1)


def test_each_within_enters_the_context_once_per_step():
    from contextlib import contextmanager

    entered = []

    @contextmanager
    def context():
        entered.append(True)
        yield

    assert drain(each_within(_three_steps(), context)) == ("done", 3)
    assert len(entered) == 3
