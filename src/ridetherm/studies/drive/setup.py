"""Everything a drive needs, resolved and checked once: the cycle, the gear schedule or
reduction, the thermal nodes and the temperature laws of every element (:class:`DriveModel`),
and the vehicle and excitations at an operating point (speed, temperatures):
:func:`vehicle_at`, :func:`operating_cases`, :func:`mean_heat`."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ...analysis.temperature import ThermalNode
from ...errors import InputError, SimulationError
from ...excitation.cycles import DriveCycle, constant_speed, load_cycle
from ...excitation.gears import RPM_PER_RAD_S, GearSchedule, motor_rpm
from ...excitation.harmonic import HarmonicSeries
from ...excitation.road import wheel_inputs
from ...io.scenario import ELEMENT_KINDS, SPEED_MAX, SPEED_MIN, DriveSpec, Scenario
from ...model.laws import TemperatureFactors
from ...model.properties import ExponentialFade, WaltherOil, WlfRubber
from ...model.statics import static_loads
from ...model.vehicle import Vehicle
from ...solve.engine import Case, Solver, simulate
from ..build import (
    REFINE_MAX,
    build_vehicle,
    powertrain_force,
    refinement,
    road_tracks,
    unit_torque,
)

__all__ = [
    "MAP_SOURCES",
    "DriveModel",
    "damping_factors",
    "mean_heat",
    "operating_cases",
    "setup_drive",
    "shaft_rpm",
    "vehicle_at",
]


Progress = Callable[[int, int], None]


# --------------------------------------------------------------------------------------
# Setup: everything a drive needs, validated once
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DriveModel:
    """A scenario and its ``[drive]`` table, resolved and checked.

    Attributes
    ----------
    scenario : Scenario
    spec : DriveSpec
    cycle : DriveCycle
    vehicle : Vehicle
        The scenario's vehicle, coefficients at their reference temperatures.
    powertrain : {"ice", "em", "none"}
    thermal : tuple of int
        Indices (in the vehicle's element order) of the elements with a thermal node: the
        tyres, suspension dampers and powertrain mounts.
    names, kinds : tuple of str
        Their names and kinds.
    nodes : dict of str to ThermalNode
        Their nodes; mounts in the bay's air (outside air + bay rise), others in the outside
        air.
    T0 : ndarray, shape (n_thermal,)
        Start temperatures [°C].
    normal_load : ndarray, shape (n_thermal,)
        Static load [N] of each tyre under gravity (0 for the other elements).
    damper_law : ExponentialFade or WaltherOil
    mount_law : WlfRubber or None
        ``None``: mount coefficients constant.
    gears : GearSchedule or None
        The gear schedule of a combustion engine.
    motor_ratio : float or None
        The reduction of an electric machine.
    classes : tuple of str
        ISO 8608 classes the drive uses (``("",)`` for another road law).
    sample_class : ndarray of int, shape (n_t,)
        Index into ``classes`` of each cycle sample.
    limits : ndarray, shape (n_thermal,)
        Temperature limit [°C] of each element (NaN: none).
    solver : Solver
        The solver of one short run: the scenario's step, ``settle + window`` long.
    settle_steps : int
        Output steps of the settling part.
    events : tuple of EventPassage
        The road's events where the cycle meets them (:mod:`.events`; none by default).
    """

    scenario: Scenario
    spec: DriveSpec
    cycle: DriveCycle
    vehicle: Vehicle
    powertrain: str
    thermal: tuple[int, ...]
    names: tuple[str, ...]
    kinds: tuple[str, ...]
    nodes: dict[str, ThermalNode]
    T0: np.ndarray
    normal_load: np.ndarray
    damper_law: ExponentialFade | WaltherOil
    mount_law: WlfRubber | None
    gears: GearSchedule | None
    motor_ratio: float | None
    classes: tuple[str, ...]
    sample_class: np.ndarray
    limits: np.ndarray
    solver: Solver
    settle_steps: int
    step_note: str = ""
    events: tuple[Any, ...] = ()

    @property
    def window(self) -> float:
        """Averaged part of each short run [s] (a whole number of output steps)."""
        return (self.solver.steps - self.settle_steps) * self.solver.dt

    @property
    def t_low(self) -> float:
        """Coldest temperature of the drive [°C]: no element falls below its start or its air."""
        air = np.array([n.ambient for n in self.nodes.values()])
        return float(min(self.T0.min(), air.min()))


def _celsius_check(spec: DriveSpec, T0: np.ndarray, air: np.ndarray) -> None:
    hot = float(max(T0.max(), air.max()))
    if spec.t_max <= hot:
        raise InputError(
            "drive.t_max",
            spec.t_max,
            f"above every start and air temperature ({hot:g} °C)",
            "raise t_max",
        )


def _load_cycle(spec: DriveSpec, cycle: str | DriveCycle | None, base: Path | None) -> DriveCycle:
    if isinstance(cycle, DriveCycle):
        c = cycle
    else:
        name = spec.cycle if cycle is None else str(cycle)
        key = name.strip().lower()
        if key == "constant":
            if spec.speed is None or spec.duration is None:
                raise InputError(
                    "--cycle",
                    name,
                    "'constant' with drive.speed and drive.duration in the scenario",
                    "add them to [drive]",
                )
            c = constant_speed(spec.speed, spec.duration)
        else:
            path: str | Path = name
            if key not in ("wltc3b", "udds", "hwfet") and base is not None:
                p = Path(name)
                path = p if p.is_absolute() else base / p
            c = load_cycle(path, max_speed=SPEED_MAX)
    if c.peak_speed > SPEED_MAX:
        i = int(np.argmax(c.speed))
        raise InputError(
            f"cycle.speed[{i}]",
            c.peak_speed,
            f"<= {SPEED_MAX:g} m/s (the road laws' speed range)",
            "cap the cycle's speed",
        )
    return c


def setup_drive(
    s: Scenario,
    spec: DriveSpec | None = None,
    *,
    cycle: str | DriveCycle | None = None,
    base: str | os.PathLike[str] | None = None,
) -> DriveModel:
    """Resolve and check a drive: cycle, nodes, laws, operating points, short-run solver.

    Parameters
    ----------
    s : Scenario
        The vehicle, road, powertrain and solver; its ``drive`` table is used unless
        ``spec`` is given.
    spec : DriveSpec, optional
        The drive (default: ``s.drive``, else the defaults of :class:`DriveSpec`).
    cycle : str or DriveCycle, optional
        Replaces ``spec.cycle`` (a shipped name, ``"constant"``, a CSV path, or a cycle).
    base : path, optional
        Folder a relative cycle path is read from (the scenario file's folder); default the
        working folder.

    Returns
    -------
    DriveModel

    Raises
    ------
    InputError
        A bad cycle (row and fix), a temperature law that is not finite and positive over
        ``[coldest start, t_max]``, road classes without an ISO 8608 road, a powertrain
        harmonic that even ``solver.dt / REFINE_MAX`` does not resolve at the cycle's peak
        speed, or a vehicle without static equilibrium.
    """
    spec = spec if spec is not None else (s.drive if s.drive is not None else DriveSpec())
    c = _load_cycle(spec, cycle, None if base is None else Path(base))
    vehicle = build_vehicle(s.vehicle)
    kinds_all = vehicle.element_kinds
    thermal = tuple(e for e, k in enumerate(kinds_all) if k in ELEMENT_KINDS)
    if not thermal:
        raise InputError(
            "vehicle.elements",
            "no tyre, suspension or mount",
            "at least one element of kind tyre, suspension or mount",
            "give the elements their kinds",
        )
    names = tuple(vehicle.element_names[e] for e in thermal)
    kinds = tuple(kinds_all[e] for e in thermal)
    kind = s.powertrain.kind
    rise = {"ice": spec.engine_bay_rise, "em": spec.motor_bay_rise}.get(kind, 0.0)
    node_spec = {
        "tyre": spec.nodes.tyre,
        "suspension": spec.nodes.suspension,
        "mount": spec.nodes.mount,
    }
    nodes = {}
    for name, k in zip(names, kinds, strict=True):
        air = spec.ambient + (rise if k == "mount" else 0.0)
        where = f"bay air = outside + {rise:g} K" if k == "mount" else "outside air"
        nodes[name] = ThermalNode(
            **node_spec[k].node_values(), ambient=air, source=f"drive.nodes.{k} ({where})"
        )
    if spec.start == "cold":
        T0 = np.full(len(names), spec.ambient)
    else:
        st = spec.start_temperatures
        assert st is not None
        T0 = np.array([getattr(st, k) for k in kinds], dtype=float)
    air = np.array([n.ambient for n in nodes.values()])
    _celsius_check(spec, T0, air)
    t_lo = float(min(T0.min(), air.min()))

    d = spec.damper
    if d.law == "fade":
        damper_law: ExponentialFade | WaltherOil = ExponentialFade(d.beta, d.t_ref)
    else:
        damper_law = WaltherOil.from_two_points(40.0, d.nu40, 100.0, d.nu100, d.t_ref, d.alpha)
    damper_law.check(t_lo, spec.t_max, "drive.damper")
    m = spec.mount
    mount_law = None if m.law == "none" else WlfRubber(m.c1, m.c2, m.t_r, m.m, m.t_ref)
    if mount_law is not None:
        mount_law.check(t_lo, spec.t_max, "drive.mount")

    loads_all = static_loads(vehicle)
    load = np.array(
        [loads_all[e] if k == "tyre" else 0.0 for e, k in zip(thermal, kinds, strict=True)]
    )
    bad = [n for n, k, f in zip(names, kinds, load, strict=True) if k == "tyre" and f <= 0]
    if bad:
        raise InputError(
            "vehicle",
            f"tyre {bad[0]!r} lifts off at rest",
            "a positive static load on every tyre",
            "check the geometry",
        )

    gears = motor_ratio = None
    r = spec.wheel_radius
    if kind == "ice":
        g = spec.gears
        gears = GearSchedule(tuple(g.ratios), g.final_drive, r, tuple(g.upshift_speeds), g.idle_rpm)
    elif kind == "em":
        motor_ratio = spec.motor.ratio
        if motor_ratio is None:  # through the scenario's own operating point
            motor_ratio = s.powertrain.rpm / (s.road.speed / r * RPM_PER_RAD_S)

    if s.road.kind in ("profile", "crg"):
        # the drive's heat comes from short runs at each of its speeds on a road of the same
        # statistics everywhere; a measured road is one stretch, met once
        raise InputError(
            "road",
            f"kind = {s.road.kind!r}",
            "a spectral road (paper, iso8608 or table) for a drive (events on it are met "
            "where the cycle's distance reaches them)",
            "run a measured road at one speed with `ridetherm run`",
        )
    if spec.road_classes is not None:
        if s.road.kind != "iso8608":
            raise InputError(
                "drive.road_classes",
                spec.road_classes,
                "only with an ISO 8608 road (road.kind = 'iso8608')",
                "remove road_classes, or give the scenario an ISO 8608 road",
            )
        starts = np.array([a for a, _ in spec.road_classes])
        seg = [k for _, k in spec.road_classes]
        classes = tuple(sorted(set(seg)))
        idx = np.searchsorted(starts, c.time - c.time[0], side="right") - 1
        sample_class = np.array([classes.index(seg[i]) for i in idx], dtype=np.int64)
    else:
        classes = (s.road.road_class,) if s.road.kind == "iso8608" else ("",)
        sample_class = np.zeros(c.time.size, dtype=np.int64)

    dt = s.solver.dt
    mp = spec.map
    settle_steps = round(mp.settle / dt)
    steps = settle_steps + max(1, round(mp.window / dt))
    sv = s.solver
    solver = Solver(
        dt=dt,
        steps=steps,
        substeps=sv.substeps,
        max_deflection=sv.max_deflection,
        max_rate=sv.max_rate,
    )
    limits = np.array(
        [
            np.nan if (x := spec.limit_for(n, k)) is None else x
            for n, k in zip(names, kinds, strict=True)
        ]
    )
    model = DriveModel(
        scenario=s,
        spec=spec,
        cycle=c,
        vehicle=vehicle,
        powertrain=kind,
        thermal=thermal,
        names=names,
        kinds=kinds,
        nodes=nodes,
        T0=T0,
        normal_load=load,
        damper_law=damper_law,
        mount_law=mount_law,
        gears=gears,
        motor_ratio=motor_ratio,
        classes=classes,
        sample_class=sample_class,
        limits=limits,
        solver=solver,
        settle_steps=settle_steps,
    )
    model = _resolve_stability(_resolve_orders(model))
    if s.road.events:
        from .events import event_passages

        model = replace(model, events=event_passages(model))
    return model


def shaft_rpm(model: DriveModel, speed: float | np.ndarray) -> np.ndarray:
    """Engine or motor speed [rpm] at vehicle speed(s) ``speed`` [m/s].

    The engine idles at standstill and below the speed at which first gear turns it at idle
    (:meth:`~ridetherm.excitation.gears.GearSchedule.engine_rpm`); the motor turns at
    ``v / r · ratio · 60/(2π)`` (0 at standstill). Without a powertrain force: 0.
    """
    v = np.asarray(speed, dtype=float)
    if model.gears is not None:
        return np.asarray(model.gears.engine_rpm(v), dtype=float)
    if model.motor_ratio is not None:
        return np.asarray(motor_rpm(v, model.motor_ratio, model.spec.wheel_radius), dtype=float)
    return np.zeros(v.shape)


def _force(model: DriveModel, rpm: float) -> HarmonicSeries:
    """The scenario's powertrain force law at shaft speed ``rpm`` (none at 0 rpm)."""
    pt = model.scenario.powertrain
    if pt.kind == "none" or rpm <= 0:
        return HarmonicSeries([], [], [])
    return powertrain_force(pt.model_copy(update={"rpm": float(rpm)}))


def _resolve_orders(model: DriveModel) -> DriveModel:
    """The drive's short runs on a step that resolves the powertrain's highest harmonic.

    At the cycle's peak speed the engine or motor turns fastest; when its highest harmonic
    ``f`` lies above the Nyquist frequency ``1/(2 dt)`` of ``solver.dt``, the short runs take
    ``dt / m`` with the smallest whole ``m`` that puts ``f`` at or below it (the same record:
    ``m`` times the steps, settling and window unchanged in seconds), and the drive says so.
    Refused only when ``m`` would exceed :data:`REFINE_MAX`, naming the step it needs.
    """
    v = model.cycle.peak_speed
    rpm = float(np.max(shaft_rpm(model, np.array([0.0, v]))))
    f = max(s.f_max for s in _forces(model, model.vehicle, v, rpm))
    sv = model.solver
    if f <= 0.5 / sv.dt * (1 + 1e-12):
        return model
    m = refinement(f, sv.dt)
    if m > REFINE_MAX:
        field = "drive.gears" if model.gears is not None else "drive.motor.ratio"
        raise InputError(
            field,
            f"{rpm:.0f} rpm at the cycle's peak {v * 3.6:.1f} km/h",
            f"a highest powertrain harmonic ({f:.4g} Hz) that a step of solver.dt / "
            f"{REFINE_MAX} = {sv.dt / REFINE_MAX:.3g} s resolves (its Nyquist frequency)",
            f"set solver.dt <= {0.5 / f:.3g} s, or a lower ratio or a larger drive.wheel_radius",
        )
    note = (
        f"the short runs step at dt = {sv.dt / m:.4g} s (solver.dt / {m}): the highest "
        f"powertrain harmonic, {f:.4g} Hz at {rpm:.0f} rpm at the cycle's peak "
        f"{v * 3.6:.1f} km/h, lies above the Nyquist frequency {0.5 / sv.dt:g} Hz of "
        f"solver.dt = {sv.dt:g} s"
    )
    return replace(
        model,
        solver=replace(sv, dt=sv.dt / m, steps=sv.steps * m),
        settle_steps=model.settle_steps * m,
        step_note=note,
    )


def _resolve_stability(model: DriveModel) -> DriveModel:
    """The drive's short runs with the internal sub-steps that RK4's stability needs at the
    map's fastest corner.

    The stability pre-check (:func:`ridetherm.solve.stability.precheck`) at the cycle's peak
    speed on its roughest road class, at the coldest and the warmest temperature of the heat
    map (the stiffest and the most faded laws it runs): where the scenario's
    ``solver.substeps`` leave the internal step beyond the limit of the vehicle linearised at
    its expected response (e.g. a bump stop engaged at 131 km/h), the runs take the sub-steps
    the pre-check names, and the drive says so. Output samples, settling and window are
    unchanged. A vehicle no step makes stable is refused by the pre-check itself, as in run.
    The sub-steps also give the highest excitation at least four internal steps a period.
    """
    from ...solve.stability import MIN_SAMPLES_PER_PERIOD, precheck

    v = max(model.cycle.peak_speed, SPEED_MIN)
    rpm = shaft_rpm(model, np.array([v]))
    worst = np.array([max(range(len(model.classes)), key=lambda c: model.classes[c])])
    sv = model.solver
    need = sv.substeps
    why = []
    warm = min(model.t_low + model.spec.map.temperature_span, model.spec.t_max)
    for T in (model.t_low, warm):
        case = operating_cases(model, vehicle_at(model, T), np.array([v]), worst, rpm=rpm)[0]
        rep = precheck(case, replace(sv, substeps=need), unsafe=True)
        if not rep.ok:
            need = max(need + 1, math.ceil(sv.dt / rep.h_max))
            while sv.dt / need > rep.h_max:
                need += 1
            why.append(
                "the stability pre-check needs them for the vehicle linearised at its "
                "expected response (stops engaged, laws at the heat map's coldest and warmest "
                "temperature)"
            )
    # the highest harmonic at MIN_SAMPLES_PER_PERIOD internal steps a period at least (RK4
    # loses amplitude and phase below; the pre-check of a run warns there)
    resolve = math.ceil(MIN_SAMPLES_PER_PERIOD * rep.f_max * sv.dt - 1e-9)
    if resolve > need:
        need = resolve
        why.append(
            f"the highest excitation, {rep.f_max:.4g} Hz, needs them for "
            f"{MIN_SAMPLES_PER_PERIOD:g} internal steps a period"
        )
    if need == sv.substeps:
        return model
    note = (
        f"the short runs take solver.substeps = {need} (internal step "
        f"{sv.dt / need * 1e3:.3g} ms; the scenario gives {sv.substeps}) at the cycle's peak "
        f"{v * 3.6:.1f} km/h: " + "; ".join(dict.fromkeys(why))
    )
    notes = "; ".join(n for n in (model.step_note, note) if n)
    return replace(model, solver=replace(sv, substeps=need), step_note=notes)


# --------------------------------------------------------------------------------------
# Vehicles at temperatures, cases at operating points, the mean heat of short runs
# --------------------------------------------------------------------------------------


def _temperatures_per_element(model: DriveModel, T: float | np.ndarray) -> np.ndarray:
    """Temperatures [°C] of every vehicle element (thermal ones from ``T``; others at their
    reference temperature, which leaves them unchanged)."""
    n = len(model.vehicle.elements)
    Ta = np.asarray(T, dtype=float)
    out = np.full(n, np.nan)
    if Ta.ndim == 0:
        out[list(model.thermal)] = float(Ta)
    else:
        if Ta.shape != (len(model.thermal),):
            raise InputError(
                "T", Ta.shape, f"one temperature or {len(model.thermal)}, one per thermal element"
            )
        out[list(model.thermal)] = Ta
    return out


def _factors(model: DriveModel, kind: str, T: float) -> TemperatureFactors:
    """The temperature factors [-] of one element of ``kind`` at ``T`` [°C]: a suspension's
    damper by the damper law (viscous and orifice flow apart under Walther's oil law, one
    factor under the exponential fade), a mount's stiffness and damping by the mount law (one
    WLF factor for both); each law applies them to its own fields
    (:meth:`ridetherm.model.laws.Law.scaled`)."""
    if kind == "suspension":
        law = model.damper_law
        if isinstance(law, WaltherOil):
            return TemperatureFactors(
                viscous=float(law.factor(T)), orifice=float(law.orifice_factor(T))
            )
        f = float(law.factor(T))
        return TemperatureFactors(viscous=f, orifice=f)
    if kind == "mount" and model.mount_law is not None:
        f = float(model.mount_law.factor(T))
        return TemperatureFactors(stiffness=f, viscous=f, orifice=f)
    return TemperatureFactors()


def vehicle_at(model: DriveModel, T: float | np.ndarray) -> Vehicle:
    """The vehicle with its laws at element temperature(s) ``T``.

    Parameters
    ----------
    model : DriveModel
    T : float or array_like, shape (n_thermal,)
        One temperature [°C] for every thermal element (the heat map), or one per thermal
        element (the co-simulation).

    Returns
    -------
    Vehicle
        Suspension dampers scaled by the damper law, mount stiffness and damping by the
        mount law, tyres unchanged (their vertical damping is taken constant), stops and
        bars unchanged.
    """
    temps = _temperatures_per_element(model, T)
    els = list(model.vehicle.elements)
    for e in model.thermal:
        el = els[e]
        f = _factors(model, el.kind, float(temps[e]))
        if f == TemperatureFactors():
            continue
        els[e] = replace(el, spring=el.spring.scaled(f), damper=el.damper.scaled(f))
    return Vehicle(model.vehicle.dofs, tuple(els), model.vehicle.forces)


def damping_factors(model: DriveModel, T: np.ndarray) -> np.ndarray:
    """Damping fade ``c/c_ref`` of each thermal element at temperatures ``T`` [°C].

    Returns
    -------
    ndarray, shape (n_thermal, 2)
        Factor on viscous (laminar: a polynomial's linear coefficient) and on orifice
        (turbulent: its higher coefficients) damping [-] (equal under the exponential fade;
        1 for tyres and for mounts without a law).
    """
    out = np.ones((len(model.thermal), 2))
    for j, (k, t) in enumerate(zip(model.kinds, np.asarray(T, dtype=float), strict=True)):
        f = _factors(model, k, float(t))
        out[j] = (f.viscous, f.orifice)
    return out


class _Roads:
    """Wheel inputs at a speed and class, built once per distinct operating point."""

    def __init__(self, model: DriveModel) -> None:
        self.model = model
        self.cache: dict[tuple[float, str], tuple[HarmonicSeries, ...]] = {}

    def __call__(self, speed: float, klass: str) -> tuple[HarmonicSeries, ...]:
        key = (float(speed), klass)
        if key not in self.cache:
            if len(self.cache) >= 512:  # a long drive meets thousands of speeds: bounded
                self.cache.clear()
            m = self.model
            # the events are single stretches, met once (:mod:`.events`), not part of the
            # road's statistics the map and the co-simulation's windows average
            road = m.scenario.road.model_copy(update={"events": []})
            if speed <= 0.0:  # standstill: the same harmonics with no amplitude
                left, _ = road_tracks(road)
                zero = HarmonicSeries(
                    left.frequencies, np.zeros(left.frequencies.size), left.phases
                )
                self.cache[key] = tuple(zero for _ in m.vehicle.road_elements)
            else:
                upd: dict[str, Any] = {"speed": float(speed)}
                if klass:
                    upd["road_class"] = klass
                left, right = road_tracks(road.model_copy(update=upd))
                self.cache[key] = wheel_inputs(m.vehicle, left, right, float(speed))
        return self.cache[key]


def operating_cases(
    model: DriveModel,
    vehicle: Vehicle,
    speeds: np.ndarray,
    classes: np.ndarray,
    *,
    rpm: np.ndarray | None = None,
    road_time: np.ndarray | None = None,
    roads: _Roads | None = None,
    source: str | None = None,
) -> list[Case]:
    """Cases of one vehicle at operating points: speed, road class, shaft speed.

    Parameters
    ----------
    model : DriveModel
    vehicle : Vehicle
        The vehicle (e.g. :func:`vehicle_at`).
    speeds : array_like
        Vehicle speeds [m/s]; 0 is standstill (no road input).
    classes : array_like of int
        Index into ``model.classes`` per point.
    rpm : array_like, optional
        Shaft speeds [rpm]; default :func:`shaft_rpm` of the speeds.
    road_time : array_like, optional
        Time [s] at which each run meets the road: its phases are advanced by it, so runs at
        successive times see successive stretches of road (default 0).
    roads : optional
        A cache of wheel inputs shared between calls.
    source : {"road", "orders"}, optional
        One source alone (:data:`MAP_SOURCES`): ``"road"`` the road under every wheel with
        no powertrain force or torque, ``"orders"`` the powertrain's force and orders on a
        flat road; default every input. The silent inputs keep their lines at zero
        amplitude, so that a source's case is the whole case with the other's amplitudes
        set to zero.
    """
    if source is not None and source not in MAP_SOURCES:
        raise InputError("source", source, " or ".join(MAP_SOURCES))
    roads = roads or _Roads(model)
    v = np.asarray(speeds, dtype=float)
    n = np.asarray(shaft_rpm(model, v) if rpm is None else rpm, dtype=float)
    out = []
    for i in range(v.size):
        wheels = roads(float(v[i]), model.classes[int(classes[i])])
        if road_time is not None and road_time[i] != 0.0:
            wheels = tuple(w.delayed(-float(road_time[i])) for w in wheels)
        forces = _forces(model, vehicle, float(v[i]), float(n[i]))
        if source == "orders":
            wheels = tuple(_silent(w) for w in wheels)
        elif source == "road":
            forces = tuple(_silent(f) for f in forces)
        out.append(Case(vehicle, wheels, forces))
    return out


#: The sources a drive's heat is split into beside the torque reaction (:mod:`.torque`):
#: the road, and the powertrain's orders (the paper's vertical force and a turning unit's
#: engine or motor orders), each run alone (:func:`operating_cases`).
MAP_SOURCES = ("road", "orders")


def _silent(series: HarmonicSeries) -> HarmonicSeries:
    """The same lines at zero amplitude (an input left out of a source's run)."""
    return HarmonicSeries(series.frequencies, np.zeros_like(series.amplitudes), series.phases)


def _forces(
    model: DriveModel, vehicle: Vehicle, speed: float, rpm: float
) -> tuple[HarmonicSeries, ...]:
    """The force inputs of an operating point: the powertrain force at ``rpm`` and, for a
    drive unit that turns, its torque (none at standstill): its engine or motor orders.
    Its steady output torque is left out: it only shifts the operating point of nonlinear
    mounts, and a short run from rest would add the heat of its step; the cycle's own torque
    changes (accelerations, gear changes) are not part of a steady operating point."""
    force = _force(model, rpm)
    if len(vehicle.forces) == 1:
        return (force,)
    pt = model.scenario.powertrain
    if speed <= 0 or rpm <= 0:
        torque = HarmonicSeries([], [], [])
    else:
        if pt.kind != "none":
            pt = pt.model_copy(update={"rpm": float(rpm)})
        torque = unit_torque(pt, speed, vehicle, ("orders",))
    return tuple(torque if f.name == "torque" else force for f in vehicle.forces)


def mean_heat(
    model: DriveModel,
    cases: Sequence[Case],
    labels: Sequence[str] | None = None,
    *,
    progress: Progress | None = None,
) -> np.ndarray:
    """Mean heat power of every element over the averaged part of short runs [W].

    ``(E(settle + window) − E(settle)) / window`` per run and element, with ``E`` the
    dissipated energy integrated inside the RK4 step: the run of ``settle`` steps is the
    start of the longer run (same excitation, same steps), so the difference is the energy
    dissipated over ``[settle, settle + window]``.

    Parameters
    ----------
    model : DriveModel
    cases : sequence of Case
        Runs of one topology.
    labels : sequence of str, optional
        The operating point of each run, for error messages.
    progress : callable, optional
        ``progress(done, total)`` in run-steps.

    Returns
    -------
    ndarray, shape (len(cases), n_element)

    Raises
    ------
    SimulationError
        A run diverged: the message names its operating point.
    """
    sv = model.solver
    total = len(cases) * (sv.steps + model.settle_steps)
    done = [0]

    def tick(d: int, _t: int) -> None:
        if progress is not None:
            progress(done[0] + d, total)

    # sampled, never synthesised: the map is the same whether its runs are one batch or
    # chunks on Dask workers (a chunk may hold one road only), to the last bit
    full = simulate(list(cases), sv, store=False, progress=tick, synthesise=False)
    done[0] = len(cases) * sv.steps
    _raise_failed(full, labels)
    energy = full.energy
    if model.settle_steps:
        pre = simulate(
            list(cases),
            replace(sv, steps=model.settle_steps),
            store=False,
            progress=tick,
            synthesise=False,
        )
        _raise_failed(pre, labels)
        energy = energy - pre.energy
    # the energy integral never decreases; a difference below zero is rounding of a zero heat
    return np.maximum(energy, 0.0) / model.window


def _raise_failed(r: Any, labels: Sequence[str] | None) -> None:
    if np.all(r.success):
        return
    b = int(np.flatnonzero(~r.success)[0])
    where = f" at {labels[b]}" if labels is not None else ""
    raise SimulationError(
        f"a short vibration run{where} diverged: {r.messages[b]}. A road law whose amplitude "
        "grows as the speed falls (the paper's (A0 + B0 f)/v) is not physical at walking "
        "pace: drive an ISO 8608 road"
    )


# --------------------------------------------------------------------------------------
# The heat map
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Quasi-steady drive
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Co-simulation
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Resources and datasets
# --------------------------------------------------------------------------------------
