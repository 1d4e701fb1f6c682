"""The heat map of a drive: the mean heat power ``P_e(v, T)`` of every element over a grid of
speed × temperature from short runs on the batch engine (chunked through the executor, so a
map can run on a Dask cluster and resume), interpolated by monotone cubic pieces in speed
within each gear and in temperature (:class:`HeatMap`, :func:`build_heat_map`)."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace

import numpy as np

from ...errors import InputError
from ...excitation.gears import RPM_PER_RAD_S
from ...io.scenario import SPEED_MIN, dump_scenario
from ..batch import Execution, run_plan, scenario_from_text
from ..executor import OutputVar, StudyPlan
from .setup import (
    DriveModel,
    Progress,
    _Roads,
    mean_heat,
    operating_cases,
    setup_drive,
    shaft_rpm,
    vehicle_at,
)

__all__ = [
    "HeatMap",
    "PathMap",
    "SourceMap",
    "build_heat_map",
    "build_path_map",
    "build_source_map",
    "extend_heat_map",
    "map_plan",
    "map_runs",
]


@dataclass(frozen=True, eq=False)
class HeatMap:
    """Mean heat power of every element over speed × temperature (per road class).

    Attributes
    ----------
    classes : tuple of str
        Road classes (``""`` for a road law without classes).
    speeds : ndarray, shape (n_v,)
        Speed nodes [m/s]: standstill first, then each segment's nodes; a speed where the
        gear changes appears twice (in the lower gear, then in the higher).
    segment : ndarray of int, shape (n_v,)
        Segment of each node: 0 from standstill to the lowest road speed, then one per gear
        (and the idle part of first gear).
    bounds : ndarray, shape (n_segment + 1,)
        Segment limits [m/s].
    rpm : ndarray, shape (n_v,)
        Shaft speed at each node [rpm].
    temperatures : ndarray, shape (n_T,)
        Temperature nodes [°C] (every element at that temperature).
    power : ndarray, shape (n_class, n_v, n_T, n_element)
        Mean heat power [W].
    element_names : tuple of str
    runs : int
        Short vibration runs computed for the map.
    warnings : tuple of str
        From the stability pre-check of its corners.
    road_time : ndarray, shape (n_class, n_v)
        Road time [s] at which the runs of each node meet the road (each operating point on
        its own stretch of road; see :func:`_road_times`).
    """

    classes: tuple[str, ...]
    speeds: np.ndarray
    segment: np.ndarray
    bounds: np.ndarray
    rpm: np.ndarray
    temperatures: np.ndarray
    power: np.ndarray
    element_names: tuple[str, ...]
    runs: int
    warnings: tuple[str, ...] = ()
    road_time: np.ndarray | None = None

    def on_speeds(self, klass: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """The map at speeds ``speed`` [m/s] of road classes ``klass``: PCHIP in speed within
        each segment (linear where a segment has two nodes).

        Returns
        -------
        ndarray, shape (n, n_T, n_element)
        """
        return np.maximum(self.table_on_speeds(self.power, klass, speed), 0.0)

    def table_on_speeds(
        self, table: np.ndarray, klass: np.ndarray, speed: np.ndarray
    ) -> np.ndarray:
        """Any table on the map's speed nodes, shape (n_class, n_v, …), at speeds ``speed``
        [m/s] of road classes ``klass``, interpolated as :meth:`on_speeds` (not clipped).

        Returns
        -------
        ndarray, shape (n, …)
        """
        from scipy.interpolate import PchipInterpolator

        v = np.asarray(speed, dtype=float)
        cl = np.broadcast_to(np.asarray(klass, dtype=np.int64), v.shape)
        out = np.zeros((v.size, *table.shape[2:]))
        nseg = self.bounds.size - 1
        seg = np.clip(np.searchsorted(self.bounds, v, side="right") - 1, 0, nseg - 1)
        for c in np.unique(cl):
            for g in np.unique(seg[cl == c]):
                rows = np.flatnonzero((cl == c) & (seg == g))
                nodes = np.flatnonzero(self.segment == g)
                x, y = self.speeds[nodes], table[c, nodes]
                vv = np.clip(v[rows], x[0], x[-1])
                if x.size == 2:
                    w = ((vv - x[0]) / (x[1] - x[0])).reshape(-1, *([1] * (y.ndim - 1)))
                    out[rows] = (1 - w) * y[0] + w * y[1]
                else:
                    out[rows] = PchipInterpolator(x, y, axis=0)(vv)
        return out

    def at(self, klass: int, speed: float, T: float) -> np.ndarray:
        """Heat power of every element [W] at one speed [m/s] and temperature [°C]."""
        from scipy.interpolate import PchipInterpolator

        Tn = self.temperatures
        if not Tn[0] <= T <= Tn[-1]:
            raise InputError("T", T, f"inside the map, {Tn[0]:g}–{Tn[-1]:g} °C")
        table = self.on_speeds(np.array([klass]), np.array([speed]))[0]  # (n_T, n_element)
        return np.maximum(PchipInterpolator(Tn, table, axis=0)(T), 0.0)


#: Most speed nodes of one heat map (assumption: 2.5 m/s steps over a 131 km/h cycle give 15;
#: a thousand times finer says nothing more and would take minutes per node class).
MAX_SPEED_NODES = 10_000
#: Most temperature nodes of one heat map (assumption: 20 K apart from −40 °C to the 1000 °C
#: a field may name is 52; a thousand is far finer than any law needs).
MAX_TEMPERATURE_NODES = 1000


def _speed_nodes(model: DriveModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speed nodes, their segment, segment bounds, and the shaft speed at each node."""
    v_peak = max(model.cycle.peak_speed, SPEED_MIN)
    kinks: list[float] = []
    g = model.gears
    if g is not None:
        v_idle = g.idle_rpm * g.wheel_radius / (g.ratios[0] * g.final_drive * RPM_PER_RAD_S)
        kinks = [v_idle, *g.upshift_speeds]
    bounds = [0.0, SPEED_MIN, *sorted(x for x in kinks if SPEED_MIN < x < v_peak), v_peak]
    bounds = sorted(set(bounds))
    speeds, segment, rpm = [0.0, SPEED_MIN], [0, 0], [float(shaft_rpm(model, 0.0)), 0.0]
    rpm[1] = float(shaft_rpm(model, SPEED_MIN))
    step = model.spec.map.speed_step
    counts = [
        max(2, math.ceil((bounds[s + 1] - bounds[s]) / step - 1e-9) + 1)
        for s in range(1, len(bounds) - 1)
    ]
    total = 2 + sum(counts)
    if total > MAX_SPEED_NODES:  # counted before a node exists
        coarsest = (v_peak - SPEED_MIN) / (MAX_SPEED_NODES - 2 * len(bounds))
        raise InputError(
            "drive.map.speed_step",
            f"{step:g} m/s",
            f"a spacing that gives at most {MAX_SPEED_NODES:,} speed nodes (it gives "
            f"{total:.3g} up to the cycle's peak of {v_peak:.4g} m/s)",
            f"use a speed_step of {coarsest:.2g} m/s or more (the default, 2.5 m/s, "
            "interpolates within 1.3 %)",
        )
    for s, n in zip(range(1, len(bounds) - 1), counts, strict=True):
        lo, hi = bounds[s], bounds[s + 1]
        x = np.linspace(lo, hi, n)
        # the upper end belongs to this gear: its shaft speed is the limit from below
        at = x.copy()
        at[-1] = np.nextafter(hi, 0.0)
        speeds += list(x)
        segment += [s] * n
        rpm += list(shaft_rpm(model, at))
    return np.array(speeds), np.array(segment), np.array(bounds), np.array(rpm)


