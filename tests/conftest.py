"""Shared fixtures; and a Numba cache of its own for each pytest-xdist worker.

Each worker, and every subprocess it starts, compiles into its own cache under
``.pytest_cache`` (set before Numba is imported): processes that fill one cache at once can
corrupt its index (numba/numba#4807, :mod:`carrier_landing.kernel_cache`).
"""

from __future__ import annotations

import os
from pathlib import Path

if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = str(
        Path(__file__).resolve().parents[1]
        / ".pytest_cache"
        / "numba"
        / os.environ.get("PYTEST_XDIST_WORKER", "main")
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
