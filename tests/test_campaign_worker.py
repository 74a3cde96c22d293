"""A campaign worker's process: its long-lived heap frozen once, after its first run."""

from __future__ import annotations

import gc

import pytest

import carrier_landing.campaign.runner as runner


@pytest.fixture
def fake_runs(monkeypatch):
    """``run_one`` replaced by a row of its arguments (no landing flown), the collector's
    full collections counted, and the test process's heap unfrozen again afterwards."""
    flown, collections = [], []
    monkeypatch.setattr(runner, "run_one", lambda *args: flown.append(args) or {"run": args[3]})
    real_collect = gc.collect
    monkeypatch.setattr(runner.gc, "collect", lambda *a: collections.append(a) or real_collect())
    monkeypatch.setattr(runner, "_frozen_pids", set())
    gc.unfreeze()
    yield flown, collections
    gc.unfreeze()


def test_a_worker_freezes_its_heap_once_after_its_first_run(fake_runs):
    flown, collections = fake_runs
    assert gc.get_freeze_count() == 0
    tasks = [("paper", "capf-improved", "moderate", r) for r in range(3)]
    rows = runner.run_chunk({"paper": {}}, tasks, 7)
    assert [row["run"] for row in rows] == [0, 1, 2] and len(flown) == 3
    frozen = gc.get_freeze_count()
    assert frozen > 1000  # the modules, the kernels, pytest's own objects
    assert len(collections) == 1  # collected once, before freezing: no garbage frozen
    runner.run_chunk({"paper": {}}, tasks[:1], 7)  # a later chunk of the same process
    assert len(collections) == 1
    assert gc.get_freeze_count() == frozen


def test_the_serial_executor_leaves_the_users_process_unfrozen(fake_runs):
    flown, collections = fake_runs
    rows = []
    tasks = [("paper", "capf-improved", "moderate", r) for r in range(2)]
    runner.execute({"paper": {}}, tasks, 7, rows.append, workers=0)
    assert len(rows) == 2 and len(flown) == 2
    assert gc.get_freeze_count() == 0 and not collections
