"""``carrier_landing.compiled.entry_point``: a kernel called without Numba's dispatcher, and
the landing loop's per-step kernels called that way."""

from __future__ import annotations

import pickle
from copy import deepcopy
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit
from numba.core.registry import CPUDispatcher

import carrier_landing as cl
from carrier_landing.compiled import CompiledCalls, entry_point
from carrier_landing.environment.deck import DeckHeaveModel
from carrier_landing.guidance.predictors import KalmanDeckPredictor, ParticleDeckPredictor
from carrier_landing.simulation.loop import Flight
from carrier_landing.simulation.setup import build_run


class _Gains(NamedTuple):
    scale: float
    offset: float


@njit
def _affine(gains, x, out):
    for i in range(x.shape[0]):
        out[i] = gains.scale * x[i] + gains.offset
    return out[0]


def test_the_entry_point_runs_nothing_and_then_computes_what_the_dispatcher_does():
    gains = _Gains(2.0, -1.0)
    x = np.array([0.5, 1.5, -3.0])
    out = np.full(3, 7.0)
    call = entry_point(_affine, gains, x, out)
    np.testing.assert_array_equal(out, 7.0)  # resolving it ran nothing
    assert not isinstance(call, CPUDispatcher)
    first = call(gains, x, out)
    np.testing.assert_array_equal(out, 2.0 * x - 1.0)
    assert first == 0.0
    expected = np.empty(3)
    assert _affine(_Gains(-1.0, 4.0), x, expected) == call(_Gains(-1.0, 4.0), x, out)
    np.testing.assert_array_equal(out, expected)


class _OtherGains(NamedTuple):  # the same fields as _Gains, another class
    scale: float
    offset: float


@njit
def _first(gains, x):
    return x[0] * gains.scale


def _typed(*args):
    """The compiled entry the dispatcher itself gives for these arguments' Numba types."""
    from numba import typeof

    return _first.compile(tuple(typeof(a) for a in args))


def test_arguments_of_the_same_kinds_get_the_entry_found_first_without_typing_again(
    monkeypatch,
):
    import carrier_landing.compiled as compiled

    gains, x = _Gains(2.0, 1.0), np.arange(3.0)
    first = entry_point(_first, gains, x)
    assert first is _typed(gains, x)

    def no_typeof(value):
        raise AssertionError("typed again")

    monkeypatch.setattr(compiled.numba, "typeof", no_typeof)
    assert entry_point(_first, _Gains(-5.0, 0.5), np.ones(7)) is first


def _unaligned() -> np.ndarray:
    buffer = np.zeros(8 * 3 + 1, dtype=np.uint8)
    array = np.frombuffer(buffer.data, dtype=np.float64, count=3, offset=1)
    assert not array.flags.aligned
    return array


def _read_only() -> np.ndarray:
    array = np.arange(3.0)
    array.setflags(write=False)
    return array


@pytest.mark.parametrize(
    "gains, x",
    [
        (_Gains(2.0, 1.0), _read_only()),  # writeability
        (_Gains(2.0, 1.0), np.zeros((3, 3)).T[0]),  # layout (a strided row)
        (_Gains(2.0, 1.0), np.zeros((3, 1))),  # dimension
        (_Gains(2.0, 1.0), np.arange(3.0, dtype=np.float32)),  # dtype
        # Alignment: in the kind, although Numba 0.68 types this array as aligned.
        (_Gains(2.0, 1.0), _unaligned()),
        (_OtherGains(2.0, 1.0), np.arange(3.0)),  # the NamedTuple's class
        (_Gains(2, 1.0), np.arange(3.0)),  # a field's type
        (_Gains(2**63, 1.0), np.arange(3.0)),  # an int beyond int64 (Numba: uint64)
    ],
)
def test_arguments_of_another_numba_type_get_their_own_entry(gains, x):
    entry_point(_first, _Gains(2.0, 1.0), np.arange(3.0))  # the plain kinds, first
    assert entry_point(_first, gains, x) is _typed(gains, x)


