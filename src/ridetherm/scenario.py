"""Scenario schema: vehicle, road, powertrain, solver, analysis — validated once, then frozen.

A scenario is written as TOML (see ``docs/scenario-format.md`` and ``scenarios/``) or built in
Python. Every field has a unit, an allowed range and the source of its default; unknown keys,
NaN and infinities are refused; strings with units ("80 kg", "1 ms", "72 km/h") are converted
to the field's SI unit here, at the boundary.

>>> s = paper_scenario("ice")
>>> s.solver.dt
0.001
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from .chain import Chain, DamperLaw, Element, SpringLaw
from .errors import InputError
from .excitation import HarmonicSeries, em_force, ice_force, iso8608_road, paper_road
from .presets import MASSES, TABLE2, paper_chain
from .simulate import Case, Solver
from .units import to_si

__all__ = [
    "Scenario",
    "analysis_settings",
    "assumptions",
    "build",
    "dump_scenario",
    "load_scenario",
    "paper_scenario",
    "parse_scenario",
    "sourced_fields",
]


def Q(unit: str, default: Any, source: str, desc: str, **constraints: Any) -> Any:
    """A float field in ``unit`` that also accepts strings with units; documents its source."""
    return Field(
        default,
        description=desc,
        json_schema_extra={"unit": unit, "source": source},
        **constraints,
    )


def _units(unit: str):
    def conv(v: Any, info: Any) -> Any:
        return to_si(v, unit, info.field_name)

    return BeforeValidator(conv)


Kg = Annotated[float, _units("kg")]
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


# Validity limits of the tool (assumption): far outside what a car's parts can be, and
# inside them the arithmetic of every run stays finite. A value outside is refused at the
# boundary with the range in the message.
MASS_MIN, MASS_MAX = 1e-3, 1e6  # [kg]
SPRING_MAX = 1e12  # |stiffness coefficient| [N/m^p]
DAMPER_MAX = 1e9  # damping coefficient [N s^p/m^p]
SPEED_MIN, SPEED_MAX = 0.1, 1e3  # [m/s]; the road laws divide by v
FREQ_MAX = 1e6  # [Hz]
RPM_MAX = 1e5  # [rpm]
DT_MIN = 1e-9  # [s]


class _Model(BaseModel):
    model_config = ConfigDict(
        extra="forbid", frozen=True, allow_inf_nan=False, validate_default=True
    )


# --- vehicle ------------------------------------------------------------------------------------


def _T2d(name: str, unit: str, desc: str) -> Any:
    """A damper coefficient of Table 2: never negative (eq. 9 must not generate energy)."""
    return Q(unit, TABLE2[name].value, "paper Table 2", desc, ge=0, le=DAMPER_MAX)


def _T2(name: str, typ_unit: str, desc: str) -> Any:
    return Q(typ_unit, TABLE2[name].value, "paper Table 2", desc, ge=-SPRING_MAX, le=SPRING_MAX)


class PaperVehicle(_Model):
    """The paper's three-mass vehicle in its own notation (eqs. 1–3, Tables 1–2)."""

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
    x8: NsPerM = _T2d("x8", "N s/m", "tyre damping, linear")
    x9: NsPerM = _T2d("x9", "N s/m", "suspension damping, linear")
    x10: Ns2PerM2 = _T2d("x10", "N s²/m²", "suspension damping, quadratic-sign")
    x11: NsPerM = _T2d("x11", "N s/m", "mount damping, linear")
    x12: Ns2PerM2 = _T2d("x12", "N s²/m²", "mount damping, quadratic-sign")
    force_law: Literal["corrected", "as-printed"] = Field(
        "corrected",
        description="eq. 2 as corrected by Table 2's units, or as printed",
        json_schema_extra={"unit": "", "source": "SPEC §2 (correction of eq. 2)"},
    )

    def chain(self) -> Chain:
        x = {f"x{i}": getattr(self, f"x{i}") for i in range(1, 13)}
        return paper_chain((self.m1, self.m2, self.m3), x, self.force_law)


