"""map_blocks: the same blocks, in the same order, for any number of workers."""

import threading

import numpy as np
import pytest

from robocal.planning.parallel import aside, map_blocks


def _block_record(x):
    """fn(a, b) whose result says which block it came from: a different split would show."""

    def fn(a, b):
        sub = x[a:b]
        return np.full(b - a, a), np.array([sub.sum()]), np.cumsum(sub)

    return fn


@pytest.mark.parametrize("n, block", [(1, 4), (7, 4), (8, 4), (37, 4), (1000, 64)])
def test_same_blocks_for_any_workers(n, block):
    x = np.random.default_rng(0).normal(size=n)
    one = map_blocks(_block_record(x), n, block, 1)
    assert np.array_equal(one[0], np.repeat(np.arange(0, n, block), block)[:n])
    for workers in (2, 3, 5, 64):
        other = map_blocks(_block_record(x), n, block, workers)
        for a, b in zip(one, other):
            assert a.tobytes() == b.tobytes()


def test_caller_and_helper_share_the_blocks():
    names = {}
    helped = threading.Event()

    def fn(a, b):
        names[a] = threading.current_thread().name
        if names[a] != threading.main_thread().name:
            helped.set()
        elif a == 0:  # the caller's first block waits until a helper has done one
            assert helped.wait(30)
        return np.arange(a, b)

    out = map_blocks(fn, 40, 10, 2)
    assert np.array_equal(out, np.arange(40))
    assert names[0] == threading.main_thread().name
    assert any("robocal-block" in name for name in names.values())


def test_an_error_in_a_block_reaches_the_caller():
    def fn(a, b):
        if a == 30:
            raise ValueError("block 30")
        return np.arange(a, b)

    for workers in (1, 2):
        with pytest.raises(ValueError, match="block 30"):
            map_blocks(fn, 40, 10, workers)


def test_nested_maps_stay_on_their_thread():
    def inner(a, b):
        return np.array([threading.current_thread().name])

    def outer(a, b):
        names = map_blocks(inner, 6, 2, 2)
        here = threading.current_thread().name
        return np.array(["robocal-block" not in here or set(names) == {here}])

    assert map_blocks(outer, 8, 2, 2).all()  # a helper's own map runs on that helper


def test_aside_gives_the_value_here_or_on_a_helper():
    x = np.random.default_rng(1).normal(size=(50, 50))
    expected = np.linalg.qr(x)[0]
    for workers in (1, 2, 3):
        jobs = [aside(workers, lambda a: np.linalg.qr(a)[0], x) for _ in range(5)]
        for job in jobs:  # some ran on a helper, the rest (not started yet) here
            assert job.result().tobytes() == expected.tobytes()
    assert aside(1, threading.current_thread).result() is threading.current_thread()
