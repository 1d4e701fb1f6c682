"""Scenario schema: vehicle, road, powertrain, solver, analysis — validated once, then frozen.

A scenario is written as TOML (``docs/scenario-format.md``, ready files in ``scenarios/``) or
built in Python. Every field has a unit, an allowed range and the source of its default;
unknown keys, NaN and infinities are refused; strings with units ("80 kg", "1 ms", "72 km/h")
are converted to the field's SI unit here, at the boundary. An optional ``[sources]`` table
names where the file's own values come from (``"vehicle.body_mass" = "kerb mass, maker's
data"``); reports show it beside each value.

>>> s = paper_scenario("ice")
>>> s.solver.dt
0.001
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from ..errors import InputError
from ..excitation.harmonic import HarmonicSeries
from ..excitation.powertrain import em_force, ice_force
from ..excitation.road import iso8608_road, paper_road, track_phases, wheel_inputs
from ..model import builders
from ..model.builders import Mount, Part
from ..model.laws import DamperLaw, SpringLaw
from ..model.presets import MASSES, TABLE2, paper_vehicle
from ..model.vehicle import Dof, Element, ForceInput, RoadContact, Vehicle
from ..solve.engine import Case, Solver
from .drive_spec import DriveSpec, drive_sections
from .units import to_si

__all__ = [
    "Scenario",
    "analysis_settings",
    "build",
    "dump_scenario",
    "load_scenario",
    "paper_scenario",
    "parse_scenario",
    "schema_markdown",
    "sourced_fields",
]


# --- fields ---------------------------------------------------------------------------------


def Q(unit: str, default: Any, source: str, desc: str, **constraints: Any) -> Any:
    """A field in ``unit`` that also accepts strings with units; documents its source."""
    return Field(
        default, description=desc, json_schema_extra={"unit": unit, "source": source}, **constraints
    )


def _units(unit: str):
    def conv(v: Any, info: Any) -> Any:
        if isinstance(v, bool):  # TOML true/false is not a number
            raise InputError(info.field_name, v, f"a number in {unit}", "write a number")
        return to_si(v, unit, info.field_name)

    return BeforeValidator(conv)


Kg = Annotated[float, _units("kg")]
KgM2 = Annotated[float, _units("kg m²")]
Meter = Annotated[float, _units("m")]
Second = Annotated[float, _units("s")]
Hertz = Annotated[float, _units("Hz")]
MPS = Annotated[float, _units("m/s")]
RPM = Annotated[float, _units("rpm")]
Watt = Annotated[float, _units("W")]
NperM = Annotated[float, _units("N/m")]
NperM2 = Annotated[float, _units("N/m²")]
NperM3 = Annotated[float, _units("N/m³")]
NsPerM = Annotated[float, _units("N s/m")]
Ns2PerM2 = Annotated[float, _units("N s²/m²")]
M2PerS = Annotated[float, _units("m²/s")]
M2 = Annotated[float, _units("m²")]
Ratio = Annotated[float, _units("-")]
Radian = Annotated[float, _units("rad")]
#: An integer written as an integer (``true`` or ``2.5`` are refused, not converted).
Count = Annotated[int, Field(strict=True)]

# Validity limits of the tool (assumption): far outside what a car's parts can be, and inside
# them the arithmetic of every run stays finite. A value outside is refused at the boundary
# with the range in the message.
MASS_MIN, MASS_MAX = 1e-3, 1e6  # [kg]
INERTIA_MIN, INERTIA_MAX = 1e-3, 1e7  # [kg m²]
LENGTH_MAX = 50.0  # [m] lever arms, wheelbase, track
SPRING_MAX = 1e12  # |stiffness coefficient| [N/m^p]
DAMPER_MAX = 1e9  # damping coefficient [N s^p/m^p]
SPEED_MIN, SPEED_MAX = 0.1, 1e3  # [m/s]; the road laws divide by v
FREQ_MAX = 1e6  # [Hz]
RPM_MAX = 1e5  # [rpm]
DT_MIN = 1e-9  # [s]
#: Most harmonics of a road or a table: more makes no physical sense for a vertical model and
#: would only cost memory (the synthesis keeps a block of samples per harmonic).
MAX_HARMONICS = 20_000
#: Most coefficients of one spring or damper law (D … D⁸).
MAX_DEGREE = 8
#: Most DOFs and elements of a general vehicle (a full car has 8–10 DOFs, 11–14 elements).
MAX_DOFS, MAX_ELEMENTS = 64, 128


class _Model(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, validate_default=True
    )


_SPRING_UNITS = ("N/m", "N/m²", "N/m³", "N/m⁴", "N/m⁵")
_DAMPER_UNITS = ("N s/m", "N s²/m²", "N s³/m³")


def _law_values(v: Any, info: Any, units: Sequence[str], lo: float, hi: float) -> Any:
    """A law's coefficients: item p in the unit of power p + 1 (a string with a unit or a
    number), within [lo, hi], at most MAX_DEGREE of them."""
    if not isinstance(v, list | tuple):
        raise InputError(
            info.field_name,
            v,
            "a list of coefficients, e.g. [2e5] or ['200 kN/m']",
            "write the coefficients in brackets",
        )
    if not 1 <= len(v) <= MAX_DEGREE:
        raise InputError(
            info.field_name, f"{len(v)} coefficients", f"1 to {MAX_DEGREE} coefficients (D, D², …)"
        )
    out = []
    for p, x in enumerate(v):
        name = f"{info.field_name}[{p}]"
        unit = units[p] if p < len(units) else "-"
        if isinstance(x, bool):
            raise InputError(name, x, f"a number in {unit}")
        x = to_si(x, unit, name) if isinstance(x, str) else x
        if not isinstance(x, int | float) or not math.isfinite(x):
            raise InputError(name, x, f"a finite number in {unit}")
        if not lo <= x <= hi:
            raise InputError(
                name,
                x,
                f"between {lo:g} and {hi:g} {unit}",
                "a real spring or damper lies far inside this range",
            )
        out.append(float(x))
    return out


def _spring_list(v: Any, info: Any) -> Any:
    return _law_values(v, info, _SPRING_UNITS, -SPRING_MAX, SPRING_MAX)


def _damper_list(v: Any, info: Any) -> Any:
    # never negative: a negative damper would generate energy (eq. 9 must stay ≥ 0)
    return _law_values(v, info, _DAMPER_UNITS, 0.0, DAMPER_MAX)


SpringList = Annotated[list[float], BeforeValidator(_spring_list)]
DamperList = Annotated[list[float], BeforeValidator(_damper_list)]


def _law_field(desc: str, default: list[float] | None, source: str, spring: bool) -> Any:
    unit = "N/m, N/m², N/m³, …" if spring else "N s/m, N s²/m², …"
    if default is None:
        return Field(description=desc, json_schema_extra={"unit": unit})
    return Field(
        default_factory=lambda d=list(default): list(d),
        description=desc,
        json_schema_extra={"unit": unit, "source": source},
    )


class LawSpec(_Model):
    """The spring and damper of one element: ``F = Σ k_p D^p + Σ c_p Ḋ|Ḋ|^(p-1)``."""

    spring: SpringList = _law_field("spring coefficients of D, D², D³, …", None, "", True)
    damper: DamperList = _law_field("damper coefficients of Ḋ, Ḋ|Ḋ|, …", None, "", False)

    def part(self, name: str, kind: str) -> Part:
        return Part(name, SpringLaw(tuple(self.spring)), DamperLaw(tuple(self.damper)), kind)


# --- vehicle: the paper's chain ---------------------------------------------------------------


def _T2(name: str, unit: str, desc: str, damper: bool = False) -> Any:
    lo = 0 if damper else -SPRING_MAX
    hi = DAMPER_MAX if damper else SPRING_MAX
    return Q(unit, TABLE2[name].value, "paper Table 2", desc, ge=lo, le=hi)


class PaperVehicle(_Model):
    """The paper's three-mass vehicle in its own notation (Demić eqs. 1–3, Tables 1–2)."""

    kind: Literal["paper"] = "paper"
    m1: Kg = Q(
        "kg", MASSES["ice"][0], "paper Table 1 (ICE)", "unsprung mass", ge=MASS_MIN, le=MASS_MAX
    )
    m2: Kg = Q(
        "kg", MASSES["ice"][1], "paper Table 1 (ICE)", "sprung mass", ge=MASS_MIN, le=MASS_MAX
    )
    m3: Kg = Q(
        "kg", MASSES["ice"][2], "paper Table 1 (ICE)", "powertrain mass", ge=MASS_MIN, le=MASS_MAX
    )
    x1: NperM = _T2("x1", "N/m", "tyre stiffness, linear")
    x2: NperM2 = _T2("x2", "N/m²", "tyre stiffness, quadratic")
    x3: NperM3 = _T2("x3", "N/m³", "tyre stiffness, cubic")
    x4: NperM = _T2("x4", "N/m", "suspension stiffness, linear")
    x5: NperM3 = _T2("x5", "N/m³", "suspension stiffness, cubic")
    x6: NperM = _T2("x6", "N/m", "mount stiffness, linear")
    x7: NperM3 = _T2("x7", "N/m³", "mount stiffness, cubic")
    x8: NsPerM = _T2("x8", "N s/m", "tyre damping, linear", True)
    x9: NsPerM = _T2("x9", "N s/m", "suspension damping, linear", True)
    x10: Ns2PerM2 = _T2("x10", "N s²/m²", "suspension damping, quadratic-sign", True)
    x11: NsPerM = _T2("x11", "N s/m", "mount damping, linear", True)
    x12: Ns2PerM2 = _T2("x12", "N s²/m²", "mount damping, quadratic-sign", True)
    force_law: Literal["corrected", "as-printed"] = Field(
        "corrected",
        description="eq. 2 as corrected by Table 2's units, or as printed",
        json_schema_extra={"unit": "", "source": "docs/model.md (the correction of eq. 2)"},
    )

    def build(self) -> Vehicle:
        x = {f"x{i}": getattr(self, f"x{i}") for i in range(1, 13)}
        return paper_vehicle((self.m1, self.m2, self.m3), x, self.force_law)