class ElementSpec(_Model):
    """One element of a general chain."""

    name: str = Field(
        pattern=r"^[A-Za-z][A-Za-z0-9_-]{0,31}$", description="label, e.g. 'tyre' (unique)"
    )
    spring: list[Annotated[float, Field(ge=-SPRING_MAX, le=SPRING_MAX)]] = Field(
        description="spring coefficients of D, D², D³, … [N/m, N/m², N/m³, …]", min_length=1
    )
    damper: list[Annotated[float, Field(ge=0, le=DAMPER_MAX)]] = Field(
        description="damper coefficients of Ḋ, Ḋ|Ḋ|, … [N s/m, N s²/m², …]", min_length=1
    )


class ChainVehicle(_Model):
    """Any number of masses from the road up, element i below mass i (SPEC §2)."""

    kind: Literal["chain"] = "chain"
    masses: list[Annotated[Kg, Field(ge=MASS_MIN, le=MASS_MAX)]] = Field(
        min_length=1, description="[kg]"
    )
    mass_names: list[str] = Field(default_factory=list)
    elements: list[ElementSpec]
    forced: int = Field(-1, description="mass index carrying F_in (default: top mass)")

    def chain(self) -> Chain:
        els = tuple(
            Element(e.name, SpringLaw(tuple(e.spring)), DamperLaw(tuple(e.damper)))
            for e in self.elements
        )
        return Chain(tuple(self.masses), els, tuple(self.mass_names), self.forced)


# --- road ---------------------------------------------------------------------------------------

_ASSUMED = "assumption (not given by the paper; SPEC §3)"


class PaperRoad(_Model):
    """The paper's polyharmonic road, eqs. 6–8: ``A(f) = (A0 + B0 f)/v``."""

    kind: Literal["paper"] = "paper"
    speed: MPS = Q("m/s", 20.0, _ASSUMED, "vehicle speed v", ge=SPEED_MIN, le=SPEED_MAX)
    A0: M2PerS = Q("m²/s", 2e-2, _ASSUMED, "amplitude law constant", ge=0, le=10.0)
    B0: M2 = Q("m²", 4e-5, _ASSUMED, "amplitude law slope", ge=0, le=1.0)
    harmonics: int = Field(
        83, ge=1, le=100_000, description="number of road harmonics N",
        json_schema_extra={"unit": "", "source": "paper §1.4"},
    )  # fmt: skip
    f_min: Hertz = Q("Hz", 0.05, "paper §1.4", "lowest harmonic", gt=0, le=FREQ_MAX)
    f_max: Hertz = Q("Hz", 500.0, "paper §1.4", "highest harmonic", gt=0, le=FREQ_MAX)
    spacing: Literal["linear", "log"] = Field(
        "linear", description="spacing of the harmonic frequencies",
        json_schema_extra={"unit": "", "source": _ASSUMED},
    )  # fmt: skip
    seed: int = Field(
        1, ge=0, description="seed of the random phases ε_k = 2π(rnd − 0.5)",
        json_schema_extra={"unit": "", "source": "assumption (phases, eq. 8)"},
    )  # fmt: skip

    def series(self) -> HarmonicSeries:
        return paper_road(speed=self.speed, A0=self.A0, B0=self.B0, harmonics=self.harmonics,
                          f_min=self.f_min, f_max=self.f_max, spacing=self.spacing,
                          seed=self.seed)  # fmt: skip


