"""Numba's on-disk cache of the kernels, safe when several processes fill it at once.

Every ``@njit(cache=True)`` kernel of the package takes ``njit`` from this module, so the
lock below is in place before any kernel is compiled or loaded.

Numba (0.68) saves a compiled function of a new signature in two steps: it reads the
function's index file (signature -> data file), takes the first data-file number the index
does not list, writes the index and then the data file (a signature already listed has
its data file rewritten alone). A load reads the index and then the data file it names;
``flush`` (``Dispatcher.recompile``) writes an empty index. Nothing orders two processes
doing this at once (numba/numba#4807, open since 2019):

* two processes that compile *different* signatures of one function both read the same
  index, both take the same next free data-file number, and each writes its own index.
  The index left on disk can then name the other signature's machine code, and the next
  process to load that signature runs code built for other argument types: a
  segmentation fault, or wrong numbers. This is what crashed the test suite's subprocesses
  when its two workers shared one cache, and it can meet any campaign whose Dask workers
  compile different variants of a kernel (two controllers, hard and soft limits) on a
  fresh install;
* a load between a save's index write and its data write reads a data file that is
  missing (Numba then compiles again) or, after a source edit, still the earlier version's.

:func:`install` makes each save (and flush) of an index file hold an exclusive ``flock`` on
a lock file beside it, and each load a shared one, so a save's read-choose-write sequence
and a load's read-read pair never interleave. Where the lock cannot be taken (a read-only
cache, a missing directory, a file system without locks) the save or load goes on without
it, as Numba's own would; a lock file another user created is opened read-only, which
``flock`` accepts; on systems without ``fcntl`` nothing is changed. The lock files stay
beside the index files (``*.nbi.lock``). The lock is per file, not re-entrant: nothing in
Numba 0.68 saves or loads an index while it holds that index's lock (under it a load only
reads and unpickles plain data: the compiled function is rebuilt after the lock is
released; compiles are serialised by Numba's compiler lock).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from collections.abc import Iterator

from numba import njit
from numba.core import caching

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["install", "lock_path", "njit", "package_stamp"]

_PACKAGE = os.path.dirname(os.path.abspath(__file__))

_INSTALLED = "_carrier_landing_locked"


def lock_path(index_path: str) -> str:
    """The lock file that guards the index file at ``index_path``."""
    return index_path + ".lock"


def _open_lock(index_path: str) -> int:
    """A descriptor of the index's lock file, created if need be (``flock`` takes either
    lock on a read-only descriptor: a lock file another user created, mode 0644 under the
    usual umask, can still be locked)."""
    path = lock_path(index_path)
    try:
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except PermissionError:
        return os.open(path, os.O_RDONLY)


@contextlib.contextmanager
def _locked(index_path: str, *, exclusive: bool) -> Iterator[None]:
    """Hold the index's lock for the block; without it where it cannot be taken."""
    fd = None
    try:
        fd = _open_lock(index_path)
        fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
    except OSError:
        # A read-only or missing cache directory, or a file system without locks: go on
        # as Numba does without this module.
        if fd is not None:
            os.close(fd)
            fd = None
    try:
        yield
    finally:
        if fd is not None:
            os.close(fd)  # closing the descriptor releases the lock


@functools.cache
def package_stamp() -> str:
    """A digest of every Python file of the package (relative path, modification time,
    size), taken once per process."""
    entries = []
    for folder, dirs, files in os.walk(_PACKAGE):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in (f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            st = os.stat(path)
            entries.append(f"{os.path.relpath(path, _PACKAGE)}|{st.st_mtime_ns}|{st.st_size}")
    digest = hashlib.sha256(";".join(sorted(entries)).encode())
    return digest.hexdigest()


def _stamp_with_the_package(locator_class) -> None:
    """A kernel of the package is cached against its own file and every other file of the
    package: Numba compares only the function's own file, so a kernel whose callee's file
    changed loaded stale machine code, and a cached caller of a parallel callee compiled in
    another process crashed the next process (both seen; issue 13's fifteenth session)."""
    own = locator_class.get_source_stamp

    def get_source_stamp(self):
        stamp = own(self)
        path = os.path.abspath(getattr(self, "_py_file", ""))
        try:
            inside = os.path.commonpath([path, _PACKAGE]) == _PACKAGE
        except ValueError:  # another drive
            inside = False
        return (stamp, package_stamp()) if inside else stamp

    locator_class.get_source_stamp = get_source_stamp


def install() -> None:
    """Guard every Numba index file's saves and loads with a lock, and cache the package's
    kernels against the whole package's files (idempotent)."""
    cls = caching.IndexDataCacheFile
    if getattr(cls, _INSTALLED, False):
        return
    _stamp_with_the_package(caching._SourceFileBackedLocatorMixin)
    if fcntl is None:
        setattr(cls, _INSTALLED, True)
        return
    save, load, flush = cls.save, cls.load, cls.flush

    def locked_save(self, key, data):
        with _locked(self._index_path, exclusive=True):
            save(self, key, data)

    def locked_load(self, key):
        with _locked(self._index_path, exclusive=False):
            return load(self, key)

    def locked_flush(self):
        with _locked(self._index_path, exclusive=True):
            flush(self)

    cls.save, cls.load, cls.flush = locked_save, locked_load, locked_flush
    setattr(cls, _INSTALLED, True)


install()