# --- vehicle: any chain -----------------------------------------------------------------------

_NAME = r"^[A-Za-z][A-Za-z0-9_-]{0,31}$"


class ElementSpec(LawSpec):
    """One element of a general chain."""

    name: str = Field(pattern=_NAME, description="label, e.g. 'tyre' (unique)")


class ChainVehicle(_Model):
    """Any number of masses from the road up, element i below mass i (Demić eqs. 1–3)."""

    kind: Literal["chain"] = "chain"
    masses: list[Annotated[Kg, Field(ge=MASS_MIN, le=MASS_MAX)]] = Field(
        min_length=1,
        max_length=MAX_DOFS,
        description="[kg], from the road up",
        json_schema_extra={"unit": "kg"},
    )
    mass_names: list[Annotated[str, Field(pattern=_NAME)]] = Field(
        default_factory=list, max_length=MAX_DOFS, description="labels of the masses"
    )
    elements: list[ElementSpec] = Field(min_length=1, max_length=MAX_DOFS)
    forced: Count = Field(
        -1, description="mass index carrying the powertrain force (default: the top mass)"
    )

    def build(self) -> Vehicle:
        kinds = {"tyre": "tyre", "suspension": "suspension", "mount": "mount", "seat": "seat"}
        parts = [
            e.part(e.name, kinds.get(e.name, "tyre" if i == 0 else "other"))
            for i, e in enumerate(self.elements)
        ]
        return builders.chain(self.masses, parts, self.mass_names, self.forced)


# --- vehicle: quarter, half, full car (defaults: a mid-size passenger car) -----------------------

# A mid-size (C/D segment) car at design load, ICE: body, inertias, geometry from a VW Passat B8
# 2.0 TDI (kerb 1475 kg, wheelbase 2.791 m, tracks 1.584/1.568 m, maker's data) plus 175 kg of
# occupants and luggage; derived values as docs/model.md explains.
_CAR = "mid-size car preset"
_SRC = {
    "body_mass": f"{_CAR}: 1650 kg at design load (VW Passat B8 2.0 TDI kerb 1475 kg + 175 kg) "
    "less wheels and powertrain (derived)",
    "pitch_inertia": f"{_CAR}: estimate, body dynamic index ≈ 0.9 (Olley; Gillespie, "
    "Fundamentals of Vehicle Dynamics, 1992, ch. 5)",
    "roll_inertia": f"{_CAR}: estimate, roll radius of gyration ≈ 0.61 m (NHTSA measured "
    "inertias, Heydinger et al., SAE 1999-01-1336)",
    "a": f"{_CAR}: derived from wheelbase 2.791 m (maker's data) and 59 % front axle load "
    "(estimate for a front-drive car)",
    "b": f"{_CAR}: derived from wheelbase 2.791 m and 59 % front axle load",
    "track": f"{_CAR}: maker's data (VW Passat B8)",
    "unsprung": f"{_CAR}: estimate (wheel, tyre, hub, brake and a share of the links)",
    "tyre": f"{_CAR}: estimate, stiffness of a 215/55 R17 tyre at 2.3 bar (180–250 kN/m; "
    "MF-Tyre default example 200 kN/m), damping 200 N s/m (published 50–500 N s/m)",
    "suspension": f"{_CAR}: derived, wheel rate for body ride 1.20 / 1.35 Hz front / rear and a "
    "linear damper for ζ = 0.30 of the body mode (Gillespie 1992, ch. 5: 1.0–1.5 Hz, "
    "ζ = 0.2–0.4)",
    "pt_mass": f"{_CAR}: estimate, 2.0 L four with gearbox 180–230 kg (paper §2: 0.3–0.6 kW/kg)",
    "mounts": f"{_CAR}: derived, the load mounts lumped into one on the centre line at the "
    "engine, 0.10 m ahead of the front axle: fixed-base bounce 8 Hz (505 kN/m), loss factor 0.4 "
    "(estimate); the powertrain only heaves, so mounts apart would add an artificial roll and "
    "pitch stiffness to the body",
}