class IsoRoad(_Model):
    """ISO 8608 class road (beyond the paper, SPEC §3)."""

    kind: Literal["iso8608"] = "iso8608"
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field(
        "C", description="ISO 8608 class", json_schema_extra={"source": "assumption"}
    )
    speed: MPS = Q("m/s", 20.0, "assumption", "vehicle speed", ge=SPEED_MIN, le=SPEED_MAX)
    harmonics: int = Field(
        200, ge=1, le=100_000, description="number of harmonics",
        json_schema_extra={"source": "assumption (200 log-spaced bands, 0.3 % of the variance)"},
    )  # fmt: skip
    f_min: Hertz = Q("Hz", 0.5, "assumption", "lowest harmonic", gt=0, le=FREQ_MAX)
    f_max: Hertz = Q("Hz", 50.0, "assumption", "highest harmonic", gt=0, le=FREQ_MAX)
    spacing: Literal["linear", "log"] = Field(
        "log", description="frequency spacing",
        json_schema_extra={"source": "assumption (a 1/f² PSD is resolved evenly in log f)"},
    )  # fmt: skip
    waviness: Ratio = Q("-", 2.0, "ISO 8608", "PSD exponent w", gt=0, le=10.0)
    seed: int = Field(
        1, ge=0, description="seed of the random phases",
        json_schema_extra={"source": "assumption"},
    )  # fmt: skip

    def series(self) -> HarmonicSeries:
        return iso8608_road(road_class=self.road_class, speed=self.speed,
                            harmonics=self.harmonics, f_min=self.f_min, f_max=self.f_max,
                            spacing=self.spacing, waviness=self.waviness,
                            seed=self.seed)  # fmt: skip


class TableRoad(_Model):
    """An explicit harmonic table: ``q0 = Σ a_k sin(2π f_k t + φ_k)``."""

    kind: Literal["table"] = "table"
    frequencies: list[Annotated[Hertz, Field(ge=0, le=FREQ_MAX)]] = Field(
        description="[Hz]", min_length=1
    )
    amplitudes: list[Annotated[Meter, Field(ge=-10.0, le=10.0)]] = Field(
        description="[m]", min_length=1
    )
    phases: list[Annotated[float, Field(ge=-1e6, le=1e6)]] = Field(
        description="[rad]", min_length=1
    )

    @model_validator(mode="after")
    def _same_lengths(self) -> TableRoad:
        for name in ("amplitudes", "phases"):
            n, nf = len(getattr(self, name)), len(self.frequencies)
            if n != nf:
                raise InputError(f"road.{name}", f"{n} values", f"one per frequency ({nf})")
        return self

    def series(self) -> HarmonicSeries:
        return HarmonicSeries(self.frequencies, self.amplitudes, self.phases)


# --- powertrain -----------------------------------------------------------------------------


class IcePowertrain(_Model):
    """Inline four, second-order inertial force (eq. 4)."""

    kind: Literal["ice"] = "ice"
    rpm: RPM = Q("rpm", 1500.0, "paper §2", "crankshaft speed", gt=0, le=RPM_MAX)
    reciprocating_mass: Kg = Q("kg", 1.0, "paper §2", "m_k per cylinder", ge=0, le=1e3)
    crank_radius: Meter = Q(
        "m", 0.0464, "assumption (stroke 92.8 mm, a common 2.0 L four; SPEC §3)", "r", gt=0, le=1.0
    )
    rod_ratio: Ratio = Q("-", 0.30, "assumption (car engines 0.28–0.33; SPEC §3)", "λ = r/l",
                         gt=0, lt=1)  # fmt: skip

    def series(self) -> HarmonicSeries:
        return ice_force(rpm=self.rpm, reciprocating_mass=self.reciprocating_mass,
                         crank_radius=self.crank_radius, rod_ratio=self.rod_ratio)  # fmt: skip


