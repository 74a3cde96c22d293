"""Writing results: output folders and atomic file writes (never a half-written file).

Every file is written to a temporary name beside its target (``.<name>.<8 random
characters>.tmp``, :data:`TEMP_NAME`), flushed to disk, given the permissions a plain
``open`` would give it (``0o666`` less the umask), renamed over the target, and the folder
is flushed too: after a crash or power loss a result is either complete or absent.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from carrier_landing.errors import ConfigError

# The temporary names of :func:`_atomic`: ``tempfile.mkstemp(prefix=".<name>.",
# suffix=".tmp")`` inserts 8 characters from ``[a-z0-9_]``.
TEMP_NAME = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}\.tmp$")

_UMASK_LOCK = threading.Lock()


def prepare_out_dir(path: str | Path) -> Path:
    """Create the output folder (and parents); refuse a path that is an existing file."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(f"--out must be a directory; {str(p)!r} is an existing file")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create directory {str(p)!r}: {exc.strerror}") from None
    return p


class OutputFolder:
    """An output folder that a failing command leaves as it found it.

    ``with OutputFolder(out) as folder:`` creates ``out`` (and missing parents); the command
    names each file it writes with ``folder.file(name)``. If the block raises, the files
    this command created are removed, then the folders it created if they are empty. A
    folder that existed before is never removed, nor a file that existed before.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._created_dirs: list[Path] = []
        self._new_files: list[Path] = []

    def __enter__(self) -> OutputFolder:
        missing = []
        p = self.path.absolute()
        while not p.exists() and p != p.parent:
            missing.append(p)
            p = p.parent
        prepare_out_dir(self.path)
        self._created_dirs = missing  # deepest first
        return self

    def file(self, name: str) -> Path:
        """The path of ``name`` in this folder, removed again if the command fails."""
        path = self.path / name
        if not path.exists() and path not in self._new_files:
            self._new_files.append(path)
        return path

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            return
        for path in self._new_files:
            path.unlink(missing_ok=True)
        for directory in self._created_dirs:
            try:
                directory.rmdir()  # only if empty
            except OSError:
                break


def current_umask() -> int:
    """The process umask, read without changing it where the system allows.

    Linux reports it in ``/proc/self/status``; elsewhere it is read by setting and
    restoring it under a lock (``os.umask`` can only be read by setting it).
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def _fsync_path(path: str | Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0)
    try:
        fd = os.open(path, flags)
    except OSError:
        if directory:  # some systems cannot open a folder: nothing to flush there
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def _atomic(path: Path, write: Callable[[str], Any]) -> None:
    """Write ``path`` through ``write(temporary_path)``: complete or absent, never half."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp's 0600 is not what users expect
        _fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_path(path.parent, directory=True)


def remove_temporary_files(directory: str | Path) -> list[Path]:
    """Delete the leftovers of interrupted :func:`_atomic` writes in ``directory``.

    Only plain files named like :data:`TEMP_NAME` are removed (not recursive). Do not
    call it while another process writes into the same folder.
    """
    removed = []
    for p in Path(directory).iterdir():
        if TEMP_NAME.match(p.name) and p.is_file() and not p.is_symlink():
            p.unlink(missing_ok=True)
            removed.append(p)
    return removed


def write_parquet(frame, path: str | Path) -> None:
    """Write a DataFrame to Parquet atomically (temporary file, then rename)."""
    frame = frame.copy()
    frame.attrs = {}
    _atomic(Path(path), lambda tmp: frame.to_parquet(tmp, index=False))


def write_json(data: Any, path: str | Path) -> None:
    def _write(tmp):
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=2, sort_keys=False, default=str)
            fh.write("\n")

    _atomic(Path(path), _write)


def save_figure(fig, path: str | Path) -> None:
    p = Path(path)
    _atomic(p, lambda tmp: fig.savefig(tmp, dpi=120, format=p.suffix.lstrip(".")))


def write_text(text: str, path: str | Path) -> None:
    def _write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)

    _atomic(Path(path), _write)