class AxleSpec(_Model):
    """One corner of an axle: wheel mass, tyre, suspension (at the wheel), and the track."""

    unsprung: Kg = Q("kg", 45.0, _SRC["unsprung"], "mass of one wheel", ge=MASS_MIN, le=MASS_MAX)
    track: Meter = Q("m", 1.584, _SRC["track"], "track width (full car)", gt=0, le=LENGTH_MAX)
    tyre: LawSpec = Field(
        default_factory=lambda: LawSpec(spring=[220e3], damper=[200.0]),
        description="tyre of one corner",
        json_schema_extra={"source": _SRC["tyre"]},
    )
    suspension: LawSpec = Field(
        default_factory=lambda: LawSpec(spring=[28.3e3], damper=[2000.0]),
        description="spring and damper of one corner, at the wheel",
        json_schema_extra={"source": _SRC["suspension"]},
    )


def _rear() -> AxleSpec:
    return AxleSpec(
        unsprung=38.0,
        track=1.568,
        tyre=LawSpec(spring=[220e3], damper=[200.0]),
        suspension=LawSpec(spring=[24.0e3], damper=[1530.0]),
    )


class MountSpec(LawSpec):
    """A powertrain mount: where it sits on the body, and its laws."""

    x: Meter = Q(
        "m",
        1.42,
        _SRC["mounts"],
        "forward of the body's centre of gravity",
        ge=-LENGTH_MAX,
        le=LENGTH_MAX,
    )
    y: Meter = Q(
        "m",
        0.0,
        "assumption: on the centre line",
        "to the left of the centre line",
        ge=-LENGTH_MAX,
        le=LENGTH_MAX,
    )


class PowertrainMass(_Model):
    """The powertrain as a mass on its mounts (it carries the powertrain force)."""

    mass: Kg = Q("kg", 200.0, _SRC["pt_mass"], "powertrain mass", ge=MASS_MIN, le=MASS_MAX)
    mounts: list[MountSpec] = Field(
        default_factory=lambda: [MountSpec(x=1.42, y=0.0, spring=[505e3], damper=[4020.0])],
        min_length=1,
        max_length=16,
        json_schema_extra={"source": _SRC["mounts"]},
    )


class SeatSpec(LawSpec):
    """A seat with its occupant on the body (default 4 Hz, ζ = 0.3)."""

    mass: Kg = Q(
        "kg",
        60.0,
        "estimate: seat frame share + 0.75 of a 75 kg occupant (Wei & "
        "Griffin, J. Sound Vib. 212 (1998) 855)",
        "moving mass",
        ge=MASS_MIN,
        le=MASS_MAX,
    )
    x: Meter = Q(
        "m",
        0.4,
        "estimate: driver's seat",
        "forward of the body's centre of gravity",
        ge=-LENGTH_MAX,
        le=LENGTH_MAX,
    )
    y: Meter = Q(
        "m",
        0.37,
        "estimate: driver's seat",
        "to the left (full car only)",
        ge=-LENGTH_MAX,
        le=LENGTH_MAX,
    )


def _seat_default() -> dict[str, Any]:
    return {"spring": [37.9e3], "damper": [900.0]}


class QuarterVehicle(_Model):
    """One corner: wheel and body, optionally a seat and a powertrain on the body."""

    kind: Literal["quarter"] = "quarter"
    unsprung: Kg = Q("kg", 45.0, _SRC["unsprung"], "wheel mass", ge=MASS_MIN, le=MASS_MAX)
    sprung: Kg = Q(
        "kg",
        442.0,
        f"{_CAR}: front corner share of the body at design load",
        "body mass of the corner",
        ge=MASS_MIN,
        le=MASS_MAX,
    )
    tyre: LawSpec = Field(
        default_factory=lambda: LawSpec(spring=[220e3], damper=[200.0]),
        json_schema_extra={"source": _SRC["tyre"]},
    )
    suspension: LawSpec = Field(
        default_factory=lambda: LawSpec(spring=[28.3e3], damper=[2000.0]),
        json_schema_extra={"source": _SRC["suspension"]},
    )
    seat: SeatSpec | None = Field(None, description="a seat on the body (none by default)")
    powertrain: PowertrainMass | None = Field(
        None, description="a powertrain on the body; only mounts[0] is used (none by default)"
    )

    def build(self) -> Vehicle:
        seat = None if self.seat is None else (self.seat.mass, self.seat.part("seat", "seat"))
        pt = None
        if self.powertrain is not None:
            pt = (self.powertrain.mass, self.powertrain.mounts[0].part("mount", "mount"))
        return builders.quarter_car(
            self.unsprung,
            self.sprung,
            self.tyre.part("tyre", "tyre"),
            self.suspension.part("suspension", "suspension"),
            seat=seat,
            powertrain=pt,
        )


class _Body(_Model):
    body_mass: Kg = Q(
        "kg",
        1284.0,
        _SRC["body_mass"],
        "body mass without wheels and powertrain",
        ge=MASS_MIN,
        le=MASS_MAX,
    )
    pitch_inertia: KgM2 = Q(
        "kg m²",
        2200.0,
        _SRC["pitch_inertia"],
        "about the centre of gravity",
        ge=INERTIA_MIN,
        le=INERTIA_MAX,
    )
    a: Meter = Q("m", 1.321, _SRC["a"], "centre of gravity to front axle", gt=0, le=LENGTH_MAX)
    b: Meter = Q("m", 1.470, _SRC["b"], "centre of gravity to rear axle", gt=0, le=LENGTH_MAX)
    front: AxleSpec = Field(default_factory=AxleSpec, description="front corner")
    rear: AxleSpec = Field(default_factory=_rear, description="rear corner")
    powertrain: PowertrainMass | None = Field(
        default_factory=PowertrainMass,
        description="the powertrain on its mounts (omit the table for the default; "
        "`powertrain = false` is not valid — give a mass)",
    )
    seat: SeatSpec | None = Field(None, description="a seat on the body (none by default)")

    def _axles(self) -> tuple[tuple[float, float], tuple[Part, Part], tuple[Part, Part]]:
        """Front and rear: unsprung masses, tyres, suspensions (as the builders take them)."""
        f, r = self.front, self.rear
        return (
            (f.unsprung, r.unsprung),
            (f.tyre.part("tyre", "tyre"), r.tyre.part("tyre", "tyre")),
            (
                f.suspension.part("suspension", "suspension"),
                r.suspension.part("suspension", "suspension"),
            ),
        )

    def _mounts(self) -> tuple[float, list[Mount]] | None:
        if self.powertrain is None:
            return None
        return (
            self.powertrain.mass,
            [Mount(m.x, m.y, m.part("mount", "mount")) for m in self.powertrain.mounts],
        )