class EmPowertrain(_Model):
    """Electric-motor harmonics (eq. 5). Defaults: the paper's §2 set, used for its results."""

    kind: Literal["em"] = "em"
    rpm: RPM = Q("rpm", 1500.0, "paper §2", "rotor speed", gt=0, le=RPM_MAX)
    power: Watt = Q("W", 150e3, "paper §2", "rated power P_e", ge=0, le=1e8)
    k_r: Ratio = Q("-", 0.1, "paper §2 (§1.3 gives 0.05)", "radial coefficient", ge=0, le=10.0)
    eps: list[Annotated[Ratio, Field(ge=0, le=10.0)]] = Field(
        default_factory=lambda: [0.01, 0.01, 0.01],
        min_length=1,
        json_schema_extra={"unit": "-", "source": "paper §2 (§1.3 gives 0.02, 0.01, 0.005)"},
    )
    phases: list[Annotated[float, Field(ge=-1e6, le=1e6)]] | None = Field(
        None, json_schema_extra={"unit": "rad", "source": "assumption: all 0 (SPEC §3)"}
    )
    poles: int = Field(
        8, ge=2, description="number of poles (even)",
        json_schema_extra={"unit": "", "source": "paper §2"},
    )  # fmt: skip
    order_basis: Literal["shaft", "electromagnetic"] = Field(
        "shaft", json_schema_extra={"unit": "", "source": "paper eq. 5 literal (SPEC §3)"}
    )

    def series(self) -> HarmonicSeries:
        return em_force(rpm=self.rpm, power=self.power, k_r=self.k_r, eps=tuple(self.eps),
                        phases=None if self.phases is None else tuple(self.phases),
                        poles=self.poles, order_basis=self.order_basis)  # fmt: skip


class NoPowertrain(_Model):
    """No powertrain force (road only)."""

    kind: Literal["none"] = "none"

    def series(self) -> HarmonicSeries:
        return HarmonicSeries([], [], [])


# --- solver and analysis --------------------------------------------------------------------


class SolverSpec(_Model):
    """Fixed-step RK4 (paper §2)."""

    dt: Second = Q("s", 1e-3, "paper §2", "output step", ge=DT_MIN, le=1.0)
    steps: int = Field(
        20_000, ge=1, le=10**9, description="number of output steps (record = steps · dt)",
        json_schema_extra={"unit": "", "source": "paper §2"},
    )  # fmt: skip
    substeps: int = Field(
        1, ge=1, le=10_000, description="RK4 steps per output step (internal step dt/substeps)",
        json_schema_extra={"unit": "", "source": "paper §2 (none)"},
    )  # fmt: skip
    max_deflection: Meter = Q(
        "m", 1.0, "assumption (divergence bound)", "largest |D|", gt=0, le=1e6
    )
    max_rate: MPS = Q("m/s", 1e3, "assumption (divergence bound)", "largest |Ḋ|", gt=0, le=1e9)

    def settings(self) -> Solver:
        return Solver(dt=self.dt, steps=self.steps, substeps=self.substeps,
                      max_deflection=self.max_deflection, max_rate=self.max_rate)  # fmt: skip


class AnalysisSpec(_Model):
    """Welch and coherence settings for the frequency-domain analysis (SPEC §6)."""

    nperseg: int = Field(
        2048,
        ge=8,
        description="Welch segment length",
        json_schema_extra={
            "unit": "samples",
            "source": "assumption: ≈18 averages over 20 s, whose bias ≈1/n_d matches the "
            "paper's Fig. 5 level",
        },
    )
    noverlap: int | None = Field(
        None, ge=0, description="segment overlap; default nperseg // 2",
        json_schema_extra={"source": "scipy.signal.welch default (half a segment)"},
    )  # fmt: skip
    window: Literal["hann", "hamming", "boxcar", "blackman"] = Field(
        "hann", description="Welch window", json_schema_extra={"source": "assumption"}
    )
    f_min: Hertz = Q("Hz", 0.05, "paper §2", "lowest frequency shown", ge=0)
    f_max: Hertz = Q("Hz", 500.0, "paper §2", "highest frequency shown", gt=0)
    input_order: list[Literal["force", "road"]] = Field(
        default_factory=lambda: ["force", "road"],
        json_schema_extra={"source": "paper Fig. 4 (x1 = F_in, x2 = q0)"},
    )


