"""The ``[road]`` table: the paper's polyharmonic road (Demić eqs. 6–8), an ISO 8608 class
road, or an explicit harmonic table; the two wheel tracks and the seed of the phases.

>>> IsoRoad(road_class="D", speed="90 km/h").speed
25.0
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    model_validator,
)

from ...errors import InputError
from .fields import (
    FREQ_MAX,
    LENGTH_MAX,
    M2,
    MAX_HARMONICS,
    MPS,
    SEED_MAX,
    SPEED_MAX,
    SPEED_MIN,
    Count,
    Hertz,
    M2PerS,
    Meter,
    Q,
    Ratio,
    _Model,
)

__all__ = [
    "CrgRoad",
    "EventSpec",
    "IsoRoad",
    "PaperRoad",
    "ProfileRoad",
    "Road",
    "TableRoad",
]

_ASSUMED = "assumption (not given by the paper)"


_CALIBRATED = "calibration: chosen to bring the simulated Table 3 to the paper's order"


_TRACKS_SRC = (
    "independent (ISO 8608 gives no cross-spectrum; measured left/right coherence "
    "is small at wheel-hop wavelengths, docs/model.md)"
)


def _tracks_field() -> Any:
    return Field(
        "independent",
        description="right track: another realisation of the same spectrum on interleaved "
        "lines (independent within one record), identical to the left, or partially coherent "
        "(isotropic surface, Dodds & Robson 1973)",
        json_schema_extra={"unit": "", "source": _TRACKS_SRC},
    )


class EventSpec(_Model):
    """One road event (``docs/model.md``): a step, half-round, pothole or speed hump."""

    kind: Literal["step", "half-round", "pothole", "hump"] = Field(
        description="shape of the event", json_schema_extra={"unit": ""}
    )
    at: Meter = Q(
        "m",
        10.0,
        "assumption",
        "distance of its start ahead of the front axle at t = 0 (in a drive: along the road "
        "from the drive's start, met where the cycle's distance reaches it)",
        ge=0,
        le=1e7,
    )
    height: Meter | None = Q(
        "m",
        None,
        "step 0.05 m, half-round radius 0.05 m, pothole depth 0.05 m, hump 0.075 m "
        "(assumption; a hump: 75–100 mm, UK Watts-profile practice)",
        "a step's rise (negative: a drop), a half-round's radius, a pothole's depth, a "
        "hump's height",
        ge=-1.0,
        le=1.0,
    )
    length: Meter | None = Q(
        "m",
        None,
        "pothole 0.5 m (assumption), hump 3.7 m (UK Watts-profile practice)",
        "a pothole's or hump's length along the road",
        gt=0,
        le=100.0,
    )
    track: Literal["both", "left", "right"] = Field(
        "both", description="the tracks it lies on", json_schema_extra={"unit": ""}
    )

    @model_validator(mode="after")
    def _fits(self) -> EventSpec:
        if self.height is not None and self.kind != "step" and not self.height > 0:
            raise InputError(
                "road.events.height",
                self.height,
                f"> 0 m for a {self.kind}",
                "give the depth of a pothole as a positive number",
            )
        if self.length is not None and self.kind in ("step", "half-round"):
            raise InputError(
                "road.events.length",
                self.length,
                f"not given for a {self.kind}",
                "a half-round's length is twice its radius (height)",
            )
        return self

    @property
    def resolved_height(self) -> float:
        """The height with its default."""
        return self.height if self.height is not None else (0.075 if self.kind == "hump" else 0.05)

    @property
    def resolved_length(self) -> float:
        """The length with its default (0 where there is none)."""
        if self.length is not None:
            return self.length
        return {"pothole": 0.5, "hump": 3.7}.get(self.kind, 0.0)


class _Envelope(_Model):
    events: list[EventSpec] = Field(
        default_factory=list,
        max_length=10_000,
        description="single events on the road: [{kind, at, height, length, track}]",
        json_schema_extra={"unit": "", "source": "none (no events)"},
    )
    envelope: Literal["none", "moving-average"] = Field(
        "moving-average",
        description="tyre enveloping of short wavelengths of a profile and of events: none, "
        "or a moving average of envelope_length (a spectral road's band limit stands for it)",
        json_schema_extra={"unit": "", "source": "ASTM E1926 (the IRI's 250 mm average)"},
    )
    envelope_length: Meter = Q(
        "m", 0.25, "ASTM E1926", "length of the moving average", gt=0, le=LENGTH_MAX
    )


class _RandomRoad(_Envelope):
    tracks: Literal["independent", "identical", "coherent"] = _tracks_field()
    seed: Count = Field(
        1,
        ge=0,
        le=SEED_MAX,
        description="seed of the random phases ε_k = 2π(rnd − 0.5)",
        json_schema_extra={"unit": "", "source": "assumption (phases, eq. 8)"},
    )
    amplitudes: Literal["fixed", "rayleigh"] = Field(
        "fixed",
        description="line amplitudes: those of the road law (only the phases random), or "
        "times Rayleigh factors with E[R²] = 1 (a Gaussian realisation)",
        json_schema_extra={
            "unit": "",
            "source": "the paper's eqs. 6–8 (fixed amplitudes); rayleigh: Shinozuka & "
            "Deodatis 1991",
        },
    )
    track_width: Meter | None = Q(
        "m",
        None,
        "the vehicle's front track (a full car); required otherwise",
        "distance between the wheel tracks, for tracks = 'coherent'",
        gt=0,
        le=LENGTH_MAX,
    )


class PaperRoad(_RandomRoad):
    """The paper's polyharmonic road, eqs. 6–8: ``A(f) = (A0 + B0 f)/v``."""

    kind: Literal["paper"] = "paper"
    speed: MPS = Q("m/s", 20.0, _ASSUMED, "vehicle speed v", ge=SPEED_MIN, le=SPEED_MAX)
    A0: M2PerS = Q("m²/s", 2e-2, _CALIBRATED, "amplitude law constant", ge=0, le=10.0)
    B0: M2 = Q("m²", 4e-5, _CALIBRATED, "amplitude law slope", ge=0, le=1.0)
    harmonics: Count = Field(
        83,
        ge=1,
        le=MAX_HARMONICS,
        description="number of road harmonics N",
        json_schema_extra={"unit": "", "source": "paper §1.4"},
    )
    f_min: Hertz = Q("Hz", 0.05, "paper §1.4", "lowest harmonic", gt=0, le=FREQ_MAX)
    f_max: Hertz = Q("Hz", 500.0, "paper §1.4", "highest harmonic", gt=0, le=FREQ_MAX)
    spacing: Literal["linear", "log"] = Field(
        "linear",
        description="spacing of the harmonic frequencies",
        json_schema_extra={"unit": "", "source": _ASSUMED},
    )