class HalfVehicle(_Body):
    """Body bounce and pitch on a front and a rear wheel (one side of the car: half its body)."""

    kind: Literal["half"] = "half"
    body_mass: Kg = Q(
        "kg",
        642.0,
        f"{_CAR}: half the full car's body",
        "half the body mass",
        ge=MASS_MIN,
        le=MASS_MAX,
    )
    pitch_inertia: KgM2 = Q(
        "kg m²",
        1100.0,
        f"{_CAR}: half the full car's",
        "half the body's, about the centre of gravity",
        ge=INERTIA_MIN,
        le=INERTIA_MAX,
    )
    powertrain: PowertrainMass | None = Field(
        default_factory=lambda: PowertrainMass(
            mass=100.0, mounts=[MountSpec(x=1.42, y=0.0, spring=[252.5e3], damper=[2010.0])]
        ),
        description="half the full car's powertrain on its mount",
        json_schema_extra={"source": f"{_CAR}: half the full car's"},
    )

    def build(self) -> Vehicle:
        seat = None
        if self.seat is not None:
            seat = (self.seat.mass, self.seat.x, self.seat.part("seat", "seat"))
        return builders.half_car(
            self.body_mass,
            self.pitch_inertia,
            self.a,
            self.b,
            *self._axles(),
            powertrain=self._mounts(),
            seat=seat,
        )


class FullVehicle(_Body):
    """Body heave, pitch and roll on four wheels; a powertrain heaving on its mounts."""

    kind: Literal["full"] = "full"
    roll_inertia: KgM2 = Q(
        "kg m²",
        480.0,
        _SRC["roll_inertia"],
        "about the centre of gravity",
        ge=INERTIA_MIN,
        le=INERTIA_MAX,
    )

    def build(self) -> Vehicle:
        seat = None
        if self.seat is not None:
            seat = (self.seat.mass, self.seat.x, self.seat.y, self.seat.part("seat", "seat"))
        return builders.full_car(
            self.body_mass,
            self.pitch_inertia,
            self.roll_inertia,
            self.a,
            self.b,
            (self.front.track, self.rear.track),
            *self._axles(),
            powertrain=self._mounts(),
            seat=seat,
        )


# --- vehicle: any layout --------------------------------------------------------------------


class DofSpec(_Model):
    """One degree of freedom of a general vehicle."""

    name: str = Field(pattern=_NAME, description="label (unique)")
    inertia: Annotated[float, _units("kg")] = Field(
        gt=0,
        le=INERTIA_MAX,
        description="mass [kg] (heave) or moment of inertia [kg m²]",
        json_schema_extra={"unit": "kg or kg m²"},
    )
    kind: Literal["heave", "pitch", "roll"] = "heave"


class ContactSpec(_Model):
    """Where an element touches the road."""

    track: Literal["left", "right"] = "left"
    behind: Meter = Q("m", 0.0, "front axle", "distance behind the front axle", ge=0, le=LENGTH_MAX)


class GeneralElementSpec(LawSpec):
    """One element of a general vehicle."""

    name: str = Field(pattern=_NAME, description="label (unique)")
    kind: Literal["tyre", "suspension", "mount", "seat", "other"] = "other"
    connects: dict[str, Annotated[float, Field(ge=-LENGTH_MAX, le=LENGTH_MAX)]] = Field(
        min_length=1,
        max_length=MAX_DOFS,
        description="incidence row {dof = coefficient}: D = Σ coefficient · q − road",
    )
    road: ContactSpec | None = Field(None, description="set for an element on the road")


class GeneralVehicle(_Model):
    """Any vertical layout: DOFs, elements with incidence rows, the powertrain force's DOFs."""

    kind: Literal["general"] = "general"
    dofs: list[DofSpec] = Field(min_length=1, max_length=MAX_DOFS)
    elements: list[GeneralElementSpec] = Field(min_length=1, max_length=MAX_ELEMENTS)
    force: dict[str, Annotated[float, Field(ge=-LENGTH_MAX, le=LENGTH_MAX)]] = Field(
        default_factory=dict,
        max_length=MAX_DOFS,
        description="where the powertrain force acts {dof = weight}; default the last DOF",
    )

    def build(self) -> Vehicle:
        dofs = tuple(Dof(d.name, d.inertia, d.kind) for d in self.dofs)
        els = tuple(
            Element(
                e.name,
                SpringLaw(tuple(e.spring)),
                DamperLaw(tuple(e.damper)),
                tuple(e.connects.items()),
                None if e.road is None else RoadContact(e.road.track, e.road.behind),
                e.kind,
            )
            for e in self.elements
        )
        acts = tuple(self.force.items()) or ((dofs[-1].name, 1.0),)
        return Vehicle(dofs, els, (ForceInput("powertrain", acts),))


# --- road ---------------------------------------------------------------------------------------

_ASSUMED = "assumption (not given by the paper)"
_CALIBRATED = "calibration: chosen to bring the simulated Table 3 to the paper's order"
_TRACKS_SRC = (
    "independent (ISO 8608 gives no cross-spectrum; measured left/right coherence "
    "is small at wheel-hop wavelengths, docs/model.md)"
)


def _tracks_field() -> Any:
    return Field(
        "independent",
        description="right track: another realisation of the same "
        "spectrum, or identical to the left",
        json_schema_extra={"unit": "", "source": _TRACKS_SRC},
    )


class _RandomRoad(_Model):
    tracks: Literal["independent", "identical"] = _tracks_field()
    seed: Count = Field(
        1,
        ge=0,
        description="seed of the random phases ε_k = 2π(rnd − 0.5)",
        json_schema_extra={"unit": "", "source": "assumption (phases, eq. 8)"},
    )

    def _series(self, seed: Any) -> tuple[HarmonicSeries, HarmonicSeries]:
        raise NotImplementedError

    def tracks_series(self, seed: Any = None) -> tuple[HarmonicSeries, HarmonicSeries]:
        """Left and right track profiles (phases from ``seed``, default the road's own)."""
        return self._series(self.seed if seed is None else seed)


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

    def _series(self, seed: Any) -> tuple[HarmonicSeries, HarmonicSeries]:
        left = paper_road(
            speed=self.speed,
            A0=self.A0,
            B0=self.B0,
            harmonics=self.harmonics,
            f_min=self.f_min,
            f_max=self.f_max,
            spacing=self.spacing,
            seed=seed,
        )
        return left, _right(left, seed, self.tracks)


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

    def _series(self, seed: Any) -> tuple[HarmonicSeries, HarmonicSeries]:
        left = iso8608_road(
            road_class=self.road_class,
            speed=self.speed,
            harmonics=self.harmonics,
            f_min=self.f_min,
            f_max=self.f_max,
            spacing=self.spacing,
            waviness=self.waviness,
            seed=seed,
        )
        return left, _right(left, seed, self.tracks)


