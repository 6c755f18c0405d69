"""reglab's own work runs on one BLAS thread and gives the process its setting back (reglab.threads)."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import reglab
from reglab.threads import blas_threads, one_blas_thread


class RecordsBlasThreads:
    """A pendulum controller that notes the BLAS thread counts each time it is stepped."""

    def __init__(self) -> None:
        self.seen: set[tuple[int, ...]] = set()

    def step(self, t, y, r):
        self.seen.add(tuple(blas_threads()))
        return np.zeros(1)


@pytest.fixture
def two_blas_threads():
    # A known starting point other than one thread, so that "restored" can fail on any machine.
    with threadpool_limits(limits=2, user_api="blas"):
        assert set(blas_threads()) == {2}
        yield


def test_a_run_and_its_controller_see_one_blas_thread_and_the_setting_comes_back(two_blas_threads):
    controller = RecordsBlasThreads()
    reglab.run("pendulum", controller=controller, duration=0.2)
    assert controller.seen == {(1,) * len(blas_threads())}
    assert set(blas_threads()) == {2}


def test_the_limit_comes_back_after_an_error(two_blas_threads):
    with pytest.raises(reglab.ReglabError):
        reglab.run("pendulum", duration=-1.0)
    assert set(blas_threads()) == {2}


def test_nested_and_concurrent_blocks_restore_once_the_last_one_leaves(two_blas_threads):
    # A sweep's shape: one block in the calling thread, blocks in worker threads inside it.
    seen: list[set[int]] = []

    def worker() -> None:
        with one_blas_thread():
            seen.append(set(blas_threads()))

    with one_blas_thread():
        with one_blas_thread():
            assert set(blas_threads()) == {1}
        assert set(blas_threads()) == {1}  # the inner block left; the outer one still holds
        workers = [threading.Thread(target=worker) for _ in range(4)]
        for w in workers:
            w.start()
        for w in workers:
            w.join(10)
        assert set(blas_threads()) == {1}
    assert seen == [{1}] * 4
    assert set(blas_threads()) == {2}
