"""The composed environment: reproducibility, streams, Table 1 wind ranges."""

from __future__ import annotations

import numpy as np
import pytest

from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.environment.approach import sample_disturbances as sample_along_approach
from carrier_landing.environment.build import build_environment
from carrier_landing.environment.disturbances import COL, COLUMNS
from carrier_landing.environment.streams import spawn_streams
from carrier_landing.environment.wind import WIND_SCALES


def _scenario(wind="severe"):
    return with_overrides(ScenarioConfig(), {"environment.wind.scale": wind})


def sample_disturbances(scenario, seed, duration_s=None):
    """What the ``disturbances`` command samples for ``scenario``."""
    return sample_along_approach(
        scenario.environment.spec(), scenario.approach_path(duration_s), seed
    )


def test_same_seed_gives_bit_identical_series():
    a = sample_disturbances(_scenario(), seed=42)
    b = sample_disturbances(_scenario(), seed=42)
    assert a.equals(b)
    c = sample_disturbances(_scenario(), seed=43)
    assert not np.array_equal(a["wind_u_mps"], c["wind_u_mps"])


def test_stepping_equals_path_sampling():
    scenario = _scenario()
    n = 3000
    x = np.linspace(-2500, 100, n)
    h = np.maximum(-x * np.tan(np.radians(3.5)), 0)
    env_a = build_environment(scenario.environment.spec(), 0.02, spawn_streams(5))
    env_b = build_environment(scenario.environment.spec(), 0.02, spawn_streams(5))
    path = env_a.sample_path(x, h, np.full(n, 69.69))
    stepped = np.array([env_b.step(x[k], h[k], 69.69).copy() for k in range(n)])
    np.testing.assert_array_equal(path, stepped)


def test_common_random_numbers_across_wind_scales():
    """The same seed gives the same sea shape: heave scales with the wave height only
    (Table 1, WMO Beaufort 2 and 6: probable wave heights 0.2 m and 3 m, a factor of 15)."""
    light = sample_disturbances(_scenario("light"), seed=9)
    severe = sample_disturbances(_scenario("severe"), seed=9)
    np.testing.assert_allclose(severe["deck_heave_m"], 15.0 * light["deck_heave_m"], rtol=1e-9)


@pytest.mark.parametrize("name", ["calm", "light", "moderate", "severe"])
def test_steady_wind_is_drawn_inside_table1_range(name):
    scale = WIND_SCALES[name]
    speeds = []
    for seed in range(40):
        env = build_environment(_scenario(name).environment.spec(), 0.02, spawn_streams(seed))
        speeds.append(env.wind.speed_10m_mps)
    assert min(speeds) >= scale.wind_min_mps and max(speeds) <= scale.wind_max_mps
    assert len(set(speeds)) == 40
    out = sample_disturbances(_scenario(name), seed=1)
    np.testing.assert_allclose(out["steady_wind_u_mps"], -out.attrs["steady_wind_mps"])


def test_total_wind_is_the_sum_of_its_components():
    out = sample_disturbances(_scenario(), seed=3)
    u = out[[c for c in COLUMNS if c.endswith("_u_mps") and c != "wind_u_mps"]].sum(axis=1)
    w = out[[c for c in COLUMNS if c.endswith("_w_mps") and c != "wind_w_mps"]].sum(axis=1)
    v = out[[c for c in COLUMNS if c.endswith("_v_mps") and c != "wind_v_mps"]].sum(axis=1)
    np.testing.assert_allclose(out["wind_u_mps"], u, atol=1e-12)
    np.testing.assert_allclose(out["wind_w_mps"], w, atol=1e-12)
    np.testing.assert_allclose(out["wind_v_mps"], v, atol=1e-12)


def test_long_series_past_the_ship_stay_valid():
    out = sample_disturbances(_scenario(), seed=3, duration_s=80.0)
    assert out["x_m"].iloc[-1] > 2000.0
    assert np.all(np.isfinite(out[list(COLUMNS)].to_numpy()))
    past = out["x_m"] > 0.0
    assert np.all(out.loc[past, "h_m"] == 0.0)
    assert np.all(out.loc[past, "wake_steady_u_mps"] == 0.0)
    np.testing.assert_allclose(np.diff(out["x_m"]), 69.69 * 0.02)