def _right(left: HarmonicSeries, seed: Any, tracks: str) -> HarmonicSeries:
    if tracks == "identical":
        return left
    phases = track_phases(left.frequencies.size, seed, 2)[1]
    return HarmonicSeries(left.frequencies, left.amplitudes, phases)


class TableRoad(_Model):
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

    def tracks_series(self, seed: Any = None) -> tuple[HarmonicSeries, HarmonicSeries]:
        s = HarmonicSeries(self.frequencies, self.amplitudes, self.phases)
        return s, s


# --- powertrain -----------------------------------------------------------------------------


class IcePowertrain(_Model):
    """Inline four, second-order inertial force (eq. 4)."""

    kind: Literal["ice"] = "ice"
    rpm: RPM = Q("rpm", 1500.0, "paper §2", "crankshaft speed", gt=0, le=RPM_MAX)
    reciprocating_mass: Kg = Q("kg", 1.0, "paper §2", "m_k per cylinder", ge=0, le=1e3)
    crank_radius: Meter = Q(
        "m", 0.0464, "assumption (stroke 92.8 mm, a common 2.0 L four)", "r", gt=0, le=1.0
    )
    rod_ratio: Ratio = Q("-", 0.30, "assumption (car engines 0.28–0.33)", "λ = r/l", gt=0, lt=1)

    def series(self) -> HarmonicSeries:
        return ice_force(
            rpm=self.rpm,
            reciprocating_mass=self.reciprocating_mass,
            crank_radius=self.crank_radius,
            rod_ratio=self.rod_ratio,
        )


class EmPowertrain(_Model):
    """Electric-motor harmonics (eq. 5). Defaults: the paper's §2 set, used for its results."""

    kind: Literal["em"] = "em"
    rpm: RPM = Q("rpm", 1500.0, "paper §2", "rotor speed", gt=0, le=RPM_MAX)
    power: Watt = Q("W", 150e3, "paper §2", "rated power P_e", ge=0, le=1e8)
    k_r: Ratio = Q("-", 0.1, "paper §2 (§1.3 gives 0.05)", "radial coefficient", ge=0, le=10.0)
    eps: list[Annotated[Ratio, Field(ge=0, le=10.0)]] = Field(
        default_factory=lambda: [0.01, 0.01, 0.01],
        min_length=1,
        max_length=64,
        json_schema_extra={"unit": "-", "source": "paper §2 (§1.3 gives 0.02, 0.01, 0.005)"},
    )
    phases: list[Annotated[float, Field(ge=-1e6, le=1e6)]] | None = Field(
        None, max_length=64, json_schema_extra={"unit": "rad", "source": "assumption: all 0"}
    )
    poles: Count = Field(
        8,
        ge=2,
        le=1000,
        description="number of poles (even)",
        json_schema_extra={"unit": "", "source": "paper §2"},
    )
    order_basis: Literal["shaft", "electromagnetic"] = Field(
        "shaft", json_schema_extra={"unit": "", "source": "paper eq. 5 literal"}
    )

    def series(self) -> HarmonicSeries:
        return em_force(
            rpm=self.rpm,
            power=self.power,
            k_r=self.k_r,
            eps=tuple(self.eps),
            phases=None if self.phases is None else tuple(self.phases),
            poles=self.poles,
            order_basis=self.order_basis,
        )


class NoPowertrain(_Model):
    """No powertrain force (road only)."""

    kind: Literal["none"] = "none"

    def series(self) -> HarmonicSeries:
        return HarmonicSeries([], [], [])


# --- solver and analysis --------------------------------------------------------------------


class SolverSpec(_Model):
    """Fixed-step RK4 (paper §2)."""

    dt: Second = Q("s", 1e-3, "paper §2", "output step", ge=DT_MIN, le=1.0)
    steps: Count = Field(
        20_000,
        ge=1,
        le=10**9,
        description="number of output steps (record = steps · dt); or give `duration`",
        json_schema_extra={"unit": "", "source": "paper §2"},
    )
    duration: Second | None = Field(
        None,
        gt=0,
        description="record length instead of steps (a whole number of dt)",
        json_schema_extra={"unit": "s"},
    )
    substeps: Count = Field(
        1,
        ge=1,
        le=10_000,
        description="RK4 steps per output step (internal step dt/substeps)",
        json_schema_extra={"unit": "", "source": "paper §2 (none)"},
    )
    max_deflection: Meter = Q(
        "m", 1.0, "assumption (divergence bound)", "largest |D|", gt=0, le=1e6
    )
    max_rate: MPS = Q("m/s", 1e3, "assumption (divergence bound)", "largest |Ḋ|", gt=0, le=1e9)

    @model_validator(mode="after")
    def _duration(self) -> SolverSpec:
        if self.duration is None:
            return self
        if "steps" in self.model_fields_set:
            raise InputError(
                "solver.duration",
                self.duration,
                "given without solver.steps",
                "give either steps or duration",
            )
        n = self.duration / self.dt
        steps = round(n)
        if steps < 1 or abs(n - steps) > 1e-9 * max(1.0, n):
            raise InputError(
                "solver.duration",
                self.duration,
                f"a whole number of solver.dt = {self.dt:g} s",
                f"use {max(1, steps) * self.dt:g} s",
            )
        if steps > 10**9:
            raise InputError("solver.duration", self.duration, f"<= 10⁹ · dt = {1e9 * self.dt:g} s")
        object.__setattr__(self, "steps", steps)
        return self

    def settings(self) -> Solver:
        return Solver(
            dt=self.dt,
            steps=self.steps,
            substeps=self.substeps,
            max_deflection=self.max_deflection,
            max_rate=self.max_rate,
        )


class AnalysisSpec(_Model):
    """Welch and coherence settings for the frequency-domain analysis (paper §2, Figs. 5–11)."""

    nperseg: Count = Field(
        2048,
        ge=8,
        le=2**24,
        description="Welch segment length",
        json_schema_extra={
            "unit": "samples",
            "source": "assumption: ≈18 averages over 20 s, "
            "whose bias ≈1/n_d matches the paper's Fig. 5 level",
        },
    )
    noverlap: Count | None = Field(
        None,
        ge=0,
        description="segment overlap; default nperseg // 2",
        json_schema_extra={"source": "scipy.signal.welch default (half a segment)"},
    )
    window: Literal["hann", "hamming", "boxcar", "blackman"] = Field(
        "hann", description="Welch window", json_schema_extra={"source": "assumption"}
    )
    f_min: Hertz = Q("Hz", 0.05, "paper §2", "lowest frequency shown", ge=0, le=FREQ_MAX)
    f_max: Hertz = Q("Hz", 500.0, "paper §2", "highest frequency shown", gt=0, le=FREQ_MAX)
    input_order: list[Literal["force", "road"]] = Field(
        default_factory=lambda: ["force", "road"],
        min_length=2,
        max_length=2,
        json_schema_extra={"source": "paper Fig. 4 (x1 = F_in, x2 = q0)"},
    )


