"""Large batches: chunks from a memory budget, worker processes, progress bars."""

import numpy as np
import pandas as pd
import pytest

from paperlib import batches
from paperlib.model import PAPER_MODEL
from paperlib.orientation import cases as case_tables
from paperlib.orientation import runners


def test_chunk_sizes_follow_the_budget_and_never_leave_a_lone_case():
    assert batches.chunk_sizes(10, 100.0, memory_budget=300.0) == [3, 3, 4]
    assert batches.chunk_sizes(10, 100.0, memory_budget=600.0, workers=2) == [3, 3, 4]
    assert batches.chunk_sizes(9, 100.0, memory_budget=400.0) == [4, 5]   # not 4, 4, 1
    assert batches.chunk_sizes(5, 100.0, memory_budget=1e9) == [5]
    assert batches.chunk_sizes(5, 100.0, memory_budget=1.0) == [2, 3]       # at least 2
    assert batches.chunk_sizes(0, 100.0) == []
    assert sum(batches.chunk_sizes(1_000_001, 7_000.0)) == 1_000_001
    with pytest.raises(ValueError, match="positive"):
        batches.chunk_sizes(5, 100.0, memory_budget=0.0)
    with pytest.raises(ValueError, match="whole number"):
        batches.chunk_sizes(2.5, 100.0)


def test_workers_default_to_the_cores_only_for_long_work():
    assert batches.check_workers(None, 0.1) == 1
    assert batches.check_workers(None, 1e4) == batches.available_cores()
    assert batches.check_workers(3, 0.1) == 3
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            batches.check_workers(bad, 1.0)


def test_progress_follows_the_environment_and_the_expected_time(monkeypatch):
    monkeypatch.setenv("PAPERLIB_PROGRESS", "0")
    assert not batches.progress_enabled(1e6)
    assert batches.progress_enabled(0.0, True)                 # the caller's word wins
    monkeypatch.setenv("PAPERLIB_PROGRESS", "1")
    assert batches.progress_enabled(0.0)
    monkeypatch.delenv("PAPERLIB_PROGRESS")
    assert batches.progress_enabled(10 * batches.PROGRESS_AFTER_S)
    assert not batches.progress_enabled(batches.PROGRESS_AFTER_S / 10)
    bar = batches.progress(10, "x", 0.0)
    bar.update(3)
    bar.close()                                                 # the stand-in does nothing
    assert type(bar).__name__ == "_NoBar"


def test_a_lazy_bar_opens_only_when_the_first_steps_promise_long_work(monkeypatch, capsys):
    monkeypatch.setenv("PAPERLIB_PROGRESS", "")
    quick = batches.progress(1000, "quick", None)
    quick.update(1)                                             # microseconds per step
    assert type(quick._bar).__name__ == "_NoBar"
    quick.close()
    monkeypatch.setattr(batches.time, "perf_counter", iter([0.0, 10.0]).__next__)
    slow = batches.progress(100, "slow", None)                  # 10 s for the first step
    slow.update(1)
    assert type(slow._bar).__name__ != "_NoBar" and slow._bar.n == 1
    slow.close()
    monkeypatch.setenv("PAPERLIB_PROGRESS", "0")
    assert type(batches.progress(100, "off", None)).__name__ == "_NoBar"


def _same(a, b):
    """Every column of two metric tables equal, bit for bit (NaN equal to NaN)."""
    assert list(a.columns) == list(b.columns)
    for column in a.columns:
        x, y = a[column].to_numpy(), b[column].to_numpy()
        if x.dtype.kind in "fc":
            assert np.array_equal(x, y, equal_nan=True), column
        else:
            assert (x == y).all(), column


@pytest.fixture(scope="module")
def sweep():
    cases = case_tables.random_cases(943, seed=5)        # 943 = 2 x 471 + 1: a lone column
    cases["disturbance"] = np.where(np.arange(len(cases)) % 4 == 0, 0.002, 0.0)
    return cases


def test_chunked_metrics_are_those_of_one_batch_bit_for_bit(sweep):
    n = runners.sample_count(6.0, PAPER_MODEL.dt)
    per_case = n * runners.BYTES_PER_CASE_SAMPLE + runners.BYTES_PER_CASE
    one = runners.simulate_cases(PAPER_MODEL, sweep, duration=6.0, memory_budget=1e12,
                                 workers=1).metrics
    for size in (2, 7, 100, 471, 942):
        got = runners.simulate_cases(PAPER_MODEL, sweep, duration=6.0,
                                     memory_budget=size * per_case, workers=1).metrics
        _same(one, got)
    recorded = runners.simulate_cases(PAPER_MODEL, sweep, duration=6.0, record=True)
    _same(one, recorded.metrics)
    assert recorded.theta_true.shape == (n, len(sweep))
    # without record only the metrics are kept
    batch = runners.simulate_cases(PAPER_MODEL, sweep.iloc[:5], duration=6.0)
    assert batch.theta_true is None and set(batch.trajectories()) == {"t"}
    with pytest.raises(ValueError, match="record=True"):
        batch.to_pandas()


def test_worker_processes_give_the_metrics_of_one_process(sweep):
    n = runners.sample_count(6.0, PAPER_MODEL.dt)
    per_case = n * runners.BYTES_PER_CASE_SAMPLE + runners.BYTES_PER_CASE
    one = runners.simulate_cases(PAPER_MODEL, sweep, duration=6.0, workers=1).metrics
    two = runners.simulate_cases(PAPER_MODEL, sweep, duration=6.0, workers=2,
                                 memory_budget=200 * per_case).metrics
    _same(one, two)


def test_record_refuses_a_request_larger_than_the_machine(monkeypatch):
    cases = case_tables.make_cases(PAPER_MODEL, kp=[0.01, 0.02], scheme="none")
    monkeypatch.setattr(runners, "available_memory", lambda: 1000.0)
    with pytest.raises(ValueError, match=r"GB.*record fewer cases"):
        runners.simulate_cases(PAPER_MODEL, cases, record=True)
    assert len(runners.simulate_cases(PAPER_MODEL, cases).metrics) == 2   # metrics only: runs


def test_run_chunks_keeps_the_order_of_the_chunks():
    chunks = [(i,) for i in range(7)]
    assert batches.run_chunks(abs, iter(chunks), 7) == list(range(7))
    assert batches.run_chunks(abs, iter(chunks), 7, workers=2) == list(range(7))
    assert pd.Series(batches.run_chunks(abs, iter([]), 0)).empty
