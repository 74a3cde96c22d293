"""The disturbed environment as one object: steady wind, turbulence, air wake, deck.

:class:`Environment` holds the per-run parameters and filter states and steps everything
with one Numba kernel (:func:`environment_step`). It is queried at the aircraft's position
and airspeed each control period, so the same object serves the disturbance command (along
the nominal approach) and the closed loop (along the flown path).

Axes and signs of the output (inertial, approach-aligned; the 3.5 deg path inclination is
neglected when the gusts, defined along the flight path by MIL-F-8785C, are applied):

* ``*_u``: along +x, towards the ship. A headwind is negative.
* ``*_v``: lateral, positive to starboard (reported only; the model is longitudinal).
* ``*_w``: vertical, positive **down** (MIL-F-8785C convention); a downdraft is positive.

The aircraft model takes ``wind_x = wind_u`` and ``wind_h = -wind_w``.
"""

from __future__ import annotations

import copy
from typing import NamedTuple

import numpy as np

from carrier_landing.compiled import CompiledCalls, entry_point
from carrier_landing.environment.airwake import (
    AirwakeParams,
    AirwakeTable,
    airwake_deterministic,
    random_wake_step,
)
from carrier_landing.environment.deck import deck_advance, deck_output
from carrier_landing.environment.dryden import (
    dryden_advance,
    dryden_output,
    low_altitude_scales,
    stationary_dryden_state,
)
from carrier_landing.environment.ship import ShipGeometry
from carrier_landing.environment.streams import RunStreams
from carrier_landing.kernel_cache import njit

COLUMNS = (
    "deck_heave_m",
    "deck_heave_rate_mps",
    "wind_u_mps",
    "wind_v_mps",
    "wind_w_mps",
    "steady_wind_u_mps",
    "turbulence_u_mps",
    "turbulence_v_mps",
    "turbulence_w_mps",
    "wake_steady_u_mps",
    "wake_steady_w_mps",
    "wake_periodic_u_mps",
    "wake_periodic_w_mps",
    "wake_random_u_mps",
    "wake_random_v_mps",
    "wake_random_w_mps",
    "deck_ramp_m",
    "deck_ramp_rate_mps",
)
NUM_COLUMNS = len(COLUMNS)
COL = {name: i for i, name in enumerate(COLUMNS)}
NOISE_BLOCK = 2048

# Layout of the filter state vector.
_DRYDEN = 0  # 5 states
_WAKE = 5  # 3 states (u, v, w), unit variance
_DECK = 8  # 2 slots (paper: z, z_dot; sea: the deck's step count)
STATE_SIZE = 10


class SteadyWindParams(NamedTuple):
    """Steady wind: 10 m speed (of the natural wind, above the sea), power-law shear
    exponent, the Dryden W20, and the ship: its speed into the wind (the air moves over the
    deck at the natural wind plus it) and its deck's height above the sea (turbulence and
    shear take the height above the sea)."""

    speed_10m_mps: float
    shear_exponent: float
    turbulence_w20_mps: float
    ship_speed_mps: float = 0.0
    deck_height_m: float = 0.0

    @property
    def over_deck_mps(self) -> float:
        """The steady wind over the deck at the 10 m speed: natural wind plus ship speed."""
        return self.speed_10m_mps + self.ship_speed_mps