Vehicle_ = Annotated[
    PaperVehicle | ChainVehicle | QuarterVehicle | HalfVehicle | FullVehicle | GeneralVehicle,
    Field(discriminator="kind"),
]
Road = Annotated[PaperRoad | IsoRoad | TableRoad, Field(discriminator="kind")]
Powertrain = Annotated[IcePowertrain | EmPowertrain | NoPowertrain, Field(discriminator="kind")]


class Scenario(_Model):
    """One study case: what to simulate and how to analyse it."""

    name: str = Field(
        "scenario",
        pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$",
        description="label of the scenario, also its file name in output folders: letters, "
        "digits, '.', '_', '-'",
    )
    description: str = Field("", max_length=2000, description="free text shown in reports")
    vehicle: Vehicle_ = Field(default_factory=PaperVehicle)
    road: Road = Field(
        default_factory=lambda data: (
            PaperRoad()
            if data.get("vehicle") is None
            or getattr(data["vehicle"], "kind", "paper") in ("paper", "chain")
            else IsoRoad()
        ),
        description="default: the paper's road for the paper's vehicle and chains, an ISO 8608 "
        "class C road for a car",
    )
    powertrain: Powertrain = Field(default_factory=IcePowertrain)
    solver: SolverSpec = Field(default_factory=SolverSpec)
    analysis: AnalysisSpec = Field(default_factory=AnalysisSpec)
    drive: DriveSpec | None = Field(
        None,
        description="element temperatures over a drive cycle (`ridetherm drive`); none by default",
    )
    sources: dict[str, Annotated[str, Field(max_length=500)]] = Field(
        default_factory=dict,
        max_length=1000,
        description="where the file's own values come from: {field path = source}",
    )

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data: Any) -> Any:
        """A section without ``kind`` is the paper's: vehicle/road ``"paper"``, ICE engine."""
        if isinstance(data, dict):
            data = dict(data)
            for key, kind in _DEFAULT_KIND.items():
                sec = data.get(key)
                if isinstance(sec, dict) and "kind" not in sec:
                    data[key] = {"kind": kind, **sec}
        return data

    @model_validator(mode="after")
    def _known_paths(self) -> Scenario:
        from .paths import get_path, parse_path

        for path in self.sources:
            try:
                get_path(self, parse_path(path, "sources"))
            except (KeyError, InputError):
                raise InputError(
                    "sources",
                    path,
                    "the path of a field or table of this "
                    "scenario, e.g. 'vehicle.body_mass' or 'vehicle.front.tyre'",
                    "check the spelling",
                ) from None
        return self

    @property
    def label(self) -> str:
        """The run's name in tables and figures: the scenario's name."""
        return self.name


# --- boundary ---------------------------------------------------------------------------------

_KINDS: dict[str, dict[str, type[BaseModel]]] = {
    "vehicle": {
        "paper": PaperVehicle,
        "chain": ChainVehicle,
        "quarter": QuarterVehicle,
        "half": HalfVehicle,
        "full": FullVehicle,
        "general": GeneralVehicle,
    },
    "road": {"paper": PaperRoad, "iso8608": IsoRoad, "table": TableRoad},
    "powertrain": {"ice": IcePowertrain, "em": EmPowertrain, "none": NoPowertrain},
}
_KIND_TAGS = {k for d in _KINDS.values() for k in d}
#: The kind of a section that does not say (the paper's vehicle and road, an ICE).
_DEFAULT_KIND = {"vehicle": "paper", "road": "paper", "powertrain": "ice"}


def _loc(loc: tuple[Any, ...]) -> str:
    """Dotted field path of a pydantic error location, without union tags."""
    out = ""
    for i, p in enumerate(loc):
        if (isinstance(p, str) and (p in _KIND_TAGS and i > 0 and loc[i - 1] in _KINDS)) or (
            isinstance(p, str) and p.startswith("function-")
        ):
            continue
        out += f"[{p}]" if isinstance(p, int) else (("." if out else "") + str(p))
    return out or "scenario"


def _model_at(loc: tuple[Any, ...], data: Any) -> type[BaseModel] | None:
    """The model class that owns the last part of an error location (for unknown keys)."""
    model: Any = Scenario
    node = data
    for n, p in enumerate(loc[:-1]):
        if n > 0 and loc[n - 1] in _KINDS and p in _KIND_TAGS:  # the union's tag
            continue
        if isinstance(p, int):
            node = node[p] if isinstance(node, list) and p < len(node) else None
            continue
        if isinstance(p, str) and p.startswith("function-"):
            continue
        if model is None:
            return None
        info = model.model_fields.get(p)
        node = node.get(p) if isinstance(node, dict) else None
        if info is None:
            return None
        if model is Scenario and p in _KINDS:
            kind = node.get("kind", _DEFAULT_KIND[p]) if isinstance(node, dict) else None
            model = _KINDS[p].get(str(kind))
            continue
        model = _inner_model(info.annotation)
    return model


def _inner_model(ann: Any) -> type[BaseModel] | None:
    """The BaseModel inside an annotation such as ``LawSpec``, ``list[MountSpec]`` or
    ``SeatSpec | None``."""
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in getattr(ann, "__args__", ()) or ():
        m = _inner_model(a)
        if m is not None:
            return m
    return None


def _field_info(loc: tuple[Any, ...], data: Any) -> Any:
    model = _model_at(loc, data)
    last = next((p for p in reversed(loc) if isinstance(p, str)), None)
    if model is None or last is None:
        return None
    return model.model_fields.get(last)


_OPS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}


