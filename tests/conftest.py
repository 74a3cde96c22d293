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


# Files of end-to-end flights, campaigns, Dask clusters, the command line and the gradient
# baselines: ``make test`` runs them, ``make test-quick`` (``-m "not slow"``) leaves them out.
SLOW_FILES = frozenset(
    {
        "test_acls.py",
        "test_campaign.py",
        "test_cli.py",
        "test_cluster.py",
        "test_comparison_benchmark.py",
        "test_controller_interface.py",
        "test_docs_api.py",
        "test_examples.py",
        "test_gradient_nmpc.py",
        "test_gym.py",
        "test_model_parity.py",
        "test_numba_cache.py",
        "test_oracle.py",
        "test_pinned.py",
        "test_report_page.py",
        "test_robustness.py",
        "test_store.py",
        "test_waveoff.py",
    }
)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)