def test_a_byte_swapped_array_is_typed_by_numba_not_taken_from_the_entries():
    from numba.core.errors import NumbaError

    entry_point(_first, _Gains(2.0, 1.0), np.arange(3.0))
    with pytest.raises((NumbaError, ValueError)):
        entry_point(_first, _Gains(2.0, 1.0), np.arange(3.0).astype(">f8"))


def test_record_arrays_of_other_fields_get_their_own_entry():
    """Records of one size but other field types or order (the same ``dtype.str``)."""

    @njit
    def first_a(records):
        return records[0].a

    plain = np.array([(1.0, 2.5)], dtype=[("a", "f8"), ("b", "f8")])
    as_int = np.array([(5, 2.5)], dtype=[("a", "i8"), ("b", "f8")])
    swapped = np.array([(9.0, 1.0)], dtype=[("b", "f8"), ("a", "f8")])
    assert entry_point(first_a, plain)(plain) == 1.0
    assert entry_point(first_a, as_int)(as_int) == 5
    assert entry_point(first_a, swapped)(swapped) == 1.0


def test_an_int_numba_refuses_is_refused_at_every_call():
    entry_point(_first, _Gains(2**63, 1.0), np.arange(3.0))  # an int beyond int64: uint64
    for value in (2**64, -(2**63) - 1):
        with pytest.raises(ValueError, match="too large"):
            entry_point(_first, _Gains(value, 1.0), np.arange(3.0))


def test_an_argument_of_no_known_kind_is_typed_at_every_call(monkeypatch):
    import carrier_landing.compiled as compiled

    @njit
    def draw(rng, x):
        return x[0] + rng.random()

    typed = []
    typeof = compiled.numba.typeof

    def counting(value):
        typed.append(type(value))
        return typeof(value)

    monkeypatch.setattr(compiled.numba, "typeof", counting)
    rng, x = np.random.default_rng(1), np.zeros(2)
    assert entry_point(draw, rng, x) is entry_point(draw, rng, x)  # the dispatcher's own
    assert typed.count(np.random.Generator) == 2


def test_a_runs_per_step_kernels_are_called_without_the_dispatcher():
    """The environment's step, the deck filter's update and prediction, the state sensors,
    the loop's true air data and plant step and the CAPF kernel: compiled entries, not
    dispatchers (a dispatcher resolves its NamedTuple arguments' types at every call, a few
    microseconds each)."""
    run = build_run(cl.ScenarioConfig(), 3, "capf-improved")
    flight = Flight(run)
    calls = {
        "environment step": run.environment._step,
        "deck filter update": run.predictor._update,
        "deck filter prediction": run.predictor._predict,
        "state sensors": run.sensors._measure,
        "true air data": flight._air_data,
        "plant step": flight._rk4,
        "CAPF kernel": run.controller._kernel,
    }
    dispatched = [name for name, call in calls.items() if isinstance(call, CPUDispatcher)]
    assert dispatched == []


def test_the_deck_filter_predicts_into_any_float_array_it_is_given():
    """A prediction array the entry was not resolved for (a strided view, another dtype) goes
    through the dispatcher, with the same numbers."""
    run = build_run(cl.ScenarioConfig(), 3, "capf-improved")
    predictor = run.predictor
    contiguous = predictor.predict(8, np.empty(9))
    strided = np.zeros(18)[::2]
    np.testing.assert_array_equal(predictor.predict(8, strided), contiguous)
    np.testing.assert_array_equal(strided, contiguous)
    np.testing.assert_array_equal(predictor.predict(8), contiguous)


def test_the_environment_and_the_deck_filter_pickle_and_go_on_as_the_original():
    """Their entry points are left out of the pickle and resolved again: the unpickled
    copies step to the same numbers as the originals, bit for bit."""
    run = build_run(cl.ScenarioConfig(), 4, "capf-improved")
    env, predictor = run.environment, run.predictor
    env_copy = pickle.loads(pickle.dumps(env))
    predictor_copy = pickle.loads(pickle.dumps(predictor))
    assert not isinstance(env_copy._step, CPUDispatcher)
    assert not isinstance(predictor_copy._update, CPUDispatcher)
    for k in range(5):
        x, h = -2000.0 + 30.0 * k, 120.0 - k
        np.testing.assert_array_equal(env_copy.step(x, h, 69.0), env.step(x, h, 69.0))
        predictor.update(0.1 * k)
        predictor_copy.update(0.1 * k)
        np.testing.assert_array_equal(predictor_copy.predict(8), predictor.predict(8))
    np.testing.assert_array_equal(predictor_copy.weights, predictor.weights)