def _temperature_nodes(model: DriveModel, up_to: float | None = None) -> np.ndarray:
    mp = model.spec.map
    dT = mp.temperature_span / (mp.temperatures - 1)
    n = mp.temperatures
    if up_to is not None:
        n = max(n, math.ceil((up_to - model.t_low) / dT - 1e-9) + 1)
    if n > MAX_TEMPERATURE_NODES:  # counted before a node exists
        raise InputError(
            "drive.map.temperature_span",
            f"{mp.temperature_span:g} K over {mp.temperatures} nodes",
            f"node spacing that gives at most {MAX_TEMPERATURE_NODES} temperature nodes up to "
            f"{up_to if up_to is not None else model.t_low + mp.temperature_span:.4g} °C "
            f"(it gives {n:.3g})",
            "a wider temperature_span or fewer temperatures (the default, 40 K over 3 "
            "nodes, interpolates within 0.4 %)",
        )
    T = model.t_low + dT * np.arange(n)
    if T[-1] > model.spec.t_max:  # the last node at t_max exactly (laws checked up to it)
        T = np.append(T[T < model.spec.t_max], model.spec.t_max)
    return T


def _points(
    model: DriveModel, speeds: np.ndarray, rpm: np.ndarray
) -> tuple[list[tuple[int, float, float]], np.ndarray]:
    """The distinct operating points ``(class, speed, shaft speed)`` of a map's nodes, and the
    point of each class × speed node, shape (n_class, n_v)."""
    nc, nv = len(model.classes), speeds.size
    points: dict[tuple[int, float, float], int] = {}
    where = np.empty((nc, nv), dtype=np.int64)
    for c in range(nc):
        for i in range(nv):
            key = (c if speeds[i] > 0 else 0, float(speeds[i]), float(rpm[i]))
            where[c, i] = points.setdefault(key, len(points))
    return list(points), where


