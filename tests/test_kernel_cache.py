"""Numba's on-disk cache filled by several processes at once (carrier_landing.kernel_cache).

Each race is forced, not hoped for: threads play the two processes (an ``flock`` belongs
to an open file, so two threads that open the lock file exclude each other as two processes
would), and a barrier holds one of them inside Numba's save until the other has reached the
same point. Without the lock both pass the barrier together and the race happens every
time; with it the barrier times out, because the other thread waits on the lock. A lock
that excluded threads but not processes would pass those, so one test holds the lock here
and checks that a save in a second process waits for it.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import threading
import time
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

    threads = [
        threading.Thread(target=run, args=(i, t), daemon=True) for i, t in enumerate(targets)
    ]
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


_SAVE_IN_A_CHILD = """
import sys
from numba.core import caching
import carrier_landing.kernel_cache
cache = caching.IndexDataCacheFile(sys.argv[1], "module.kernel-10.py311", (1.0, 100))
print("ready", flush=True)
cache.save(("int64",), "code of the child")
print("saved", flush=True)
"""


def test_a_save_in_another_process_waits_for_the_lock(tmp_path):
    index = str(tmp_path / "module.kernel-10.py311.nbi")
    with kernel_cache._locked(index, exclusive=True):
        child = subprocess.Popen(
            [sys.executable, "-c", _SAVE_IN_A_CHILD, str(tmp_path)],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            assert child.stdout.readline().strip() == "ready"
            time.sleep(4 * WAIT_S)  # the child's save has been waiting this long
            assert child.poll() is None, "the other process saved while the lock was held"
            assert not (tmp_path / "module.kernel-10.py311.nbi").exists()
        except BaseException:
            child.kill()
            raise
    out, _ = child.communicate(timeout=60)
    assert child.returncode == 0 and out.strip() == "saved"
    assert _cache_file(tmp_path).load(("int64",)) == "code of the child"


def test_a_failed_save_releases_the_lock(tmp_path, monkeypatch):
    def full_disk(self, name, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", full_disk)
    with pytest.raises(OSError, match="No space"):
        _cache_file(tmp_path).save(("int64",), "code")
    monkeypatch.undo()
    [saved] = _run_together(lambda: _cache_file(tmp_path).save(("float64",), "code") or True)
    assert saved


def test_a_flush_waits_for_the_lock(tmp_path):
    cache = _cache_file(tmp_path)
    cache.save(("int64",), "code")
    flushed = threading.Event()
    worker = threading.Thread(target=lambda: (cache.flush(), flushed.set()), daemon=True)
    with kernel_cache._locked(cache._index_path, exclusive=False):  # a load in progress
        worker.start()
        assert not flushed.wait(timeout=WAIT_S), "flush did not wait for the load's lock"
    worker.join(timeout=10 * WAIT_S)
    assert flushed.is_set() and cache.load(("int64",)) is None


def test_a_lock_file_of_another_user_is_still_locked(tmp_path, monkeypatch):
    """Created by another user (mode 0644): not writable here, but ``flock`` takes a lock
    on a read-only descriptor, so the save still holds it."""
    real_open, real_flock, modes, taken = os.open, kernel_cache.fcntl.flock, [], []

    def open_as_another_user(path, flags, *args):
        if str(path).endswith(".lock") and flags & os.O_RDWR:
            raise PermissionError(13, "Permission denied", path)
        modes.append(flags)
        return real_open(path, flags, *args)

    def flock(fd, operation):
        taken.append(operation)
        real_flock(fd, operation)

    index = tmp_path / "module.kernel-10.py311.nbi"
    Path(kernel_cache.lock_path(str(index))).touch()
    monkeypatch.setattr(kernel_cache.os, "open", open_as_another_user)
    monkeypatch.setattr(kernel_cache.fcntl, "flock", flock)
    _cache_file(tmp_path).save(("int64",), "code")
    assert os.O_RDONLY in [m & (os.O_RDONLY | os.O_WRONLY | os.O_RDWR) for m in modes]
    assert taken == [kernel_cache.fcntl.LOCK_EX]
    monkeypatch.undo()
    assert _cache_file(tmp_path).load(("int64",)) == "code"


def _open_descriptors() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_the_cache_works_without_the_lock_where_it_cannot_be_taken(tmp_path, monkeypatch):
    def no_locks(fd, operation):
        raise OSError(37, "No locks available")

    monkeypatch.setattr(kernel_cache.fcntl, "flock", no_locks)
    cache = _cache_file(tmp_path)
    before = _open_descriptors()
    cache.save(("int64",), "code")
    assert _cache_file(tmp_path).load(("int64",)) == "code"
    assert _open_descriptors() == before  # the lock file's descriptor closed each time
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


def test_a_package_kernel_is_cached_against_every_file_of_the_package():
    """Numba compares only a function's own file; the package's kernels are stamped with
    the whole package as well (a kernel whose callee's file changed ran stale code, and a
    cached caller of a parallel callee compiled elsewhere crashed). A function outside the
    package keeps Numba's own stamp."""
    from numba import njit as numba_njit

    from carrier_landing.guidance import deck_filter
    from carrier_landing.kernel_cache import package_stamp

    stamp = deck_filter.pf_step._cache._impl.locator.get_source_stamp()
    assert isinstance(stamp, tuple) and stamp[1] == package_stamp()

    @numba_njit(cache=True)
    def outside(x):
        return x + 1

    assert outside._cache._impl.locator.get_source_stamp() != stamp
    assert not (isinstance(outside._cache._impl.locator.get_source_stamp(), tuple)
                and package_stamp() in outside._cache._impl.locator.get_source_stamp())  # fmt: skip


def test_the_package_stamp_changes_with_any_file_of_it(tmp_path, monkeypatch):
    """Touching one file, or changing its size, gives another digest; files that are not
    Python do not count."""
    from carrier_landing import kernel_cache

    (tmp_path / "sub").mkdir()
    for name in ("a.py", "sub/b.py", "notes.txt"):
        (tmp_path / name).write_text("x = 1\n")
    monkeypatch.setattr(kernel_cache, "_PACKAGE", str(tmp_path))

    def stamp():
        kernel_cache.package_stamp.cache_clear()
        return kernel_cache.package_stamp()

    try:
        first = stamp()
        assert stamp() == first
        (tmp_path / "notes.txt").write_text("longer text\n")
        assert stamp() == first
        st = (tmp_path / "sub/b.py").stat()
        os.utime(tmp_path / "sub/b.py", ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
        touched = stamp()
        assert touched != first
        (tmp_path / "a.py").write_text("x = 10\n")
        assert stamp() not in (first, touched)
    finally:
        monkeypatch.undo()
        kernel_cache.package_stamp.cache_clear()
