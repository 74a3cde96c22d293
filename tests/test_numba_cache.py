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

import pytest

import carrier_landing

PACKAGE = Path(carrier_landing.__file__).resolve().parent

# A deck particle filter's updates: ``deck_filter.pf_update`` (cached) calls
# ``smc.effective_sample_size`` (another file) to decide whether to resample.
FILTER_RUN = (
    "import numpy as np\n"
    "from carrier_landing.environment.deck import DeckHeaveModel\n"
    "from carrier_landing.guidance.predictors import ParticleDeckPredictor\n"
    "from carrier_landing.kernel_cache import cache_dir\n"
    "pf = ParticleDeckPredictor(DeckHeaveModel(wave_height_m=3.0), 0.02, 0.05, 200,\n"
    "                           np.random.default_rng(1))\n"
    "for z in (0.1, 0.2, 0.15):\n"
    "    pf.update(z)\n"
    "print(repr(float(pf.particles.sum())), cache_dir())\n"
)


def _run(root: Path, cache: Path) -> tuple[str, str]:
    env = {**os.environ, "PYTHONPATH": str(root), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", FILTER_RUN], env=env, check=True,
                         capture_output=True, text=True).stdout.split()  # fmt: skip
    return out[0], out[1]


@pytest.mark.slow
def test_an_edit_of_a_callee_in_another_file_is_compiled_afresh(tmp_path):
    root = tmp_path / "tree"
    shutil.copytree(PACKAGE, root / "carrier_landing",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    cache = tmp_path / "cache"
    before, folder_before = _run(root, cache)
    smc = root / "carrier_landing" / "smc.py"
    text = smc.read_text()
    marker = "def effective_sample_size("
    assert marker in text
    # The edited ESS is 0: the filter resamples at every update.
    head, tail = text.split(marker, 1)
    signature, body = tail.split(":\n", 1)
    smc.write_text(f"{head}{marker}{signature}:\n    return 0.0\n\n\ndef _old_ess({signature}:\n"
                   f"{body}")  # fmt: skip
    after, folder_after = _run(root, cache)
    fresh, _ = _run(root, tmp_path / "empty")  # compiled from nothing
    assert folder_after != folder_before
    assert after == fresh and after != before