def _road_times(model: DriveModel, n_points: int) -> np.ndarray:
    """Road time [s] at which each operating point's runs meet the road: point ``i`` its own
    stretch, ``i`` run lengths on (the stretches tile the road, as the co-simulation's
    windows tile the road met along a drive).

    A mean over one run's window carries the road realisation's error (the cross terms of its
    harmonics that the window does not average out, ≈ 1 % for 32 s); on one stretch for every
    point, as from road time 0, these errors are the same at neighbouring speeds and add up
    along a drive. On stretches of their own they are independent and average out. The runs
    of one point (its temperatures, the path map's states) share its stretch, so that the
    map's change with temperature holds the laws' effect alone.
    """
    return np.arange(n_points) * (model.solver.steps * model.solver.dt)


def _map_columns(
    model: DriveModel,
    speeds: np.ndarray,
    rpm: np.ndarray,
    temperatures: np.ndarray,
    progress: Progress | None,
    execution: Execution | None = None,
    source: str | None = None,
) -> tuple[np.ndarray, int]:
    """Mean heat of every element at every class × speed × temperature, from one batch.

    ``temperatures`` is either one temperature per column, shape (n_T,), that every thermal
    element takes (the heat map), or one state per column, shape (n_T, n_thermal), every
    element at its own temperature (the path map, :func:`build_path_map`).

    Each distinct operating point is run once: a speed node shared by two segments with the
    same shaft speed (the lowest road speed, in the idle part of first gear), and standstill
    (no road, whatever the class), are not repeated. ``source`` runs one source alone
    (``"road"`` or ``"orders"``, :func:`~.setup.operating_cases`) on the same stretches of
    road.

    Returns
    -------
    power : ndarray, shape (n_class, n_v, n_T, n_element)
    runs : int
        Runs carried out.
    """
    keys, where = _points(model, speeds, rpm)
    cl = np.array([k[0] for k in keys])
    v = np.array([k[1] for k in keys])
    n = np.array([k[2] for k in keys])
    road_time = _road_times(model, len(keys))
    roads = _Roads(model)
    states = temperatures.ndim == 2
    cases, labels = [], []
    for j, T in enumerate(temperatures):
        veh = vehicle_at(model, T if states else float(T))
        cases += operating_cases(
            model, veh, v, cl, rpm=n, road_time=road_time, roads=roads, source=source
        )
        at = f"state {j} ({_state_label(model, T)})" if states else f"T = {T:.3g} °C"
        labels += [
            (f"class {model.classes[c]}, " if model.classes[c] else "")
            + f"v = {vv:.3g} m/s ({nn:.0f} rpm), {at}"
            + (f", {source} alone" if source else "")
            for c, vv, nn in zip(cl, v, n, strict=True)
        ]
    if execution is None or execution.executor == "inprocess":
        heat = mean_heat(model, cases, labels, progress=progress)
    else:  # the same runs in chunks on Dask workers
        # a state's runs name it by its index into `temperatures`
        column = np.arange(len(temperatures), dtype=float) if states else temperatures
        points = np.array(
            [
                [T, c, vv, nn, tr]
                for T in column
                for c, vv, nn, tr in zip(cl, v, n, road_time, strict=True)
            ]
        )
        steps = model.solver.steps + model.settle_steps

        def runs_done(done: int, total: int) -> None:
            if progress is not None:
                progress(done * steps, total * steps)

        plan = map_plan(
            model,
            points,
            execution.chunk_runs,
            states=temperatures if states else None,
            source=source,
        )
        ds = run_plan(plan, execution, runs_done)
        heat = ds["heat_W"].values
    heat = heat.reshape(len(temperatures), len(keys), -1)  # (n_T, n_point, n_element)
    return heat[:, where].transpose(1, 2, 0, 3), len(cases)


