"""The environment section of a scenario: wind (Table 1), air wake (Eq. 6), deck (Eqs. 3-4).

Each model converts itself, with ``spec()``, into the immutable record of
:mod:`carrier_landing.environment.spec` that the physical layer takes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from carrier_landing.config.base import Strict as _Strict
from carrier_landing.environment.wind import TURBULENCE_MODELS, WIND_SCALE_NAMES, get_wind_scale

if TYPE_CHECKING:
    from carrier_landing.environment.spec import (
        AirwakeSpec,
        DeckSpec,
        EnvironmentSpec,
        SeaDeckSpec,
        WindSpec,
    )

# Built from the one declaration in carrier_landing.environment.wind.
WindScaleName = Literal[WIND_SCALE_NAMES]
TurbulenceModel = Literal[TURBULENCE_MODELS]


class WindConfig(_Strict):
    """Steady wind and turbulence level (paper Table 1)."""

    scale: WindScaleName = Field("severe", description="wind scale of Table 1")
    steady_speed_mps: float | None = Field(
        None, ge=0.0, le=40.0, description="10 m wind speed; unset: drawn within the scale's range"
    )
    shear_exponent: float = Field(
        0.0, ge=0.0, le=0.5, description="power-law wind shear exponent (0: uniform wind)"
    )
    turbulence: TurbulenceModel = Field(
        "table1",
        description="Dryden W20 from the run's steady wind ('table1'), MIL-F-8785C "
        "15/30/45 kt ('mil'), or no turbulence ('off')",
    )

    def spec(self) -> WindSpec:
        """The physical layer's record of these settings (the scale resolved)."""
        from carrier_landing.environment.spec import WindSpec

        return WindSpec(
            get_wind_scale(self.scale), self.steady_speed_mps, self.shear_exponent, self.turbulence
        )


AirwakeModelName = Literal["legacy", "spec"]  # carrier_landing.environment.airwake.AIRWAKE_MODELS


class AirwakeConfig(_Strict):
    """MIL-F-8785C carrier air wake (paper Eq. 6)."""

    enabled: bool = True
    model: AirwakeModelName = Field(
        "legacy",
        description="'spec': MIL-F-8785C as written (periodic phase at the current range "
        "without the closing-speed factor, cut-offs at -2236/-2536 ft, fixed v4/w4 filters, "
        "digitised Figs. 12-13); 'legacy': the package's earlier reading and table",
    )
    modulated_input: bool = Field(
        False,
        description="multiply the random wake's white input by sin(10 pi t), as the spec "
        "prints it (halves its variance); off: unit white noise",
    )
    zone_length_m: float = Field(800.0, gt=0.0, le=3000.0)
    pitch_center_x_m: float = Field(
        0.0,
        ge=-500.0,
        le=500.0,
        description="x of the ship's pitch centre (ideal landing point: 0)",
    )
    ship_pitch_amplitude_deg: float = Field(0.5, ge=0.0, le=10.0)
    ship_pitch_frequency_radps: float = Field(0.6, gt=0.0, le=5.0)
    wind_over_deck_mps: float | None = Field(
        None, ge=0.0, le=40.0, description="unset: the steady wind (the ship holds station)"
    )
    steady: bool = True
    periodic: bool = True
    random: bool = True
    table_file: Path | None = Field(
        None, description="CSV of wake curves; unset: the package's table for the model"
    )

    def spec(self) -> AirwakeSpec:
        """The physical layer's record of these settings (SI, radians); the table is apart."""
        from carrier_landing.environment.spec import AirwakeSpec

        return AirwakeSpec(
            enabled=self.enabled,
            zone_length_m=self.zone_length_m,
            pitch_center_x_m=self.pitch_center_x_m,
            pitch_amplitude_rad=math.radians(self.ship_pitch_amplitude_deg),
            pitch_frequency_radps=self.ship_pitch_frequency_radps,
            wind_over_deck_mps=self.wind_over_deck_mps,
            steady=self.steady,
            periodic=self.periodic,
            random=self.random,
            model=self.model,
            modulated_input=self.modulated_input,
        )


