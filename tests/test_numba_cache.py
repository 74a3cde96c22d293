"""The kernels' cache follows the package's source (``carrier_landing.kernel_cache``).

Numba checks only a kernel's own file before it loads the kernel from its cache, so after
an edit of a callee in another file it would load the caller compiled before the edit. The
package caches its kernels in a folder named by a digest of its source: the test edits a
callee in a copy of the package and checks that a new process computes with the edit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import carrier_landing

PACKAGE = Path(carrier_landing.__file__).resolve().parent

# ``simulation.log.true_airspeed`` (a cached kernel) calls ``aircraft.model.air_data``
# (another file).
AIRSPEED = (
    "import numpy as np\n"
    "from carrier_landing.kernel_cache import cache_dir\n"
    "from carrier_landing.simulation import log\n"
    "print(repr(log.true_airspeed(np.array([0.0, 0.0, 70.0, 3.0, 0.05, 0.0]), -5.0, 1.0)),\n"
    "      cache_dir(log.__file__))\n"
)


def _run(root: Path, cache: Path) -> tuple[float, str]:
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", AIRSPEED], env=env, check=True,
                         capture_output=True, text=True).stdout.split()  # fmt: skip
    return float(out[0]), out[1]


def test_an_edit_of_a_callee_in_another_file_is_compiled_afresh(tmp_path):
    """The callee's airspeed raised by 1 m/s in the copy: a new process on the same cache
    computes the new airspeed (a stale caller would give the old one). An edit of a file
    the kernel does not reach by imports (the campaign's statistics) keeps its folder."""
    root = tmp_path / "tree"
    shutil.copytree(PACKAGE, root / "carrier_landing",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    cache = tmp_path / "cache"
    before, folder_before = _run(root, cache)
    model = root / "carrier_landing" / "aircraft" / "model.py"
    line = "    airspeed = np.sqrt(u_rel * u_rel + w_rel * w_rel + _AIRSPEED_FLOOR_SQ)\n"
    text = model.read_text()
    assert text.count(line) == 1
    model.write_text(text.replace(line, line.rstrip() + " + 1.0\n"))
    after, folder_after = _run(root, cache)
    assert folder_after != folder_before
    assert after == before + 1.0
    stats = root / "carrier_landing" / "campaign" / "stats.py"
    stats.write_text(stats.read_text() + "\n# an edit\n")
    assert _run(root, cache) == (after, folder_after)