def _precheck(
    model: DriveModel, speeds: np.ndarray, rpm: np.ndarray, T: np.ndarray, unsafe: bool
) -> tuple[str, ...]:
    """Stability pre-check at the map's critical corners, on the roughest road class.

    Always at the highest speed and the coldest temperature (the largest response with the
    stiffest mount and the most damping); also at the warmest temperature where some damper
    is nonlinear (its tangent grows with the larger response of a faded damper), and at the
    lowest road speed for the paper's road law (its amplitude grows as 1/v).
    """
    from ...solve.stability import precheck

    worst = max(range(len(model.classes)), key=lambda c: model.classes[c])
    fast = int(np.argmax(speeds))
    corners = [(fast, float(T[0]))]
    # a damper whose equivalent coefficient changes with the response (not a linear one)
    dampers = [model.vehicle.elements[e].damper for e in model.thermal]
    nonlinear = any(d.equivalent(1.0) != d.rest_tangent() for d in dampers)
    if nonlinear:
        corners.append((fast, float(T[-1])))
    if model.scenario.road.kind == "paper":
        corners.append((1, float(T[0])))
    seen: dict[str, None] = {}
    for i, Tc in corners:
        case = operating_cases(
            model, vehicle_at(model, Tc), speeds[i : i + 1], np.array([worst]), rpm=rpm[i : i + 1]
        )[0]
        try:
            rep = precheck(case, model.solver, unsafe=unsafe)
        except InputError as e:
            where = f"drive map at v = {speeds[i]:.3g} m/s, T = {Tc:g} °C"
            fix = e.fix
            if model.scenario.road.kind == "paper":
                fix += (
                    "; the paper's road law (A0 + B0 f)/v grows without bound as the speed "
                    "falls and is not physical at walking pace: drive an ISO 8608 road "
                    "(road.kind = 'iso8608')"
                )
            raise InputError(f"{e.field} ({where})", e.value, e.allowed, fix) from None
        seen.update(dict.fromkeys(rep.warnings))
    return tuple(seen)


def map_plan(
    model: DriveModel,
    points: np.ndarray,
    chunk_runs: int,
    *,
    states: np.ndarray | None = None,
    source: str | None = None,
) -> StudyPlan:
    """The short runs of a heat map as a study plan: one run per row ``(T [°C], class index,
    v [m/s], shaft speed [rpm], road time [s])`` of ``points``, its mean heat per element [W].

    With ``states`` (shape (n_state, n_thermal), one temperature [°C] per thermal element,
    the path map) the first column of a row is the index of its state instead; with
    ``source`` (``"road"`` or ``"orders"``) each run has that source alone."""
    s = model.scenario.model_copy(update={"drive": model.spec})
    params: dict[str, object] = {
        "scenario": dump_scenario(s),
        "cycle": model.cycle,
        "points": np.asarray(points, dtype=float),
    }
    if states is not None:
        params["states"] = np.asarray(states, dtype=float)
    if source is not None:
        params["source"] = source
    return StudyPlan(
        len(points),
        _map_chunk,
        {
            "heat_W": OutputVar(
                (len(model.vehicle.elements),),
                "float64",
                ("element",),
                "W",
                "settled mean heat power",
            )
        },
        chunk_runs=chunk_runs,
        params=params,
        attrs={"study": "drive heat map", "scenario": s.name},
    )


_MODELS: dict[str, DriveModel] = {}