def test_streams_are_independent_and_reproducible():
    a = spawn_streams(1)
    b = spawn_streams(1)
    assert a.deck.standard_normal() == b.deck.standard_normal()
    c = spawn_streams(1)
    assert c.deck.standard_normal() != c.turbulence.standard_normal()
    with pytest.raises(ValueError):
        spawn_streams(-1)


def test_noise_is_chunk_invariant():
    """The environment draws its noise in blocks (``NOISE_BLOCK`` rows, refilled across
    calls): a path sampled in chunks of any size, stepped, or after a pre-roll of the deck
    split differently, meets the same random disturbances as the path sampled at once."""
    scenario = _scenario()  # severe: turbulence, air wake and deck all random
    n = 5000
    x = np.linspace(-900.0, 100.0, n)  # through the air-wake zone
    h = np.maximum(-x * np.tan(np.radians(3.5)), 0.0)
    v = np.full(n, 69.69)

    def env():
        return build_environment(scenario.environment.spec(), 0.02, spawn_streams(4))

    whole_env = env()
    preroll = whole_env.advance_deck(3000)
    whole = whole_env.sample_path(x, h, v)
    # Chunks that end inside a block and straddle the refills, plus single steps.
    chunked_env = env()
    preroll_parts = np.concatenate([chunked_env.advance_deck(m) for m in (1, 1200, 1799)])
    parts, start = [], 0
    for m in (1, 1000, 2500, 1):
        parts.append(chunked_env.sample_path(x[start : start + m], h[start : start + m], v[:m]))
        start += m
    for k in range(start, n):
        parts.append(chunked_env.step(x[k], h[k], v[k])[None, :].copy())
    np.testing.assert_array_equal(preroll_parts, preroll)
    chunked = np.concatenate(parts)
    # The random components are bit-identical ...
    random_columns = [COL[c] for c in COL if c.startswith(("turbulence_", "wake_random_", "deck_"))]
    np.testing.assert_array_equal(chunked[:, random_columns], whole[:, random_columns])
    # ... the periodic wake only to round-off: a chunk starts its clock at k dt and adds
    # j dt, the whole path adds (k + j) dt.
    np.testing.assert_allclose(chunked, whole, rtol=0.0, atol=1e-12)
    assert np.std(whole[:, COL["turbulence_u_mps"]]) > 0.1  # really random
    assert np.std(whole[:, COL["wake_random_u_mps"]]) > 0.01


def test_nominal_approach_from_plain_values():
    """The path is the straight glide slope at the reference speed, levelled at the deck."""
    from carrier_landing.environment.approach import NominalApproach, nominal_approach
    from carrier_landing.guidance.glide_slope import GlideSlope

    slope = GlideSlope.from_degrees(-3.0)
    t, x, h = nominal_approach(NominalApproach(-600.0, 50.0, slope, 0.5, 20.0))
    np.testing.assert_allclose(t, np.arange(41) * 0.5)
    np.testing.assert_allclose(x, -600.0 + 50.0 * t)
    np.testing.assert_allclose(h, np.maximum(-x * np.tan(np.radians(3.0)), 0.0), atol=1e-12)
    assert h[-1] == 0.0 and h[0] == pytest.approx(600.0 * np.tan(np.radians(3.0)))


def test_a_deep_copy_steps_as_the_original_and_leaves_it_alone():
    """The truth preview copies the environment at every step: the copy, stepped past a
    noise block (so it draws from a generator of its own), gives the original's numbers,
    and stepping it changes nothing of the original's."""
    import copy

    from carrier_landing.config import named_scenario
    from carrier_landing.environment.disturbances import NOISE_BLOCK
    from carrier_landing.simulation.setup import build_run

    def env():
        return build_run(named_scenario("realistic"), 9, "hold-trim").environment

    original, twin = env(), env()
    for k in range(5):
        original.step(-1000.0 + k, 60.0, 28.0)
        twin.step(-1000.0 + k, 60.0, 28.0)
    copied = copy.deepcopy(original)
    steps = NOISE_BLOCK + 10
    ahead = np.array([copied.step(-990.0 + k, 60.0, 28.0).copy() for k in range(steps)])
    for k in range(steps):
        out = original.step(-990.0 + k, 60.0, 28.0)
        np.testing.assert_array_equal(out, ahead[k])
        np.testing.assert_array_equal(out, twin.step(-990.0 + k, 60.0, 28.0))
