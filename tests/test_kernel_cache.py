"""Numba's on-disk cache filled by several processes at once (carrier_landing.kernel_cache).

Each race is forced, not hoped for: threads stand in for processes (an ``flock`` belongs
to an open file, so two threads that open the lock file exclude each other as two processes
would), and a barrier holds one of them inside Numba's save until the other has reached the
same point. Without the lock both pass the barrier together and the race happens every
time; with it the barrier times out, because the other thread waits on the lock.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from numba.core import caching

from carrier_landing import kernel_cache

SRC = Path(kernel_cache.__file__).resolve().parent
WAIT_S = 0.5


def _cache_file(path: Path, stamp=(1.0, 100)) -> caching.IndexDataCacheFile:
    return caching.IndexDataCacheFile(str(path), "module.kernel-10.py311", stamp)


def _run_together(*targets) -> list:
    results = [None] * len(targets)

    def run(i, target):
        results[i] = target()

    threads = [threading.Thread(target=run, args=(i, t)) for i, t in enumerate(targets)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=10 * WAIT_S)
    assert not any(thread.is_alive() for thread in threads), "a cache call deadlocked"
    return results


def _wait(barrier: threading.Barrier) -> None:
    try:
        barrier.wait()
    except threading.BrokenBarrierError:
        pass  # the other thread is held by the lock: the race did not happen


def test_importing_a_kernel_module_installs_the_lock_once():
    """In a fresh process: a kernel module's import alone locks the cache, and installing
    again does not wrap the lock in a second one."""
    script = (
        "from numba.core import caching\n"
        "import carrier_landing.smc\n"
        "from carrier_landing import kernel_cache\n"
        "first = caching.IndexDataCacheFile.save\n"
        "kernel_cache.install()\n"
        "assert caching.IndexDataCacheFile.save is first\n"
        "inner = [c.cell_contents for c in first.__closure__ if callable(c.cell_contents)]\n"
        "print(first.__module__, *sorted({f.__module__ for f in inner}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["carrier_landing.kernel_cache", "numba.core.caching"]


def test_two_processes_saving_two_signatures_each_keep_their_own_code(tmp_path, monkeypatch):
    """Two saves read the index before either writes it: unlocked, both take data file 1,
    and one signature's index entry then names the other's code (or is lost)."""
    barrier = threading.Barrier(2, timeout=WAIT_S)
    save_index = caching.IndexDataCacheFile._save_index

    def held_save_index(self, overloads):
        _wait(barrier)  # both have read the index and picked a data file
        save_index(self, overloads)

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_index", held_save_index)
    first, second = _cache_file(tmp_path), _cache_file(tmp_path)
    _run_together(
        lambda: first.save(("int64",), "code for int64"),
        lambda: second.save(("float64",), "code for float64"),
    )
    monkeypatch.undo()
    loader = _cache_file(tmp_path)
    assert loader.load(("int64",)) == "code for int64"
    assert loader.load(("float64",)) == "code for float64"
    assert len(list(tmp_path.glob("*.nbc"))) == 2


def test_a_load_during_a_save_never_reads_a_stale_data_file(tmp_path, monkeypatch):
    """After a source edit the index is rewritten before the data: unlocked, a load in
    between reads the index's new entry and the earlier version's data file."""
    _cache_file(tmp_path, stamp=(0.0, 90)).save(("int64",), "code of the old source")
    index_written, loaded = threading.Event(), threading.Event()
    save_data = caching.IndexDataCacheFile._save_data

    def held_save_data(self, name, data):
        index_written.set()
        loaded.wait(timeout=WAIT_S)  # the loader has read, or is held by the lock
        save_data(self, name, data)

    def load():
        index_written.wait(timeout=10 * WAIT_S)
        found = _cache_file(tmp_path).load(("int64",))
        loaded.set()
        return found

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", held_save_data)
    saver = _cache_file(tmp_path)
    _, found = _run_together(lambda: saver.save(("int64",), "code of the new source"), load)
    assert found == "code of the new source"


def test_the_cache_works_without_the_lock_where_it_cannot_be_taken(tmp_path, monkeypatch):
    def no_locks(fd, operation):
        raise OSError(37, "No locks available")

    monkeypatch.setattr(kernel_cache.fcntl, "flock", no_locks)
    cache = _cache_file(tmp_path)
    cache.save(("int64",), "code")
    assert _cache_file(tmp_path).load(("int64",)) == "code"
    # a directory that does not exist (yet): a load finds nothing, as Numba's would
    assert _cache_file(tmp_path / "missing").load(("int64",)) is None


def test_a_saved_entry_leaves_its_lock_file_beside_the_index(tmp_path):
    cache = _cache_file(tmp_path)
    cache.save(("int64",), "code")
    index = tmp_path / "module.kernel-10.py311.nbi"
    assert index.exists()
    assert Path(kernel_cache.lock_path(str(index))).exists()


def _modules_with_cached_kernels() -> list[Path]:
    own = Path(kernel_cache.__file__).resolve()
    return sorted(p for p in SRC.rglob("*.py") if "cache=True" in p.read_text() and p != own)


@pytest.mark.parametrize("path", _modules_with_cached_kernels(), ids=lambda p: p.stem)
def test_every_cached_kernel_takes_njit_from_the_locked_cache(path):
    """A kernel module that took ``njit`` from Numba itself could compile into the cache
    before anything installed the lock."""
    tree = ast.parse(path.read_text())
    imported = {
        (node.module, alias.name)
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    }
    assert ("carrier_landing.kernel_cache", "njit") in imported
    assert ("numba", "njit") not in imported
    assert not any(isinstance(n, ast.Attribute) and n.attr == "njit" for n in ast.walk(tree))
