"""Shared fixtures; and the one Numba cache of the pytest-xdist workers.

Both workers, and every subprocess they start, compile into one cache under
``.pytest_cache`` (set before Numba is imported), so a kernel one worker has compiled the
other loads. That is safe only because :mod:`carrier_landing.kernel_cache` locks Numba's
index files: without the lock, two workers compiling different signatures of one kernel
at once left an index naming the other signature's code, and the next loader crashed
(segmentation faults in the CLI and Dask subprocesses of the campaign tests, at the first
call of the cached CAPF kernel), which is why each worker once had a cache of its own.
The import below installs the lock for the tests' own cached functions too.
"""

from __future__ import annotations

import os
from pathlib import Path

if os.environ.get("PYTEST_XDIST_WORKER") and "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = str(
        Path(__file__).resolve().parents[1] / ".pytest_cache" / "numba"
    )

import pytest  # noqa: E402

import carrier_landing.kernel_cache  # noqa: E402, F401
from carrier_landing.config import ScenarioConfig, with_overrides  # noqa: E402


@pytest.fixture
def still_air_scenario() -> ScenarioConfig:
    """A scenario with no wind, turbulence, air wake or deck motion at all."""
    return with_overrides(
        ScenarioConfig(),
        {
            "environment.wind.scale": "calm",
            "environment.wind.steady_speed_mps": 0.0,
            "environment.wind.turbulence": "off",
            "environment.airwake.enabled": False,
            "environment.deck.wave_height_m": 0.0,
        },
    )