def _compiled_objects(obj, path="flight", seen=None):
    """``{path: object}`` of every object with compiled entry points reachable from ``obj``
    through the package's objects' attributes, tuples, lists and dicts."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return {}
    seen.add(id(obj))
    found = {path: obj} if isinstance(obj, CompiledCalls) else {}
    if isinstance(obj, tuple | list):
        items = [(f"{path}[{i}]", v) for i, v in enumerate(obj)]
    elif isinstance(obj, dict):
        items = [(f"{path}[{k!r}]", v) for k, v in obj.items()]
    elif type(obj).__module__.startswith("carrier_landing") and hasattr(obj, "__dict__"):
        items = [(f"{path}.{k}", v) for k, v in vars(obj).items()]
    else:
        items = []
    for where, value in items:
        found.update(_compiled_objects(value, where, seen))
    return found


@pytest.mark.parametrize("deck", ["paper", "sea"])
def test_an_unpickled_flight_calls_the_compiled_functions_of_the_original(deck):
    """Every entry point an unpickled flight resolves again is the original's compiled
    function (the same Numba types: an array's layout or writeability is part of them).
    A transposed view among the deck model's matrices came back contiguous from a pickle;
    the copy then ran a kernel compiled apart, which is not always the same to the last
    bit (it flew 1 ulp apart from the original in some test processes)."""
    scenario = cl.with_overrides(cl.ScenarioConfig(), {"environment.deck.model": deck})
    for name in ("capf-improved", "mppi"):
        run = build_run(scenario, 5, name)
        flight = Flight(run)
        run.controller.reset(flight.applied.copy())
        for _ in range(3):
            flight.apply(*run.controller.step(flight.observe()))
        original = _compiled_objects(flight)
        copies = _compiled_objects(pickle.loads(pickle.dumps(flight)))
        assert original.keys() == copies.keys()
        assert {"flight", "flight.run.environment", "flight.run.predictor"} <= original.keys()
        for path, obj in original.items():
            for call in obj._compiled_calls:
                if hasattr(obj, call):
                    assert getattr(copies[path], call) is getattr(obj, call), (name, path, call)


def _strided(matrix):
    spaced = np.zeros((matrix.shape[0], 2 * matrix.shape[1]))
    spaced[:, ::2] = matrix
    return spaced[:, ::2]


class _ViewsModel:
    """A deck model whose discretisation comes as strided views (a user's model may give
    any layout; a pickle makes a strided view contiguous, and keeps Fortran order)."""

    def __init__(self, model):
        self.model = model

    def discretize(self, dt):
        a_d, l_d = self.model.discretize(dt)
        return _strided(a_d), _strided(l_d)

    def stationary_covariance(self):
        return self.model.stationary_covariance()


def test_a_deck_filter_of_any_matrix_layout_unpickles_to_the_same_compiled_functions():
    predictor = ParticleDeckPredictor(_ViewsModel(DeckHeaveModel()), 0.05, 0.05, 50,
                                      np.random.default_rng(1))  # fmt: skip
    copy = pickle.loads(pickle.dumps(predictor))
    assert copy._update is predictor._update and copy._predict is predictor._predict
    # The Kalman filter calls its kernel through the dispatcher: contiguous matrices, so
    # that a pickle cannot change which compilation it calls.
    kalman = KalmanDeckPredictor(_ViewsModel(DeckHeaveModel()), 0.05, 0.05)
    assert kalman.a_d.flags.c_contiguous


class _Spy:
    """Counts the calls of a compiled entry and passes them on."""

    def __init__(self, call):
        self.call, self.count = call, 0

    def __call__(self, *args):
        self.count += 1
        return self.call(*args)


def test_the_loop_steps_through_the_compiled_entries():
    """Over 5 steps, each per-step entry is called (the loop does not go back to the
    dispatchers): the environment, the deck filter, the state sensors, the true air data,
    the plant, the limits and the CAPF or MPPI kernel."""
    for name in ("capf-improved", "mppi"):
        run = build_run(cl.ScenarioConfig(), 3, name)
        flight = Flight(run)
        spies = {
            "environment step": (run.environment, "_step"),
            "deck filter update": (run.predictor, "_step"),
            "deck filter prediction": (run.predictor, "_predict"),
            "state sensors": (run.sensors, "_measure"),
            "true air data": (flight, "_air_data"),
            "plant step": (flight, "_rk4"),
            "limits and violation": (flight, "_limit"),
            "kernel": (run.controller, "_kernel"),
        }
        for owner, attribute in spies.values():
            setattr(owner, attribute, _Spy(getattr(owner, attribute)))
        run.controller.reset(flight.applied.copy())
        for _ in range(5):
            flight.apply(*run.controller.step(flight.observe()))
        counts = {part: getattr(owner, attr).count for part, (owner, attr) in spies.items()}
        assert counts == dict.fromkeys(spies, 5), (name, counts)


def _not_on_a_deep_copy(self):
    raise AssertionError(f"a deep copy resolved the entry points of {type(self).__name__}")


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_flight_saved_part_way_flies_on_as_the_original(how, monkeypatch):
    """A flight saved after 30 steps (its run, controller, streams and log with it) and
    loaded again, or deep-copied, flies the next 40 steps to the same states, bit for
    bit; a deep copy shares the entry points instead of resolving them again."""
    for name in ("capf-improved", "mppi"):
        run = build_run(cl.ScenarioConfig(), 5, name)
        flight = Flight(run)
        run.controller.reset(flight.applied.copy())
        for _ in range(30):
            flight.apply(*run.controller.step(flight.observe()))
        if how == "pickle":
            copy = pickle.loads(pickle.dumps(flight))
        else:
            with monkeypatch.context() as patch:
                for owner in (Flight, type(run.environment), type(run.predictor),
                              type(run.controller)):  # fmt: skip
                    patch.setattr(owner, "_resolve_calls", _not_on_a_deep_copy)
                copy = deepcopy(flight)
            assert copy._rk4 is flight._rk4
            assert copy.run.environment._step is run.environment._step
            assert copy.run.controller._kernel is run.controller._kernel
        assert copy.run.controller is not run.controller
        for _ in range(40):
            flight.apply(*run.controller.step(flight.observe()))
            copy.apply(*copy.run.controller.step(copy.observe()))
            np.testing.assert_array_equal(copy.state, flight.state, err_msg=name)
        np.testing.assert_array_equal(copy.prediction, flight.prediction)
        assert copy.log.rows[-1][:20] == flight.log.rows[-1][:20]


def test_a_deck_filter_pickled_without_log_weights_goes_on_from_its_weights():
    """A particle deck filter pickled before it carried log-weights (its state without
    ``log_weights``) unpickles with them taken from its weights, and its next updates are
    the original's to round-off."""
    run = build_run(cl.ScenarioConfig(), 5, "capf-improved")
    predictor = run.predictor
    for offset in (0.01, -0.02, 0.01, 0.0, 0.02, -0.01):  # near the predicted heave
        predictor.update(float(predictor.predict(1)[1]) + offset)
        if np.ptp(predictor.weights) > 0.5 / predictor.weights.size:
            break  # unequal weights: what the state carries matters
    assert np.ptp(predictor.weights) > 0.5 / predictor.weights.size
    state = predictor.__getstate__()
    del state["log_weights"]
    old = pickle.loads(pickle.dumps(predictor))
    old.__dict__.clear()
    old.__setstate__(pickle.loads(pickle.dumps(state)))
    for offset in (0.02, None, -0.01, 0.03):
        z = None if offset is None else float(predictor.predict(1)[1]) + offset
        predictor.update(z)
        old.update(z)
        np.testing.assert_allclose(old.particles, predictor.particles, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(old.weights, predictor.weights, rtol=1e-10, atol=1e-300)
