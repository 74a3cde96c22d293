"""A campaign flies each run on one thread: its runs are the parallelism, so a sampling
controller large enough for threads builds its serial kernel there and its step time is not
inflated by the workers contending for the cores."""

from __future__ import annotations

import numba
import pytest

from capf_oracles import PROBLEM
from carrier_landing.campaign import runner
from carrier_landing.campaign.runner import execute, one_thread, run_chunk
from carrier_landing.config import CapfConfig, MppiConfig
from carrier_landing.control.capf.controller import build_capf_settings
from carrier_landing.control.mppi.controller import build_mppi_settings
from carrier_landing.control.sampling import PARALLEL_MIN_PARTICLES

BIG = PARALLEL_MIN_PARTICLES + 22


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="one core: never threaded")
def test_a_large_sampling_controller_is_threaded_outside_a_campaign_and_serial_inside():
    problem = PROBLEM
    capf, mppi = CapfConfig(num_particles=BIG), MppiConfig(num_samples=BIG)
    assert build_capf_settings(capf, True, problem).parallel
    assert build_mppi_settings(mppi, problem).parallel
    before = numba.get_num_threads()
    with one_thread():
        assert numba.get_num_threads() == 1
        assert not build_capf_settings(capf, True, problem).parallel
        assert not build_mppi_settings(mppi, problem).parallel
    assert numba.get_num_threads() == before  # restored
    assert not build_capf_settings(CapfConfig(num_particles=50), True, problem).parallel


def test_every_campaign_run_is_flown_on_one_thread(monkeypatch):
    seen = []

    def fake_run_one(scenario_data, controller, wind, run, base_seed):
        seen.append(numba.get_num_threads())
        return {"run": run}

    monkeypatch.setattr(runner, "run_one", fake_run_one)
    tasks = [("paper", "capf", "calm", r) for r in range(3)]
    run_chunk({"paper": {}}, tasks, 1)  # a Dask worker's chunk
    execute({"paper": {}}, tasks, 1, lambda _: None, workers=0)  # a serial campaign
    assert seen == [1] * 6


def test_every_tuning_run_is_flown_on_one_thread(monkeypatch):
    from types import SimpleNamespace

    from carrier_landing.campaign import tuning
    from carrier_landing.config import ScenarioConfig

    seen = []

    def fake_simulate(scenario, seed, controller):
        seen.append(numba.get_num_threads())
        return SimpleNamespace(summary={"outcome": "trap", "tracking_cost": 1.0})

    monkeypatch.setattr(tuning, "simulate", fake_simulate)
    tuning._fly((ScenarioConfig().model_dump(), "capf", 0, 0, 1))
    assert seen == [1]