Vehicle = Annotated[PaperVehicle | ChainVehicle, Field(discriminator="kind")]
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
    description: str = Field("", description="free text shown in reports")
    vehicle: Vehicle = Field(default_factory=PaperVehicle)
    road: Road = Field(default_factory=PaperRoad)
    powertrain: Powertrain = Field(default_factory=IcePowertrain)
    solver: SolverSpec = Field(default_factory=SolverSpec)
    analysis: AnalysisSpec = Field(default_factory=AnalysisSpec)

    @model_validator(mode="before")
    @classmethod
    def _default_kinds(cls, data: Any) -> Any:
        """A section without ``kind`` is the paper's: vehicle/road ``"paper"``, ICE engine."""
        if isinstance(data, dict):
            data = dict(data)
            for key, kind in (("vehicle", "paper"), ("road", "paper"), ("powertrain", "ice")):
                sec = data.get(key)
                if isinstance(sec, dict) and "kind" not in sec:
                    data[key] = {"kind": kind, **sec}
        return data

    @property
    def label(self) -> str:
        """Powertrain label used in tables: ``"ice"``, ``"em"`` or ``"none"``."""
        return self.powertrain.kind


# --- boundary ---------------------------------------------------------------------------------


_KIND_TAGS = ("paper", "chain", "iso8608", "table", "ice", "em", "none")


def _loc(loc: tuple[Any, ...]) -> str:
    """Dotted field path of a pydantic error location, without union tags."""
    parts = [str(p) for p in loc if p not in _KIND_TAGS and not str(p).startswith("function-")]
    out = ""
    for p in parts:
        out += f"[{p}]" if p.isdigit() else (("." if out else "") + p)
    return out or "scenario"


def _input_error(e: ValidationError, prefix: str = "") -> InputError:
    err = e.errors(include_url=False)[0]
    field = _loc(err["loc"])
    if prefix:
        field = f"{prefix}.{field}" if field != "scenario" else prefix
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        return InputError(field, err.get("input"), "a known key (unknown key)",
                          "check the spelling against docs/scenario-format.md")  # fmt: skip
    if err["type"] == "missing":
        return InputError(field, None, "present (required)", "add it")
    if err["type"] == "union_tag_invalid" or err["type"] == "union_tag_not_found":
        return InputError(
            field + ".kind",
            err.get("input", {}).get("kind") if isinstance(err.get("input"), dict) else None,
            msg.split(" (")[0].replace("Input tag", "a tag"),
        )
    original = err.get("ctx", {}).get("error")
    if isinstance(original, InputError):  # raised by one of our validators
        if "." in original.field:  # it knows its full path
            return original
        return InputError(field, original.value, original.allowed, original.fix)
    info = _field_info(err["loc"])
    extra = info.json_schema_extra if info is not None else None
    unit = str(extra.get("unit", "")) if isinstance(extra, dict) else ""
    ops = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
           "less_than_equal": "<="}  # fmt: skip
    if err["type"] == "string_pattern_mismatch":
        what = (
            "letters, digits, '.', '_' or '-'" if field == "name" else "letters, digits, '_', '-'"
        )
        return InputError(field, err.get("input"), f"a short name of {what} "
                          "(it is used in file and column names)", "rename it")  # fmt: skip
    if err["type"] in ops:
        limit = next(iter(err.get("ctx", {}).values()), "")
        allowed = f"{ops[err['type']]} {limit:g}" if isinstance(limit, int | float) else str(limit)
        if unit and unit not in ("-", "samples"):
            allowed += f" {unit}"
        fix = ""
        if info is not None and not info.is_required():
            default = info.get_default(call_default_factory=True)
            src = extra.get("source", "") if isinstance(extra, dict) else ""
            if isinstance(default, int | float) and not isinstance(default, bool):
                fix = f"the default is {default:g}" + (f" {unit}" if unit not in ("", "-") else "")
                fix += f" ({src})" if src else ""
        return InputError(field, err.get("input"), allowed, fix)
    # pydantic says "Input should be a valid number": keep what it should be
    msg = msg.removeprefix("Input should be ").removeprefix("input should be ")
    if unit and unit not in ("-",) and "number" in msg:
        msg += f" in {unit} (a string with a unit, e.g. '1 {unit}', is accepted)"
    return InputError(field, err.get("input"), msg[0].lower() + msg[1:] if msg else "valid")


