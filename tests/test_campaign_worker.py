"""A campaign worker's process: its long-lived heap frozen once, after its first run."""

from __future__ import annotations

import gc

import pytest

import carrier_landing.campaign.runner as runner


@pytest.fixture
def fake_runs(monkeypatch):
    """``run_one`` replaced by a row of its arguments that records the frozen count when
    it is called (no landing flown), each collection recorded with its arguments and the
    frozen count at the time, and the test process's heap unfrozen again afterwards."""
    flown, collections = [], []

    def fake_run_one(*args):
        flown.append(gc.get_freeze_count())
        return {"run": args[3]}

    def counted_collect(*args, **kwargs):
        collections.append((args, kwargs, gc.get_freeze_count()))
        return real_collect(*args, **kwargs)

    real_collect = gc.collect
    monkeypatch.setattr(runner, "run_one", fake_run_one)
    monkeypatch.setattr(runner.gc, "collect", counted_collect)
    monkeypatch.setattr(runner, "_frozen_pids", set())
    gc.unfreeze()
    yield flown, collections
    gc.unfreeze()
    gc.enable()


def test_a_worker_freezes_its_heap_once_after_its_first_run(fake_runs, monkeypatch):
    flown, collections = fake_runs
    assert gc.get_freeze_count() == 0
    tasks = [("paper", "capf-improved", "moderate", r) for r in range(3)]
    rows = runner.run_chunk({"paper": {}}, tasks, 7)
    assert [row["run"] for row in rows] == [0, 1, 2]
    frozen = gc.get_freeze_count()
    assert frozen > 1000  # the modules, the kernels, pytest's own objects
    # The first run meets an unfrozen heap (its kernels are then loaded and frozen too),
    # the later ones a frozen one; one full collection, before the freeze (no garbage is
    # frozen); the collector stays on.
    assert flown[0] == 0 and min(flown[1:]) > 1000 and len(flown) == 3
    assert collections == [((), {}, 0)]
    assert gc.isenabled()
    runner.run_chunk({"paper": {}}, tasks[:1], 7)  # a later chunk of the same process
    assert len(collections) == 1 and gc.get_freeze_count() > 1000
    # Another process (a forked child has another pid) collects and freezes its own.
    monkeypatch.setattr(runner.os, "getpid", lambda: -1)
    runner.run_chunk({"paper": {}}, tasks[:1], 7)
    assert len(collections) == 2


def test_the_serial_executor_leaves_the_users_process_unfrozen(fake_runs):
    flown, collections = fake_runs
    rows = []
    tasks = [("paper", "capf-improved", "moderate", r) for r in range(2)]
    runner.execute({"paper": {}}, tasks, 7, rows.append, workers=0)
    assert len(rows) == 2 and flown == [0, 0]
    assert gc.get_freeze_count() == 0 and not collections and gc.isenabled()
