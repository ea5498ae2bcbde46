"""The GIL is released while C++ runs: two threads process two recordings
at once in clearly less than twice the time of one (on two cores), and
Python code keeps running beside a call."""

import hashlib
import os
import threading
import time

import pytest

import bcg

two_cores = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")


def best_of(runs, work):
    """The shortest of `runs` timings: other work on the machine only ever adds time."""
    best = float("inf")
    for _ in range(runs):
        start = time.perf_counter()
        work()
        best = min(best, time.perf_counter() - start)
    return best


def at_once(calls):
    threads = [threading.Thread(target=call) for call in calls]
    for t in threads:
        t.start()
    for t in threads:
        t.join()


def assert_runs_at_once(call, other):
    """call() and other() together take less than 1.6 x call() alone.

    Other work on the machine can take a core away, so it is measured in
    rounds, the first below 1.6 passing. Each round also times a reference
    that releases the GIL for certain (hashlib's SHA-256 of 16 MiB): a round
    where that ran on two cores (below 1.3 x one) and the calls did not
    counts against them, and three such rounds fail the test. Rounds where
    even the reference found no two cores say nothing: after ten, skipped.
    """
    data = os.urandom(1 << 24)
    digest = lambda: hashlib.sha256(data).digest()  # noqa: E731
    call(), other(), digest()  # warm-up: the transforms' plans, the helper threads
    measured, against = [], 0
    for _ in range(10):
        reference = best_of(3, lambda: at_once([digest, digest])) / best_of(3, digest)
        ratio = best_of(3, lambda: at_once([call, other])) / best_of(3, call)
        measured.append((round(ratio, 2), round(reference, 2)))
        if ratio < 1.6:
            return
        against += reference < 1.3
        if against == 3:
            pytest.fail(f"two calls at once took 1.6 x one or more where SHA-256 ran on two cores: {measured}")
    pytest.skip(f"no two free cores to measure on (together / alone, bcg and SHA-256: {measured})")


@pytest.mark.timing
@two_cores
def test_two_threads_process_two_recordings_at_once(sample):
    # One call alone already runs parts beside itself on the second core
    # (about 38 ms of CPU in 21 ms on two cores), so two such calls at once
    # cannot be faster than the cores allow, GIL or not; with every step on
    # its calling thread (parallel=False, the way to process a cohort on a
    # pool of threads), two at once take the time of one when the GIL is
    # released, and twice that when it is not.
    first, second = bcg.read(sample), bcg.read(sample)
    assert_runs_at_once(lambda: bcg.process(first, parallel=False), lambda: bcg.process(second, parallel=False))


@pytest.mark.timing
@two_cores
def test_two_threads_simulate_at_once():
    assert_runs_at_once(lambda: bcg.simulate(cycles=40), lambda: bcg.simulate(cycles=40, qL=4.0))


@pytest.mark.timing
def test_python_runs_beside_a_call(sample):
    """While one thread is inside bcg.process, another keeps running Python:
    a GIL held for the call would stop it for the whole call."""
    recording = bcg.read(sample)
    bcg.process(recording)
    longest_pause = 0.0
    for _ in range(3):
        done = threading.Event()
        worker = threading.Thread(target=lambda: (bcg.process(recording), bcg.process(recording), done.set()))
        last = time.perf_counter()
        pause = 0.0
        worker.start()
        while not done.is_set():
            now = time.perf_counter()
            pause, last = max(pause, now - last), now
        worker.join()
        call = best_of(1, lambda: bcg.process(recording))
        longest_pause = pause
        if pause < 0.5 * call:
            break
    assert longest_pause < 0.5 * call, (longest_pause, call)