def _input_error(e: ValidationError, data: Any) -> InputError:
    """The first error of a validation, in the package's words (never pydantic's). An
    unknown key comes before anything it makes missing: ``dampr = …`` is reported as the
    misspelling it is, not as a missing ``damper``."""
    errors = e.errors(include_url=False)
    err = next((x for x in errors if x["type"] == "extra_forbidden"), errors[0])
    loc = tuple(err["loc"])
    field = _loc(loc)
    original = err.get("ctx", {}).get("error")
    if isinstance(original, InputError):  # raised by one of our validators
        inner = original.field
        if "." in inner or not loc:  # it knows its full path (or was raised for the whole)
            return original
        head, _, last = field.rpartition(".")
        # "spring[2]" raised for the field vehicle.front.tyre.spring: keep the item index
        name = (f"{head}.{inner}" if head else inner) if inner.startswith(last) else field
        return InputError(name, original.value, original.allowed, original.fix)
    kind = err["type"]
    if kind == "extra_forbidden":
        key = str(loc[-1])
        model = _model_at(loc, data)
        known = sorted(model.model_fields) if model is not None else []
        close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
        hint = (
            f"did you mean '{close[0]}'?"
            if close
            else (f"known keys here: {', '.join(known)}" if known else "remove it")
        )
        # the value of a misspelled section is not shown (it may be a whole table)
        return InputError(field, key, "a known key (unknown key)", hint)
    if kind == "missing":
        return InputError(field, None, "present (required)", "add it")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        sec = loc[0] if loc else ""
        kinds = ", ".join(f"'{k}'" for k in _KINDS.get(str(sec), {}))
        value = (
            data.get(sec, {}).get("kind")
            if isinstance(data, dict) and isinstance(data.get(sec), dict)
            else None
        )
        return InputError(
            f"{field}.kind" if not field.endswith("kind") else field, value, f"one of {kinds}"
        )
    info = _field_info(loc, data)
    extra = (
        info.json_schema_extra
        if info is not None and isinstance(info.json_schema_extra, dict)
        else {}
    )
    unit = str(extra.get("unit", ""))
    value = err.get("input")
    if kind == "string_pattern_mismatch":
        what = (
            "letters, digits, '.', '_' or '-'"
            if field == "name"
            else ("letters, digits, '_', '-', starting with a letter")
        )
        return InputError(
            field,
            value,
            f"a short name of {what} (it is used in file and column names)",
            "rename it",
        )
    if kind in _OPS:
        limit = next(iter(err.get("ctx", {}).values()), "")
        allowed = f"{_OPS[kind]} {limit:g}" if isinstance(limit, int | float) else str(limit)
        if unit and unit not in ("-", "samples"):
            allowed += f" {unit}"
        fix = ""
        if info is not None and not info.is_required():
            default = info.get_default(call_default_factory=True)
            src = extra.get("source", "")
            if isinstance(default, int | float) and not isinstance(default, bool):
                fix = f"the default is {default:g}" + (f" {unit}" if unit not in ("", "-") else "")
                fix += f" ({src})" if src else ""
        return InputError(field, value, allowed, fix)
    if kind in ("too_long", "too_short"):
        ctx = err.get("ctx", {})
        n_max, n_min = ctx.get("max_length"), ctx.get("min_length")
        bound = f"at most {n_max}" if kind == "too_long" else f"at least {n_min}"
        n = len(value) if hasattr(value, "__len__") else "?"
        return InputError(field, f"{n} items", f"{bound} items")
    if kind == "literal_error":
        expected = err.get("ctx", {}).get("expected", "")
        return InputError(field, value, f"one of {expected}")
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return InputError(field, value, "a whole number (written without a decimal point)")
    if kind in ("float_type", "float_parsing"):
        u = (
            f" in {unit} (a string with a unit, e.g. '1 {unit}', is accepted)"
            if unit not in ("", "-")
            else ""
        )
        return InputError(field, value, f"a number{u}")
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return InputError(field, type(value).__name__, "a table (e.g. [section] or {key = …})")
    if kind == "list_type":
        return InputError(field, type(value).__name__, "a list in brackets, e.g. [1.0, 2.0]")
    if kind in ("string_type", "str_type"):
        return InputError(field, value, "a text in quotes")
    if kind == "finite_number":
        return InputError(field, value, "a finite number", "replace NaN/inf by a value")
    if kind == "string_too_long":
        return InputError(
            field,
            f"{len(str(value))} characters",
            f"at most {err.get('ctx', {}).get('max_length')} characters",
        )
    if kind == "bool_type" or kind == "bool_parsing":
        return InputError(field, value, "true or false")
    return InputError(field, value, "a valid value (see docs/scenario-format.md)")


def parse_scenario(data: Any, *, source: str = "") -> Scenario:
    """Validate a mapping (e.g. parsed TOML) into a :class:`Scenario`.

    ``source`` (a file name) prefixes the field in error messages.

    Raises
    ------
    InputError
        Naming the first offending field, its value and the allowed range.
    """
    if not isinstance(data, dict):
        raise InputError(source or "scenario", type(data).__name__, "a table of sections")
    try:
        return Scenario.model_validate(data)
    except ValidationError as e:
        err = _input_error(e, data)
    except RecursionError:  # a structure deeper than any scenario (read files are pre-scanned)
        err = InputError("scenario", "deeply nested data", "at most a few levels of tables")
    if source:  # say which file, e.g. when a folder of scenarios is read
        raise InputError(f"{source}: {err.field}", err.value, err.allowed, err.fix)
    raise err


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file (a regular file of bounded size)."""
    from .files import parse_toml, read_text

    p = Path(path)
    data = parse_toml(read_text(p, what="SCENARIO"), source=p.name)
    return parse_scenario(data, source=p.name)


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def dump_scenario(s: Scenario) -> str:
    """TOML text of a scenario; ``parse_scenario(tomllib.loads(dump_scenario(s))) == s``."""
    import tomli_w

    # a record given as a duration is written as the duration (steps follow from it)
    drop = "steps" if s.solver.duration is not None else "duration"
    data = _drop_none(s.model_dump(mode="python", exclude={"solver": {drop}}))
    return tomli_w.dumps(data)


def build(s: Scenario) -> tuple[Case, Solver]:
    """The physics objects of a scenario, with cross-field checks (e.g. Nyquist)."""
    solver = s.solver.settings()
    vehicle = s.vehicle.build()
    left, right = s.road.tracks_series()
    roads = wheel_inputs(vehicle, left, right, s.road.speed)
    case = Case(vehicle, roads, (s.powertrain.series(),))
    case.check_grid(solver)
    return case, solver


def analysis_settings(s: Scenario) -> dict[str, Any]:
    """Welch settings of a scenario's frequency analysis, checked against its record."""
    a = s.analysis
    n = s.solver.steps + 1
    noverlap = a.nperseg // 2 if a.noverlap is None else a.noverlap
    if a.nperseg > n:
        raise InputError(
            "analysis.nperseg",
            a.nperseg,
            f"<= solver.steps + 1 = {n} samples",
            "lower nperseg or run longer",
        )
    if noverlap >= a.nperseg:
        raise InputError("analysis.noverlap", noverlap, f"< analysis.nperseg = {a.nperseg}")
    if a.f_max <= a.f_min:
        raise InputError("analysis.f_max", a.f_max, f"> analysis.f_min = {a.f_min}")
    if sorted(a.input_order) != ["force", "road"]:
        raise InputError("analysis.input_order", a.input_order, "['force', 'road'] in any order")
    return {
        "nperseg": a.nperseg,
        "noverlap": noverlap,
        "window": a.window,
        "f_range": (a.f_min, a.f_max),
        "input_order": list(a.input_order),
    }


def paper_scenario(powertrain: Literal["ice", "em"]) -> Scenario:
    """The paper's ICE or EM study with the built-in defaults (Tables 1–2, §2)."""
    if powertrain == "ice":
        m = MASSES["ice"]
        pt: Any = IcePowertrain()
        desc = (
            "Paper's ICE vehicle (Tables 1-2), paper road law with A0, B0 calibrated and v assumed"
        )
        sources: dict[str, str] = {f"vehicle.m{i}": "paper Table 1 (ICE)" for i in (1, 2, 3)}
        sources["powertrain.kind"] = "paper §2 (ICE)"
    elif powertrain == "em":
        m = MASSES["em"]
        pt = EmPowertrain()
        desc = (
            "Paper's EM vehicle (Tables 1-2), paper road law with A0, B0 calibrated and v assumed"
        )
        sources = {f"vehicle.m{i}": "paper Table 1 (EM)" for i in (1, 2, 3)}
        sources["powertrain.kind"] = "paper §2 (EM)"
    else:
        raise InputError("powertrain", powertrain, "'ice' or 'em'")
    veh = PaperVehicle(m1=m[0], m2=m[1], m3=m[2])
    return Scenario(
        name=f"paper-{powertrain}", description=desc, vehicle=veh, powertrain=pt, sources=sources
    )