def _map_chunk(plan: StudyPlan, start: int, stop: int) -> dict[str, np.ndarray]:
    """Runs ``start .. stop - 1`` of a heat-map plan (on a Dask worker)."""
    text, cycle = plan.params["scenario"], plan.params["cycle"]
    key = hashlib.sha256(text.encode() + cycle.time.tobytes() + cycle.speed.tobytes()).hexdigest()
    if key not in _MODELS:
        if len(_MODELS) >= 4:
            _MODELS.clear()
        _MODELS[key] = setup_drive(scenario_from_text(text), cycle=cycle)
    model = _MODELS[key]
    pts = np.asarray(plan.params["points"])[start:stop]
    states = plan.params.get("states")
    source = plan.params.get("source")
    roads = _Roads(model)
    cases, labels, at = [], [], {}
    for T, c, v, n, tr in pts:
        if float(T) not in at:  # one vehicle per temperature (or state), as the whole map
            at[float(T)] = vehicle_at(model, float(T) if states is None else states[int(T)])
        veh = at[float(T)]
        cases += operating_cases(
            model,
            veh,
            np.array([v]),
            np.array([int(c)]),
            rpm=np.array([n]),
            road_time=np.array([tr]),
            roads=roads,
            source=source,
        )
        where = (
            f"T = {T:.3g} °C"
            if states is None
            else f"state {int(T)} ({_state_label(model, states[int(T)])})"
        )
        labels.append(
            (f"class {model.classes[int(c)]}, " if model.classes[int(c)] else "")
            + f"v = {v:.3g} m/s ({n:.0f} rpm), {where}"
            + (f", {source} alone" if source else "")
        )
    return {"heat_W": mean_heat(model, cases, labels)}


def build_heat_map(
    model: DriveModel,
    *,
    up_to: float | None = None,
    progress: Progress | None = None,
    unsafe: bool = False,
    execution: Execution | None = None,
) -> HeatMap:
    """The heat map of a drive: one batch of short runs over speed × temperature × class.

    Parameters
    ----------
    model : DriveModel
    up_to : float, optional
        Highest temperature [°C] the map must reach (default: ``map.temperature_span``
        above the coldest start).
    progress : callable, optional
        ``progress(done, total)`` in run-steps.
    unsafe : bool
        Run even if the stability pre-check refuses the step at a corner of the map.
    execution : Execution, optional
        Run the map's short runs in chunks on Dask workers (``workers`` or ``scheduler``);
        default: in this process, one batch. The map is the same either way, bit for bit.

    Returns
    -------
    HeatMap
    """
    speeds, segment, bounds, rpm = _speed_nodes(model)
    T = _temperature_nodes(model, up_to)
    warnings = _precheck(model, speeds, rpm, T, unsafe)
    power, runs = _map_columns(model, speeds, rpm, T, progress, execution)
    keys, where = _points(model, speeds, rpm)
    return HeatMap(
        model.classes,
        speeds,
        segment,
        bounds,
        rpm,
        T,
        power,
        model.vehicle.element_names,
        runs,
        warnings,
        _road_times(model, len(keys))[where],
    )


def extend_heat_map(
    model: DriveModel,
    heat_map: HeatMap,
    up_to: float,
    *,
    progress: Progress | None = None,
    execution: Execution | None = None,
) -> HeatMap:
    """The map with temperature nodes added (same spacing) until it reaches ``up_to`` [°C]
    (at most ``t_max``); only the new columns are run (where ``execution`` says)."""
    T_all = _temperature_nodes(model, up_to)
    new = T_all[T_all > heat_map.temperatures[-1] + 1e-9]
    if new.size == 0:
        return heat_map
    cols, runs = _map_columns(model, heat_map.speeds, heat_map.rpm, new, progress, execution)
    return replace(
        heat_map,
        temperatures=np.concatenate([heat_map.temperatures, new]),
        power=np.concatenate([heat_map.power, cols], axis=2),
        runs=heat_map.runs + runs,
    )


def map_runs(model: DriveModel) -> int:
    """Short runs of the heat map as first built (class × speed × temperature nodes)."""
    speeds, _, _, rpm = _speed_nodes(model)
    points = {
        (c if v > 0 else 0, float(v), float(n))
        for c in range(len(model.classes))
        for v, n in zip(speeds, rpm, strict=True)
    }
    return len(points) * _temperature_nodes(model).size


def _state_label(model: DriveModel, state: np.ndarray) -> str:
    """A state's temperatures by kind, as a range where the elements of a kind differ."""
    parts = []
    for kind in dict.fromkeys(model.kinds):
        T = np.array([x for x, k in zip(state, model.kinds, strict=True) if k == kind])
        lo, hi = float(T.min()), float(T.max())
        parts.append(f"{kind} {lo:.3g} °C" if hi - lo < 0.05 else f"{kind} {lo:.3g}–{hi:.3g} °C")
    return ", ".join(parts)