class IsoRoad(_RandomRoad):
    """ISO 8608 class road (beyond the paper)."""

    kind: Literal["iso8608"] = "iso8608"
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field(
        "C", description="ISO 8608 class", json_schema_extra={"source": "assumption"}
    )
    speed: MPS = Q("m/s", 20.0, "assumption", "vehicle speed", ge=SPEED_MIN, le=SPEED_MAX)
    harmonics: Count = Field(
        200,
        ge=1,
        le=MAX_HARMONICS,
        description="number of harmonics",
        json_schema_extra={"source": "assumption (200 log-spaced bands, 0.3 % of the variance)"},
    )
    f_min: Hertz = Q("Hz", 0.5, "assumption", "lowest harmonic", gt=0, le=FREQ_MAX)
    f_max: Hertz = Q(
        "Hz",
        50.0,
        "assumption: a tyre's contact patch filters shorter waves",
        "highest harmonic",
        gt=0,
        le=FREQ_MAX,
    )
    spacing: Literal["linear", "log"] = Field(
        "log",
        description="frequency spacing",
        json_schema_extra={"source": "assumption (a 1/f² PSD is resolved evenly in log f)"},
    )
    waviness: Ratio = Q("-", 2.0, "ISO 8608", "PSD exponent w", gt=0, le=10.0)