def is_paper(s: Scenario) -> bool:
    """The scenario is one of the paper's two vehicles with the paper's solver, road and
    powertrain, whatever its description and sources say: only then are its results set
    beside the paper's Table 3 and its claims stated."""
    if s.name not in ("paper-ice", "paper-em"):
        return False
    plain = {"sources": {}, "description": ""}
    ref = paper_scenario(s.name[6:])  # type: ignore[arg-type]
    return s.model_copy(update=plain) == ref.model_copy(update=plain)


# --- provenance ---------------------------------------------------------------------------------


def sourced_fields(s: Scenario) -> Iterator[tuple[str, Any, str, str]]:
    """``(field, value, unit, source)`` for every value of a scenario.

    The source is ``"scenario file"`` (with the file's own ``[sources]`` entry, if any) for a
    value the scenario sets, and ``"default: <source of the default>"`` for one it leaves out.
    """

    def walk(
        model: BaseModel, prefix: str, given: bool, inherited: str
    ) -> Iterator[tuple[str, Any, str, str]]:
        for name, info in type(model).model_fields.items():
            if model is s and name in ("sources", "name", "description"):
                continue
            val = getattr(model, name)
            path = f"{prefix}.{name}" if prefix else name
            set_here = given and name in model.model_fields_set
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            # a table left out takes its default as a whole: its values share that source
            own = str(extra.get("source", "")) or inherited
            if isinstance(val, BaseModel):
                yield from walk(val, path, set_here, own if not set_here else "")
                continue
            if isinstance(val, list) and val and all(isinstance(v, BaseModel) for v in val):
                for i, item in enumerate(val):
                    label = getattr(item, "name", None)
                    yield from walk(
                        item, f"{path}[{label or i}]", set_here, own if not set_here else ""
                    )
                continue
            if name == "kind" and not set_here:
                continue
            if val is None and "source" not in extra:  # an optional value left out
                continue
            unit = str(extra.get("unit", ""))
            note = _note(path)
            if set_here:
                src = f"scenario file: {note}" if note else "scenario file"
            else:
                src = note or f"default: {inherited or extra.get('source') or 'assumption'}"
            yield path, val, unit, src

    def _note(path: str) -> str | None:
        """The file's own source of a value: given for it, or for a table that holds it."""
        while path:
            if path in s.sources:
                return s.sources[path]
            shorter = re.sub(r"(\[[^\]]*\]|\.[^.\[]*)$", "", path)
            if shorter == path:
                return None
            path = shorter
        return None

    yield from walk(s, "", True, "")


def assumptions(s: Scenario) -> list[tuple[str, Any, str, str]]:
    """The values that are defaults labelled assumption, estimate or calibration."""
    out = []
    for row in sourced_fields(s):
        src = row[3]
        if src.startswith("default:") and any(
            w in src for w in ("assumption", "estimate", "calibration")
        ):
            if not (isinstance(row[1], float) and math.isnan(row[1])):
                out.append(row)
    return out


def schema_markdown() -> str:
    """Markdown tables of every scenario field: type, unit, default, source, description.

    ``docs/scenario-format.md`` embeds this text; a test keeps the two equal.
    """
    sections: list[tuple[str, type[BaseModel]]] = [
        ("top level", Scenario),
        ('[vehicle] kind = "paper"', PaperVehicle),
        ('[vehicle] kind = "chain"', ChainVehicle),
        ("[[vehicle.elements]] (chain)", ElementSpec),
        ('[vehicle] kind = "quarter"', QuarterVehicle),
        ('[vehicle] kind = "half"', HalfVehicle),
        ('[vehicle] kind = "full"', FullVehicle),
        ("[vehicle.front], [vehicle.rear] (half, full)", AxleSpec),
        ("tyre, suspension, … (spring and damper of an element)", LawSpec),
        ("[vehicle.powertrain] (quarter, half, full)", PowertrainMass),
        ("[[vehicle.powertrain.mounts]]", MountSpec),
        ("[vehicle.seat] (quarter, half, full)", SeatSpec),
        ('[vehicle] kind = "general"', GeneralVehicle),
        ("[[vehicle.dofs]] (general)", DofSpec),
        ("[[vehicle.elements]] (general)", GeneralElementSpec),
        ("[vehicle.elements.road] (general)", ContactSpec),
        ('[road] kind = "paper"', PaperRoad),
        ('[road] kind = "iso8608"', IsoRoad),
        ('[road] kind = "table"', TableRoad),
        ('[powertrain] kind = "ice"', IcePowertrain),
        ('[powertrain] kind = "em"', EmPowertrain),
        ('[powertrain] kind = "none"', NoPowertrain),
        ("[solver]", SolverSpec),
        ("[analysis]", AnalysisSpec),
        *drive_sections(),
    ]
    out = []
    for title, model in sections:
        out.append(f"### {title}\n")
        doc = (model.__doc__ or "").strip().splitlines()[0]
        out.append(f"{doc}\n")
        out.append("| field | unit | default | allowed | source | meaning |")
        out.append("|---|---|---|---|---|---|")
        for name, info in model.model_fields.items():
            if model is Scenario and name in (
                "vehicle",
                "road",
                "powertrain",
                "solver",
                "analysis",
                "drive",
            ):
                continue
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            default: Any = (
                "(required)" if info.is_required() else info.get_default(call_default_factory=True)
            )
            if isinstance(default, BaseModel):
                default = "…"
            elif isinstance(default, list) and default and isinstance(default[0], BaseModel):
                default = f"[{len(default)} tables]"
            allowed = []
            for m in info.metadata:
                for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
                    if getattr(m, attr, None) is not None:
                        allowed.append(f"{sym} {getattr(m, attr)}")
            ann = str(info.annotation)
            if "Literal" in ann:
                allowed.append(ann[ann.index("Literal[") + 8 : ann.index("]")].replace("'", '"'))
            if not allowed:  # constraints on the items of a list, e.g. masses ≥ 1e-3 kg
                for sym, attr in (("≥", "ge"), (">", "gt"), ("≤", "le"), ("<", "lt")):
                    m = re.search(rf"{attr}=([-0-9.e+]+)", ann)
                    if m:
                        allowed.append(f"each {sym} {float(m.group(1)):g}")
            cells = [
                f"`{name}`",
                str(extra.get("unit", "")),
                f"`{default!r}`",
                ", ".join(allowed),
                str(extra.get("source", "")),
                info.description or "",
            ]
            out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        out.append("")
    return "\n".join(out)