# The spellings of carrier_landing.environment.deck.DECK_MODELS and
# carrier_landing.environment.sea_deck.SPECTRA (a test keeps them equal).
DeckModelName = Literal["paper", "sea"]
SpectrumName = Literal["pierson-moskowitz", "jonswap"]


class SeaDeckConfig(_Strict):
    """The ``sea`` deck: wave spectrum, ship and touchdown point (see docs/models.md)."""

    spectrum: SpectrumName = "pierson-moskowitz"
    jonswap_gamma: float = Field(3.3, ge=1.0, le=7.0, description="JONSWAP peak enhancement")
    peak_period_s: float | None = Field(
        None,
        ge=3.0,
        le=25.0,
        description="spectral peak period; unset: the sea-state table's for the wind scale "
        "(light and moderate 7.5 s, severe 9.7 s)",
    )
    ship_speed_mps: float = Field(
        0.0, ge=0.0, le=20.0, description="ship speed into head seas (0: holds station)"
    )
    ship_length_m: float = Field(320.0, ge=50.0, le=500.0, description="waterline length")
    draft_m: float = Field(11.0, ge=1.0, le=30.0)
    touchdown_lever_m: float = Field(
        110.0, ge=0.0, le=250.0, description="touchdown point's distance aft of the pitch centre"
    )
    num_components: int = Field(200, ge=8, le=4000, description="sinusoids in the synthesis")

    @model_validator(mode="after")
    def _lever_on_the_ship(self) -> SeaDeckConfig:
        if self.touchdown_lever_m > self.ship_length_m / 2.0:
            raise ValueError(
                f"touchdown_lever_m = {self.touchdown_lever_m:g} m lies beyond the stern: it "
                f"must be <= ship_length_m / 2 = {self.ship_length_m / 2.0:g} m"
            )
        return self

    def spec(self) -> SeaDeckSpec:
        from carrier_landing.environment.spec import SeaDeckSpec

        return SeaDeckSpec(
            self.peak_period_s,
            self.spectrum,
            self.jonswap_gamma,
            self.ship_speed_mps,
            self.ship_length_m,
            self.draft_m,
            self.touchdown_lever_m,
            self.num_components,
        )


class DeckConfig(_Strict):
    """The deck: the paper's heave filter (Eqs. 3-4) or a physical sea deck."""

    model: DeckModelName = Field(
        "paper",
        description="'paper': the Eq. (3) filter; 'sea': a wave spectrum through heave and "
        "pitch RAOs, moving the touchdown point",
    )
    gain: float = Field(0.6, gt=0.0, le=10.0)
    damping: float = Field(0.06, gt=0.0, le=10.0)
    stiffness: float = Field(0.36, gt=0.0, le=10.0)
    wave_height_m: float | None = Field(
        None,
        ge=0.0,
        le=20.0,
        description="paper: 4 sigma of the heave; sea: the significant wave height; unset: "
        "Table 1 for the scale",
    )
    sea: SeaDeckConfig = SeaDeckConfig()

    def spec(self) -> DeckSpec:
        """The physical layer's record of these settings."""
        from carrier_landing.environment.spec import DeckSpec

        return DeckSpec(
            self.gain, self.damping, self.stiffness, self.wave_height_m, self.model, self.sea.spec()
        )


class EnvironmentConfig(_Strict):
    """Wind, air wake and deck of a scenario."""

    wind: WindConfig = WindConfig()
    airwake: AirwakeConfig = AirwakeConfig()
    deck: DeckConfig = DeckConfig()

    def spec(self) -> EnvironmentSpec:
        """The settings :func:`~carrier_landing.environment.build.build_environment` takes.

        Loads the air-wake table (once per process and file, see
        :func:`~carrier_landing.environment.airwake.load_airwake_table`), so a missing or
        malformed table is a :class:`~carrier_landing.errors.ConfigError` here, at setup.
        """
        from carrier_landing.environment.airwake import (
            DEFAULT_TABLE,
            SPEC_TABLE,
            load_airwake_table,
        )
        from carrier_landing.environment.spec import EnvironmentSpec

        default = SPEC_TABLE if self.airwake.model == "spec" else DEFAULT_TABLE
        return EnvironmentSpec(
            self.wind.spec(),
            self.airwake.spec(),
            self.deck.spec(),
            load_airwake_table(self.airwake.table_file, default),
        )