_KIND_MODELS: dict[str, dict[str, type[BaseModel]]] = {}


def _field_info(loc: tuple[Any, ...]) -> Any:
    """The pydantic FieldInfo at an error location (None where it cannot be followed)."""
    if not _KIND_MODELS:
        _KIND_MODELS.update(
            vehicle={"paper": PaperVehicle, "chain": ChainVehicle},
            road={"paper": PaperRoad, "iso8608": IsoRoad, "table": TableRoad},
            powertrain={"ice": IcePowertrain, "em": EmPowertrain, "none": NoPowertrain},
        )
    model: Any = Scenario
    info = None
    for part in loc:
        if isinstance(part, int) or str(part).startswith("function-"):
            continue
        if isinstance(model, dict):  # a union: the next part is the kind tag
            model = model.get(str(part))
            continue
        if model is None or not hasattr(model, "model_fields"):
            return info
        info = model.model_fields.get(str(part))
        if info is None:
            return None
        nxt = _KIND_MODELS.get(str(part)) if model is Scenario else None
        ann = info.annotation
        model = nxt if nxt is not None else (ann if isinstance(ann, type) else None)
    return info


def parse_scenario(data: dict[str, Any], *, source: str = "") -> Scenario:
    """Validate a mapping (e.g. parsed TOML) into a :class:`Scenario`.

    ``source`` (a file name) prefixes the field in error messages.

    Raises
    ------
    InputError
        Naming the first offending field, its value and the allowed range.
    """
    try:
        return Scenario.model_validate(data)
    except ValidationError as e:
        err = _input_error(e)
    if source:  # say which file, e.g. when a folder of scenarios is read
        raise InputError(f"{source}: {err.field}", err.value, err.allowed, err.fix)
    raise err


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("SCENARIO", str(p), "an existing TOML file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError("SCENARIO", str(p), f"a readable UTF-8 TOML file ({e})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError("SCENARIO", str(p), f"valid TOML ({e})") from None
    return parse_scenario(data, source=p.name)


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def dump_scenario(s: Scenario) -> str:
    """TOML text of a scenario; ``parse_scenario(tomllib.loads(dump_scenario(s))) == s``."""
    return tomli_w.dumps(_drop_none(s.model_dump(mode="python")))


def build(s: Scenario) -> tuple[Case, Solver]:
    """The physics objects of a scenario, with cross-field checks (e.g. Nyquist)."""
    solver = s.solver.settings()
    case = Case(s.vehicle.chain(), s.road.series(), s.powertrain.series())
    case.check_grid(solver)
    return case, solver


def analysis_settings(s: Scenario) -> dict[str, Any]:
    """Welch settings of a scenario's frequency analysis, checked against its record."""
    a = s.analysis
    n = s.solver.steps + 1
    noverlap = a.nperseg // 2 if a.noverlap is None else a.noverlap
    if a.nperseg > n:
        raise InputError("analysis.nperseg", a.nperseg, f"<= solver.steps + 1 = {n} samples",
                         "lower nperseg or run longer")  # fmt: skip
    if noverlap >= a.nperseg:
        raise InputError("analysis.noverlap", noverlap, f"< analysis.nperseg = {a.nperseg}")
    if a.f_max <= a.f_min:
        raise InputError("analysis.f_max", a.f_max, f"> analysis.f_min = {a.f_min}")
    if sorted(a.input_order) != ["force", "road"]:
        raise InputError("analysis.input_order", a.input_order, "['force', 'road'] in any order")
    return {"nperseg": a.nperseg, "noverlap": noverlap, "window": a.window,
            "f_range": (a.f_min, a.f_max), "input_order": list(a.input_order)}  # fmt: skip


def paper_scenario(powertrain: Literal["ice", "em"]) -> Scenario:
    """The paper's ICE or EM study with the built-in defaults (Tables 1–2, §2, SPEC §3)."""
    if powertrain == "ice":
        m = MASSES["ice"]
        pt: Any = IcePowertrain()
        desc = "Paper's ICE vehicle (Tables 1-2), paper road law with assumed A0, B0, v"
    elif powertrain == "em":
        m = MASSES["em"]
        pt = EmPowertrain()
        desc = "Paper's EM vehicle (Tables 1-2), paper road law with assumed A0, B0, v"
    else:
        raise InputError("powertrain", powertrain, "'ice' or 'em'")
    veh = PaperVehicle(m1=m[0], m2=m[1], m3=m[2])
    return Scenario(name=f"paper-{powertrain}", description=desc, vehicle=veh, powertrain=pt)


def _other_paper_source(name: str, val: Any) -> str | None:
    """The EM masses of Table 1 differ from the ICE defaults but are still the paper's."""
    if name in ("m1", "m2", "m3") and val == MASSES["em"][int(name[1]) - 1]:
        return "paper Table 1 (EM)"
    return None


def sourced_fields(s: Scenario) -> Iterator[tuple[str, Any, str, str]]:
    """``(field, value, unit, source)`` for every documented field of a scenario."""

    def walk(model: BaseModel, prefix: str) -> Iterator[tuple[str, Any, str, str]]:
        for name, info in type(model).model_fields.items():
            val = getattr(model, name)
            path = f"{prefix}.{name}" if prefix else name
            if isinstance(val, BaseModel):
                yield from walk(val, path)
                continue
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            if "source" in extra:
                src = str(extra["source"])
                if name in model.model_fields_set and src.startswith(("paper", "assumption")):
                    default = info.get_default(call_default_factory=True)
                    if val != default:
                        src = _other_paper_source(name, val) or "user input"
                yield path, val, str(extra.get("unit", "")), src

    yield from walk(s, "")


def assumptions(s: Scenario) -> list[tuple[str, Any, str, str]]:
    """The fields whose value is an assumption (not from the paper, not from the user)."""
    out = [row for row in sourced_fields(s) if row[3].startswith("assumption")]
    return [r for r in out if not (isinstance(r[1], float) and math.isnan(r[1]))]


def schema_markdown() -> str:
    """Markdown tables of every scenario field: type, unit, default, source, description.

    ``docs/scenario-format.md`` embeds this text; a test keeps the two equal.
    """
    sections: list[tuple[str, type[BaseModel]]] = [
        ("top level", Scenario),
        ('[vehicle] kind = "paper"', PaperVehicle),
        ('[vehicle] kind = "chain"', ChainVehicle),
        ("[[vehicle.elements]] (chain)", ElementSpec),
        ('[road] kind = "paper"', PaperRoad),
        ('[road] kind = "iso8608"', IsoRoad),
        ('[road] kind = "table"', TableRoad),
        ('[powertrain] kind = "ice"', IcePowertrain),
        ('[powertrain] kind = "em"', EmPowertrain),
        ('[powertrain] kind = "none"', NoPowertrain),
        ("[solver]", SolverSpec),
        ("[analysis]", AnalysisSpec),
    ]
    out = []
    for title, model in sections:
        out.append(f"### {title}\n")
        doc = (model.__doc__ or "").strip().splitlines()[0]
        out.append(f"{doc}\n")
        out.append("| field | unit | default | allowed | source | meaning |")
        out.append("|---|---|---|---|---|---|")
        for name, info in model.model_fields.items():
            if model is Scenario and name in ("vehicle", "road", "powertrain", "solver",
                                              "analysis"):  # fmt: skip
                continue
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            default = info.get_default(call_default_factory=True)
            if info.is_required():
                default = "(required)"
            elif isinstance(default, BaseModel):
                default = "…"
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
            cells = [f"`{name}`", str(extra.get("unit", "")), f"`{default!r}`", ", ".join(allowed),
                     str(extra.get("source", "")), info.description or ""]  # fmt: skip
            out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        out.append("")
    return "\n".join(out)