@njit(cache=True, error_model="numpy")
def environment_step(
    wind,
    airwake,
    table,
    deck,
    state,
    x_m,
    h_m,
    airspeed,
    t,
    dt,
    turb_noise,
    wake_noise,
    deck_noise,
    out,
):
    """Write the disturbances at ``(x_m, h_m, t)`` into ``out`` and advance the filters.

    Args:
        wind: :class:`SteadyWindParams`.
        airwake: :class:`~carrier_landing.environment.airwake.AirwakeParams`.
        table: air-wake table as a ``(7, n)`` array.
        deck: :class:`~carrier_landing.environment.deck.DeckKernel` (paper or sea deck).
        state: filter states (length :data:`STATE_SIZE`), advanced in place.
        x_m, h_m, airspeed, t: aircraft position, airspeed (m/s) and time (s).
        dt: step to the next query, s.
        turb_noise, wake_noise, deck_noise: 5, 3 and ``deck.noise_width`` standard normals.
        out: length :data:`NUM_COLUMNS`, in the order of :data:`COLUMNS`.
    """
    # Steady wind over the deck (headwind along -x): the natural wind, with its power-law
    # profile above the sea when the exponent is non-zero, plus the ship's speed.
    height = h_m + wind.deck_height_m
    speed = wind.speed_10m_mps
    if wind.shear_exponent > 0.0:
        speed = speed * (max(height, 1.0) / 10.0) ** wind.shear_exponent
    steady_u = -(speed + wind.ship_speed_mps)

    # Free-air turbulence (Dryden), scales scheduled with the height above the sea.
    l_u, l_v, l_w, s_u, s_v, s_w = low_altitude_scales(height, wind.turbulence_w20_mps)
    turb = state[_DRYDEN : _DRYDEN + 5]
    tu, tv, tw = dryden_output(turb, s_u, s_v, s_w)

    # Air wake: steady, periodic and random parts.
    u2, w2, u3, w3, su4, sv4, sw4, tau_u4, tau_vw4, _active = airwake_deterministic(
        x_m, airspeed, t, airwake, table
    )
    u4 = su4 * state[_WAKE]
    v4 = sv4 * state[_WAKE + 1]
    w4 = sw4 * state[_WAKE + 2]

    out[0], out[1], out[16], out[17] = deck_output(deck, state[_DECK], state[_DECK + 1])
    out[2] = steady_u + tu + u2 + u3 + u4
    out[3] = tv + v4
    out[4] = tw + w2 + w3 + w4
    out[5] = steady_u
    out[6] = tu
    out[7] = tv
    out[8] = tw
    out[9] = u2
    out[10] = w2
    out[11] = u3
    out[12] = w3
    out[13] = u4
    out[14] = v4
    out[15] = w4

    # Advance every filter to the next query time.
    dryden_advance(turb, l_u, l_v, l_w, airspeed, dt, turb_noise)
    phi, g = random_wake_step(tau_u4, dt, t, airwake.modulated_input)
    state[_WAKE] = phi * state[_WAKE] + g * wake_noise[0]
    phi, g = random_wake_step(tau_vw4, dt, t, airwake.modulated_input)
    for i in range(1, 3):
        state[_WAKE + i] = phi * state[_WAKE + i] + g * wake_noise[i]
    state[_DECK], state[_DECK + 1] = deck_advance(deck, state[_DECK], state[_DECK + 1], deck_noise)


# The path kernel takes the step kernel's arguments (Numba kernels take no *args, so the
# list is written out twice; the step's body is called, not repeated).
@njit(cache=True, error_model="numpy")
def environment_path(
    wind,
    airwake,
    table,
    deck,
    state,
    x_m,
    h_m,
    airspeed,
    t0,
    dt,
    turb_noise,
    wake_noise,
    deck_noise,
    out,
):
    """:func:`environment_step` along a whole path (arrays of positions and airspeeds)."""
    for k in range(x_m.shape[0]):
        environment_step(
            wind,
            airwake,
            table,
            deck,
            state,
            x_m[k],
            h_m[k],
            airspeed[k],
            t0 + k * dt,
            dt,
            turb_noise[k],
            wake_noise[k],
            deck_noise[k],
            out[k],
        )


@njit(cache=True, error_model="numpy")
def _advance_deck(state, deck, noise, out):
    for k in range(noise.shape[0]):
        out[k] = deck_output(deck, state[_DECK], state[_DECK + 1])[0]
        state[_DECK], state[_DECK + 1] = deck_advance(
            deck, state[_DECK], state[_DECK + 1], noise[k]
        )


class _NoiseStream:
    """Standard normals drawn in blocks; row ``k`` is the same whatever the block size.

    A deep copy shares the rows drawn so far (a block is never written once drawn) and
    keeps its generator's state, from which it builds a generator of its own only when it
    must draw (the truth preview copies the environment at every step and rarely draws)."""

    def __init__(self, rng: np.random.Generator, width: int):
        self._rng: np.random.Generator | None = rng
        self._rng_state: tuple[type, dict] | None = None
        self._width = width
        self._buffer = np.empty((0, width))
        self._pos = 0

    def __deepcopy__(self, memo: dict) -> _NoiseStream:
        new = _NoiseStream.__new__(_NoiseStream)
        new._rng = None
        if self._rng is not None:
            bits = self._rng.bit_generator
            new._rng_state = (type(bits), bits.state)
        else:
            new._rng_state = self._rng_state
        new._width, new._buffer, new._pos = self._width, self._buffer, self._pos
        return new

    def _generator(self) -> np.random.Generator:
        if self._rng is None:
            kind, state = self._rng_state
            bits = kind()
            bits.state = state
            self._rng, self._rng_state = np.random.Generator(bits), None
        return self._rng

    def take(self, n: int) -> np.ndarray:
        available = self._buffer.shape[0] - self._pos
        if available < n:
            fresh = self._generator().standard_normal(
                (max(NOISE_BLOCK, n - available), self._width)
            )
            self._buffer = np.concatenate([self._buffer[self._pos :], fresh])
            self._pos = 0
        rows = self._buffer[self._pos : self._pos + n]
        self._pos += n
        return rows

    def take_row(self) -> np.ndarray:
        """The next row: ``take(1)[0]``."""
        if self._pos >= self._buffer.shape[0]:
            return self.take(1)[0]
        row = self._buffer[self._pos]
        self._pos += 1
        return row