class TableRoad(_Envelope):
    """An explicit harmonic table: ``q0 = Σ a_k sin(2π f_k t + φ_k)`` on both tracks."""

    kind: Literal["table"] = "table"
    frequencies: list[Annotated[Hertz, Field(ge=0, le=FREQ_MAX)]] = Field(
        description="[Hz]",
        min_length=1,
        max_length=MAX_HARMONICS,
        json_schema_extra={"unit": "Hz"},
    )
    amplitudes: list[Annotated[Meter, Field(ge=-10.0, le=10.0)]] = Field(
        description="[m]",
        min_length=1,
        max_length=MAX_HARMONICS,
        json_schema_extra={"unit": "m"},
    )
    phases: list[Annotated[float, Field(ge=-1e6, le=1e6)]] = Field(
        description="[rad]",
        min_length=1,
        max_length=MAX_HARMONICS,
        json_schema_extra={"unit": "rad"},
    )
    speed: MPS = Q(
        "m/s",
        20.0,
        "assumption (only delays the rear wheels)",
        "vehicle speed",
        ge=SPEED_MIN,
        le=SPEED_MAX,
    )
    tracks: Literal["identical"] = Field(
        "identical",
        description="both tracks are the table",
        json_schema_extra={"source": "a table is one profile"},
    )

    @model_validator(mode="after")
    def _same_lengths(self) -> TableRoad:
        for name in ("amplitudes", "phases"):
            n, nf = len(getattr(self, name)), len(self.frequencies)
            if n != nf:
                raise InputError(f"road.{name}", f"{n} values", f"one per frequency ({nf})")
        return self


class _MeasuredRoad(_Envelope):
    """What a road read from a file has: the speed it is driven at, the trend removed and the
    gaps filled."""

    file: str = Field(
        min_length=1,
        max_length=4096,
        description="path of the file (a profile CSV or a .crg file; relative to the working "
        "folder)",
        json_schema_extra={"unit": ""},
    )
    speed: MPS = Q("m/s", 20.0, "assumption", "vehicle speed", ge=SPEED_MIN, le=SPEED_MAX)
    detrend: Literal["none", "mean", "linear"] = Field(
        "linear",
        description="removed from each track before the run: nothing, its mean, or its "
        "least-squares line (a grade; of a CRG file, its reference line's grade)",
        json_schema_extra={
            "unit": "",
            "source": "assumption: a constant grade is not vibration (ISO 8608 describes "
            "the profile about its trend)",
        },
    )
    max_gap: Meter = Q(
        "m",
        0.5,
        "assumption: two tyre contact lengths",
        "longest run of missing values interpolated linearly",
        ge=0,
        le=1e4,
    )


class ProfileRoad(_MeasuredRoad):
    """A road sampled in distance, read from a CSV file (distance_m, left_m[, right_m]):
    measured, or exported by ``ridetherm road``."""

    kind: Literal["profile"] = "profile"


class CrgRoad(_MeasuredRoad):
    """A road surface in an OpenCRG file (ASAM OpenCRG; LRFI, LDFI, KRBI or KDBI): the two
    tracks read at ``lateral_offset ± track_width/2`` across its reference line."""

    kind: Literal["crg"] = "crg"
    track_width: Meter | None = Q(
        "m",
        None,
        "the vehicle's front track (a full car); required otherwise",
        "distance between the wheel tracks",
        gt=0,
        le=LENGTH_MAX,
    )
    lateral_offset: Meter = Q(
        "m",
        0.0,
        "assumption: the vehicle centred on the reference line",
        "the vehicle's centre line across the road, positive to the left (OpenCRG's v)",
        ge=-LENGTH_MAX,
        le=LENGTH_MAX,
    )


Road = Annotated[
    PaperRoad | IsoRoad | TableRoad | ProfileRoad | CrgRoad, Field(discriminator="kind")
]