@dataclass(frozen=True, eq=False)
class PathMap:
    """The heat of every element with *every element at its own temperature*, at states
    taken along a drive's temperature path, on the speed nodes of its heat map.

    The heat map runs every element at one temperature, so the heat of an element is taken
    with the others at its temperature; this map gives, at each state, the difference the
    elements' own temperatures make: ``correction = P(v, X_k) − P_map(v, X_k,e)``, the
    heat of element ``e`` with every element at its temperature of state ``X_k`` less the
    heat map's value at ``e``'s own temperature ``X_k,e``. The quasi-steady drive adds it,
    interpolated in time between the states, to the heat map's value at the element's
    current temperature (:func:`~ridetherm.studies.drive.drive_quasi_steady`).

    Attributes
    ----------
    times : ndarray, shape (n_state,)
        Times of the drive [s] the states were taken at, increasing.
    states : ndarray, shape (n_state, n_thermal)
        Temperature of every thermal element at each state [°C].
    ran : ndarray of bool, shape (n_state,)
        States that were run; a state with every element at one temperature is the heat
        map's own (its correction is zero) and takes no run.
    power : ndarray, shape (n_class, n_v, n_state, n_element)
        Mean heat power [W] at each state (zero where not run).
    runs : int
        Short vibration runs computed.
    """

    times: np.ndarray
    states: np.ndarray
    ran: np.ndarray
    power: np.ndarray
    runs: int

    def correction(self, model: DriveModel, heat_map: HeatMap) -> np.ndarray:
        """Heat at each state less the heat map's at each element's own temperature [W].

        Returns
        -------
        ndarray, shape (n_class, n_v, n_state, n_thermal)
            Zero at the states not run.
        """
        from scipy.interpolate import PchipInterpolator

        th = list(model.thermal)
        Tn = heat_map.temperatures
        flat = heat_map.power[..., th]  # (n_class, n_v, n_T, n_thermal)
        # PCHIP in temperature, as the drive evaluates the map (clipped at zero likewise)
        pp = PchipInterpolator(Tn, flat, axis=2)
        own = np.clip(self.states, Tn[0], Tn[-1])
        out = np.zeros((*flat.shape[:2], self.times.size, len(th)))
        for k in np.flatnonzero(self.ran):
            for j in range(len(th)):
                uniform = np.maximum(pp(own[k, j])[..., j], 0.0)  # (n_class, n_v)
                out[:, :, k, j] = self.power[:, :, k, th[j]] - uniform
        return out

    def on_cycle(
        self,
        model: DriveModel,
        heat_map: HeatMap,
        klass: np.ndarray,
        speed: np.ndarray,
        time: np.ndarray,
    ) -> np.ndarray:
        """The correction at the drive's samples [W]: in speed as the heat map, linear in
        time between the states (held before the first and after the last).

        Returns
        -------
        ndarray, shape (n_t, n_thermal)
        """
        d = heat_map.table_on_speeds(self.correction(model, heat_map), klass, speed)
        # (n_t, n_state, n_thermal): linear in time between the states
        tau = self.times
        if tau.size == 1:
            return d[:, 0]
        t = np.clip(np.asarray(time, dtype=float), tau[0], tau[-1])
        i = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, tau.size - 2)
        w = ((t - tau[i]) / (tau[i + 1] - tau[i]))[:, None]
        rows = np.arange(t.size)
        return (1 - w) * d[rows, i] + w * d[rows, i + 1]


def build_path_map(
    model: DriveModel,
    heat_map: HeatMap,
    times: np.ndarray,
    states: np.ndarray,
    *,
    progress: Progress | None = None,
    execution: Execution | None = None,
) -> PathMap:
    """The path map at ``states`` (shape (n_state, n_thermal), [°C]) taken at drive times
    ``times`` [s]: one short run per state and distinct operating point of the heat map
    (class × speed), every element at its own temperature of the state, on the same road
    as the heat map's runs (so that the correction holds the temperatures' effect alone).

    A state with every thermal element at one temperature takes no run (its correction is
    zero: it is a column of the heat map).
    """
    times = np.asarray(times, dtype=float)
    states = np.asarray(states, dtype=float)
    ran = np.ptp(states, axis=1) > 0.0
    power = np.zeros(
        (len(model.classes), heat_map.speeds.size, times.size, len(heat_map.element_names))
    )
    runs = 0
    if ran.any():
        cols, runs = _map_columns(
            model, heat_map.speeds, heat_map.rpm, states[ran], progress, execution
        )
        power[:, :, ran] = cols
    return PathMap(times, states, ran, power, runs)


