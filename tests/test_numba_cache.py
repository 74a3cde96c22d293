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
from carrier_landing.kernel_cache import source_files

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


def test_a_kernels_folder_follows_every_file_it_reaches_by_imports():
    """The CAPF kernel reaches the model through the integrator and vecmath through the
    model (files two and three imports away) and never the controller's Python shell, the
    command line or the configuration."""
    files = {f.relative_to(PACKAGE).as_posix() for f in source_files(
        PACKAGE / "control" / "capf" / "kernel.py")}  # fmt: skip
    assert {
        "aircraft/integrate.py",
        "aircraft/model.py",
        "vecmath.py",
        "smc.py",
        "control/capf/lanes.py",
        "control/problem.py",
        "guidance/glide_slope.py",
    } <= files
    assert not any(f.startswith(("cli/", "config/", "campaign/")) for f in files)
    assert "control/capf/controller.py" not in files


# A campaign's client flies the first two steps of each setting (``warm_up``) before its
# workers start, so that the workers only read the cache: no kernel may be first called
# later in a landing. In a fresh process (no kernel typed yet by other tests).
WARM_UP_COVERS = """
import sys
from numba.core.registry import CPUDispatcher
from carrier_landing.config import named_scenario
from carrier_landing.simulation.loop import fly, warm_up
from carrier_landing.simulation.setup import build_run

def signatures():
    return {f"{n}.{a}": len(v.signatures) for n, m in list(sys.modules.items())
            if n.startswith("carrier_landing.") for a, v in vars(m).items()
            if isinstance(v, CPUDispatcher)}

late = []
for scenario, controller in (("realistic", "capf-improved"), ("paper", "mppi")):
    warm_up(build_run(named_scenario(scenario), 1, controller))
    before = signatures()
    fly(build_run(named_scenario(scenario), 2, controller))
    late += [k for k, n in signatures().items() if n > before.get(k, 0)]
print(late)
"""


def test_the_campaign_warm_up_reaches_every_kernel_of_a_landing():
    out = subprocess.run([sys.executable, "-c", WARM_UP_COVERS], check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    assert out.strip() == "[]", out
