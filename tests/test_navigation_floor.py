"""benchmarks/navigation_floor.py: the fit of the vertical miss on the height bias, the
floor and the error left, against runs whose miss is made of a known bias and noise."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from benchmark_scripts import load


def _module():
    return load("navigation_floor")


def _runs(rng, controller, wind, gain, noise_std, n=40):
    bias = rng.normal(0.0, 0.15, n)
    noise = rng.normal(0.0, noise_std, n)
    return pd.DataFrame({"scenario": "realistic", "controller": controller, "wind": wind,
                         "height_bias_m": bias, "vertical_miss_m": -gain * bias + noise,
                         "noise": noise, "status": "landed"})  # fmt: skip


def test_the_table_recovers_a_known_bias_response_per_cell_over_the_landed_runs():
    rng = np.random.default_rng(4)
    a = _runs(rng, "follows", "moderate", gain=1.0, noise_std=0.02)
    b = _runs(rng, "ignores", "moderate", gain=0.0, noise_std=0.05)
    b.loc[:4, "status"] = "wave_off"  # five runs that did not land (their miss is defined)
    table = _module().floor_table(pd.concat([a, b], ignore_index=True))
    follows, ignores = (table[table.controller == c].iloc[0] for c in ("follows", "ignores"))
    assert follows.runs == 40 and ignores.runs == 35
    fit = stats.linregress(a.height_bias_m, a.vertical_miss_m)
    assert follows.slope == pytest.approx(fit.slope) and follows.r_squared == pytest.approx(
        fit.rvalue**2
    )
    assert follows.slope_low < -1.0 < follows.slope_high and follows.r_squared > 0.9
    assert follows.without_bias_mm == pytest.approx(1e3 * np.mean(np.abs(a.noise)))
    assert follows.bias_floor_mm == pytest.approx(1e3 * np.mean(np.abs(a.height_bias_m)))
    assert follows.landing_error_mm == pytest.approx(1e3 * np.mean(np.abs(a.vertical_miss_m)))
    kept = b.iloc[5:]
    assert ignores.slope_low < 0.0 < ignores.slope_high and ignores.r_squared < 0.2
    assert ignores.without_bias_mm == pytest.approx(
        1e3 * np.mean(np.abs(kept.vertical_miss_m + kept.height_bias_m))
    )


def test_the_markdown_has_a_row_per_cell():
    rng = np.random.default_rng(5)
    module = _module()
    text = module.markdown(module.floor_table(_runs(rng, "follows", "severe", 1.0, 0.02)))
    assert text.count("\n") == 3 and "| realistic | follows | severe | 40 |" in text