def _pchip_rows(nodes: np.ndarray, table: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Row ``k`` of ``table`` (shape (n, n_node)) as a PCHIP over ``nodes`` at ``x[k]``
    (clipped to the nodes), as the drive evaluates the heat map in temperature."""
    from scipy.interpolate import PchipInterpolator

    c = PchipInterpolator(nodes, table, axis=1).c  # (4, n_node − 1, n)
    xc = np.clip(x, nodes[0], nodes[-1])
    i = np.minimum(np.searchsorted(nodes, xc, side="right") - 1, nodes.size - 2)
    d = xc - nodes[i]
    rows = np.arange(x.size)
    cc = c[:, i, rows]
    return ((cc[0] * d + cc[1]) * d + cc[2]) * d + cc[3]


@dataclass(frozen=True, eq=False)
class SourceMap:
    """The heat map's runs with each source alone (:data:`~.setup.MAP_SOURCES`: the road,
    the powertrain's orders), at the heat map's nodes and on its stretches of road.

    At an operating point (speed, every element at one temperature) each source's share of
    an element's heat is its heat alone over the heat with every input; the drive splits
    each element's vibration heat along its path by these shares
    (:meth:`split`). For a linear element the parts add up to the whole up to the cross
    terms of road and orders, ``2 c ⟨v_road v_orders⟩``, which average out over a run (the
    road's lines and the orders are independent inputs at distinct frequencies); for a
    nonlinear one (stops, dyno tables, knees) each part is its source's heat alone and the
    residual says how far they are from adding up.

    Attributes
    ----------
    sources : tuple of str
    power : ndarray, shape (n_source, n_class, n_v, n_T, n_element)
        Mean heat power [W] of each source alone.
    runs : int
        Short runs computed.
    """

    sources: tuple[str, ...]
    power: np.ndarray
    runs: int

    def shares(
        self,
        model: DriveModel,
        heat_map: HeatMap,
        klass: np.ndarray,
        speed: np.ndarray,
        temperature: np.ndarray,
    ) -> np.ndarray:
        """Each source's share of every thermal element's heat at the drive's samples: at
        speed ``speed[k]`` [m/s] of class ``klass[k]``, every element at its temperature
        ``temperature[k, j]`` [°C] (interpolated as the heat map; 0 where the whole is 0).

        Returns
        -------
        ndarray, shape (n_source, n_t, n_thermal)
        """
        Tn = heat_map.temperatures
        th = list(model.thermal)
        out = np.zeros((len(self.sources), speed.size, len(th)))
        for j, e in enumerate(th):
            x = temperature[:, j]
            tab = np.maximum(heat_map.table_on_speeds(heat_map.power[..., e], klass, speed), 0)
            whole = np.maximum(_pchip_rows(Tn, tab, x), 0.0)
            ok = whole > 0.0
            for s in range(len(self.sources)):
                tab = np.maximum(heat_map.table_on_speeds(self.power[s, ..., e], klass, speed), 0)
                part = np.maximum(_pchip_rows(Tn, tab, x), 0.0)
                out[s, ok, j] = part[ok] / whole[ok]
        return out


def build_source_map(
    model: DriveModel,
    heat_map: HeatMap,
    *,
    progress: Progress | None = None,
    execution: Execution | None = None,
) -> SourceMap:
    """The heat map's runs once per source alone (:class:`SourceMap`): the same operating
    points, temperature columns and stretches of road, each source's other inputs silent."""
    from .setup import MAP_SOURCES

    power, runs = [], 0
    for src in MAP_SOURCES:
        p, n = _map_columns(
            model,
            heat_map.speeds,
            heat_map.rpm,
            heat_map.temperatures,
            progress,
            execution,
            source=src,
        )
        power.append(p)
        runs += n
    return SourceMap(MAP_SOURCES, np.stack(power), runs)
