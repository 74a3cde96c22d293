"""Shared fixtures; and each pytest-xdist worker's own Numba cache.

Processes that fill an empty Numba cache at the same time have crashed later loaders here
(clean clones: segmentation faults in the CLI and Dask subprocesses of the campaign tests,
at the first call of the cached CAPF kernel; the mechanism was not pinned down). So each
xdist worker, and every subprocess it starts, compiles into a
cache of its own under ``.pytest_cache`` (set before Numba is imported).
"""

from __future__ import annotations

import os
from pathlib import Path

if os.environ.get("PYTEST_XDIST_WORKER") and "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = str(
        Path(__file__).resolve().parents[1]
        / ".pytest_cache"
        / f"numba-{os.environ['PYTEST_XDIST_WORKER']}"
    )

import pytest  # noqa: E402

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