class Environment(CompiledCalls):
    """Steady wind, Dryden turbulence, carrier air wake and deck heave of one run.

    Build it with :func:`carrier_landing.environment.build_environment` (which draws the
    steady wind and wake phase from the run's streams); query it with :meth:`step`.
    """

    _compiled_calls = ("_step",)

    def __init__(
        self,
        wind: SteadyWindParams,
        airwake: AirwakeParams,
        table: AirwakeTable,
        deck,
        dt: float,
        streams: RunStreams,
        ship: ShipGeometry = ShipGeometry(),
    ):
        self.wind = wind
        self.ship = ship
        self.airwake = airwake
        self.table = table
        self.deck = deck
        self.dt = float(dt)
        self._table = table.as_array()
        self._state = np.zeros(STATE_SIZE)
        self._state[_DRYDEN : _DRYDEN + 5] = stationary_dryden_state(streams.turbulence)
        self._state[_WAKE : _WAKE + 3] = streams.airwake.standard_normal(3)
        self._deck_kernel, self._state[_DECK : _DECK + 2] = deck.sampler(self.dt, streams.deck)
        self._turb = _NoiseStream(streams.turbulence, 5)
        self._wake = _NoiseStream(streams.airwake, 3)
        self._deck = _NoiseStream(streams.deck, self._deck_kernel.noise_width)
        self._out = np.zeros(NUM_COLUMNS)
        self.step_index = 0
        self._resolve_calls()

    def _resolve_calls(self) -> None:
        """environment_step for this run's types, called without the dispatcher's type
        resolution of its NamedTuple arguments: compiled.entry_point."""
        self._step = entry_point(
            environment_step, self.wind, self.airwake, self._table, self._deck_kernel,
            self._state, 0.0, 0.0, 0.0, 0.0, self.dt, np.zeros(5), np.zeros(3),
            np.zeros(self._deck_kernel.noise_width), self._out,
        )  # fmt: skip

    def __deepcopy__(self, memo: dict) -> Environment:
        """A copy that steps on its own: its filter states and noise streams copied, the
        parameters, tables and compiled calls (never written) shared."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)  # copy.copy would resolve the calls again
        memo[id(self)] = new
        new._state = self._state.copy()
        new._out = self._out.copy()
        streams = (self._turb, self._wake, self._deck)
        new._turb, new._wake, new._deck = (copy.deepcopy(s, memo) for s in streams)
        return new

    @property
    def time_s(self) -> float:
        return self.step_index * self.dt

    def step(self, x_m: float, h_m: float, airspeed_mps: float) -> np.ndarray:
        """Disturbances at the current time and position; then advance one ``dt``.

        Returns a view of an internal array (columns :data:`COLUMNS`); copy it to keep it.
        """
        self._step(
            self.wind,
            self.airwake,
            self._table,
            self._deck_kernel,
            self._state,
            float(x_m),
            float(h_m),
            float(airspeed_mps),
            self.time_s,
            self.dt,
            self._turb.take_row(),
            self._wake.take_row(),
            self._deck.take_row(),
            self._out,
        )
        self.step_index += 1
        return self._out

    def advance_deck(self, num_steps: int) -> np.ndarray:
        """Advance only the deck by ``num_steps`` periods and return its heave at each.

        Used for the deck observations a predictor receives before the approach starts
        (the ship is watched long before the aircraft is on the glide slope). The deck
        state stays stationary-distributed; wind and wake are untouched.
        """
        out = np.empty(num_steps)
        if num_steps > 0:
            noise = np.ascontiguousarray(self._deck.take(num_steps))
            _advance_deck(self._state, self._deck_kernel, noise, out)
        return out

    def sample_path(self, x_m: np.ndarray, h_m: np.ndarray, airspeed_mps: np.ndarray) -> np.ndarray:
        """Disturbances along a path of ``n`` points, one ``dt`` apart: ``(n, NUM_COLUMNS)``."""
        x_m = np.ascontiguousarray(x_m, dtype=float)
        n = x_m.shape[0]
        h_m = np.ascontiguousarray(np.broadcast_to(h_m, (n,)), dtype=float)
        airspeed_mps = np.ascontiguousarray(np.broadcast_to(airspeed_mps, (n,)), dtype=float)
        out = np.empty((n, NUM_COLUMNS))
        environment_path(
            self.wind,
            self.airwake,
            self._table,
            self._deck_kernel,
            self._state,
            x_m,
            h_m,
            airspeed_mps,
            self.time_s,
            self.dt,
            self._turb.take(n),
            self._wake.take(n),
            self._deck.take(n),
            out,
        )
        self.step_index += n
        return out
