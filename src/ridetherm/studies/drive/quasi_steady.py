"""The quasi-steady drive: the thermal network integrated over the cycle with the heat taken
from the heat map at each element's speed and temperature, corrected by the path map to every
element at its own temperature (:func:`drive_quasi_steady`), and the one-way history that
leaves the damping at its reference (:func:`one_way_history`)."""

from __future__ import annotations

import numpy as np

from ...analysis.temperature import TemperatureHistory, simulate_temperatures
from ...errors import InputError
from ..batch import Execution
from .events import _EVENT_NOTE, EventHeat
from .heatmap import (
    HeatMap,
    PathMap,
    SourceMap,
    build_heat_map,
    build_path_map,
    build_source_map,
    extend_heat_map,
)
from .result import DriveResult, _result
from .setup import DriveModel, Progress
from .torque import reaction_heat

__all__ = ["drive_quasi_steady", "one_way_history"]


class _QuasiSteadyHeat:
    """``P(t, T)`` [W] of the thermal elements: the map at the cycle's samples (PCHIP in
    temperature, linear in time between samples) plus the drive unit's torque reaction
    (:mod:`.torque`) and rolling resistance."""

    def __init__(
        self,
        model: DriveModel,
        hm: HeatMap,
        t: np.ndarray,
        v: np.ndarray,
        progress: Progress | None,
        correction: np.ndarray | None = None,
    ) -> None:
        from scipy.interpolate import PchipInterpolator

        cl = model.sample_class[: t.size]
        table = hm.on_speeds(cl, v)[:, :, list(model.thermal)]  # (n_t, n_T, n_th)
        self.Tn = hm.temperatures
        self.lo, self.hi = float(self.Tn[0]), float(self.Tn[-1])
        # piecewise cubic in T per sample and element, laid out (n_t, n_th, n_T − 1, 4)
        c = PchipInterpolator(self.Tn, table, axis=1).c
        self.c = np.ascontiguousarray(c.transpose(2, 3, 1, 0))
        self.rr = model.spec.c_rr * np.outer(v, model.normal_load)
        # the drive unit's torque reaction, quasi-static (zero for a unit that only heaves)
        self.reaction = reaction_heat(model, t)[:, list(model.thermal)]
        self.t = t
        self.cols = np.arange(len(model.thermal))
        self.progress = progress
        self.shown = -1
        self.correction = correction

    def vibration(self, k: int, T: np.ndarray, rows: int = 1) -> np.ndarray:
        """Vibration heat [W] at samples ``k … k + rows − 1``, elements at ``T`` [°C]."""
        Tc = np.minimum(np.maximum(T, self.lo), self.hi)
        i = np.minimum(np.searchsorted(self.Tn, Tc, side="right") - 1, self.Tn.size - 2)
        x = Tc - self.Tn[i]
        c = self.c[k : k + rows][:, self.cols, i]  # (rows, n_th, 4)
        p = ((c[..., 0] * x + c[..., 1]) * x + c[..., 2]) * x + c[..., 3]
        if self.correction is None:
            return np.maximum(p, 0.0)
        return np.maximum(np.maximum(p, 0.0) + self.correction[k : k + rows], 0.0)

    def __call__(self, tt: float, T: np.ndarray) -> np.ndarray:
        t = self.t
        k = int(min(max(np.searchsorted(t, tt, side="right") - 1, 0), t.size - 2))
        w = (tt - t[k]) / (t[k + 1] - t[k])
        if self.progress is not None and k > self.shown:
            self.shown = k
            self.progress(k, t.size - 1)
        p = self.vibration(k, T, 2) + self.reaction[k : k + 2]
        return (1 - w) * (p[0] + self.rr[k]) + w * (p[1] + self.rr[k + 1])


#: States of the path map, equally spaced in time over the drive, its start included
#: (measured on the mid-size ICE car over the WLTC: with 3 states the mount's vibration energy
#: lies 1.2 % from the co-simulation's, with 4 states 0.6 %; a start with every element at one
#: temperature takes no run, so 4 states cost 3 runs per operating point of the map).
PATH_STATES = 4


def _path_times(hist: TemperatureHistory) -> np.ndarray:
    """Times [s] of the path map's states along a pass's temperatures."""
    return np.linspace(hist.time[0], hist.time[-1], PATH_STATES)


def _integrate(
    model: DriveModel,
    hm: HeatMap,
    pm: PathMap | None,
    progress: Progress | None,
    map_progress: Progress | None,
    execution: Execution | None,
) -> tuple[TemperatureHistory, _QuasiSteadyHeat, EventHeat, HeatMap]:
    """One pass of the thermal network over the cycle, the heat map extended (and the pass
    repeated) while an element warms beyond its temperature nodes."""
    t, v = model.cycle.time, model.cycle.speed
    while True:
        corr = None
        if pm is not None:
            corr = pm.on_cycle(model, hm, model.sample_class[: t.size], v, t)
        heat = _QuasiSteadyHeat(model, hm, t, v, progress, corr)
        kicks = EventHeat(model)  # the road's events, run where the drive meets them
        hist = simulate_temperatures(
            t,
            v,
            heat,
            model.nodes,
            model.T0,
            max_temperature=model.spec.t_max,
            impulses=kicks.impulses(),
        )
        top = float(hist.temperature.max())
        if top <= hm.temperatures[-1] or hm.temperatures[-1] >= model.spec.t_max:
            return hist, heat, kicks, hm
        hm = extend_heat_map(model, hm, top, progress=map_progress, execution=execution)


def drive_quasi_steady(
    model: DriveModel,
    heat_map: HeatMap | None = None,
    *,
    passes: int = 2,
    progress: Progress | None = None,
    map_progress: Progress | None = None,
    unsafe: bool = False,
    execution: Execution | None = None,
    by_source: bool = False,
) -> DriveResult:
    """Temperatures over the drive with the heat interpolated from the heat map, each
    element's heat corrected to every element at its own temperature by the path map.

    The heat map runs every element at one temperature. A first pass of the thermal
    network with it gives the elements' temperatures along the drive; at a few states of
    that path (every element at its own temperature) short runs give the path map
    (:class:`~ridetherm.studies.drive.heatmap.PathMap`), whose correction, interpolated in
    time between the states, is added to the heat map's value at each element's current
    temperature in the next pass. Each further pass takes its states from the one before.

    Parameters
    ----------
    model : DriveModel
    heat_map : HeatMap, optional
        A map built before (default: :func:`build_heat_map`).
    passes : int
        Passes of the thermal network: 1 is the heat map alone (every element's heat with
        the others at its temperature), 2 (default) one path map, 3 a second path map
        along the second pass.
    progress : callable, optional
        ``progress(done, total)`` in cycle samples of the thermal integration (all passes).
    map_progress : callable, optional
        ``progress(done, total)`` in run-steps of the map's runs.
    unsafe : bool
        Passed to the stability pre-check of the map.
    execution : Execution, optional
        Where the map's short runs are computed (see :func:`build_heat_map`).
    by_source : bool
        Also split every element's vibration heat into road, torque reaction and powertrain
        orders (:func:`split_by_source`; the source map's runs, twice the heat map's, so
        off by default; ``ridetherm drive`` asks for it).

    Returns
    -------
    DriveResult
        If an element warms beyond the map's temperature nodes, the map is extended (only
        the new temperature columns are run) and the pass repeated.

    Raises
    ------
    SimulationError
        An element passes ``t_max`` (thermal runaway), or a short run diverged.
    """
    if passes < 1:
        raise InputError("passes", passes, "1 or more")
    hm = (
        heat_map
        if heat_map is not None
        else build_heat_map(model, progress=map_progress, unsafe=unsafe, execution=execution)
    )
    t = model.cycle.time
    span = t.size - 1

    def shown(p: int) -> Progress | None:
        if progress is None:
            return None
        return lambda done, total: progress(p * span + done, passes * span)

    pm: PathMap | None = None
    hist, heat, kicks, hm = _integrate(model, hm, pm, shown(0), map_progress, execution)
    path_runs = path_passes = 0
    for p in range(1, passes):
        times = _path_times(hist)
        states = np.stack(
            [np.interp(times, hist.time, hist.temperature[:, j]) for j in range(len(model.names))],
            axis=1,
        )
        new = build_path_map(model, hm, times, states, progress=map_progress, execution=execution)
        if not new.ran.any():  # every element at one temperature throughout: the map's own
            break
        pm, path_runs, path_passes = new, path_runs + new.runs, path_passes + 1
        hist, heat, kicks, hm = _integrate(model, hm, pm, shown(p), map_progress, execution)
    vib = np.array([heat.vibration(k, hist.temperature[k])[0] for k in range(t.size)])
    sm = None
    if by_source:
        sm = build_source_map(model, hm, progress=map_progress, execution=execution)
    split = None if sm is None else split_by_source(model, hm, sm, hist, vib)
    vib = vib + heat.reaction
    extra = [
        f"heat map: {hm.runs} short runs ({model.settle_steps * model.solver.dt:g} s "
        f"settling + {model.window:g} s averaged each), {hm.speeds.size} speeds × "
        f"{hm.temperatures.size} temperatures × {len(hm.classes)} road class(es), each "
        "operating point on a stretch of road of its own; all elements at one temperature in "
        "each run",
        *hm.warnings,
    ]
    if pm is not None:
        extra.append(
            f"path map: {path_runs} short runs over {path_passes} pass(es), at "
            f"{int(pm.ran.sum())} states along the previous pass's temperatures (t = "
            + ", ".join(f"{x:g}" for x in pm.times[pm.ran])
            + " s) with every element at its own temperature; each element's heat is the "
            "heat map's at its temperature plus the difference the others' own temperatures "
            "make there, linear in time between the states"
        )
    if sm is not None:
        extra.append(SOURCE_NOTE.format(runs=sm.runs))
    if model.events:
        extra.append(_EVENT_NOTE + "; on the road realisation the heat map averages")
    return _result(
        model,
        "quasi-steady",
        hist,
        vib,
        hm,
        extra,
        kicks.events(hist),
        path_map=pm,
        source_power=split,
    )


SOURCE_NOTE = (
    "heat by source: {runs} short runs, the heat map's repeated with the road alone and with "
    "the powertrain's orders alone (same operating points, temperatures and road); each "
    "element's vibration heat along the drive is split by the shares the sources have at "
    "its speed and temperature, the torque reaction quasi-static beside them; the residual "
    "is what the parts do not add up to (cross terms of road and orders, nonlinear "
    "elements); road events not split"
)


def split_by_source(
    model: DriveModel,
    heat_map: HeatMap,
    source_map: SourceMap,
    hist: TemperatureHistory,
    vib: np.ndarray,
) -> np.ndarray:
    """The drive's vibration heat from the heat map (torque reaction not included) split by
    source at the samples: ``P_s,e(t) = σ_s,e(v(t), T_e(t)) P_e(t)``, with ``σ`` each
    source's share at the operating point (:meth:`SourceMap.shares`), and the residual
    ``(1 − Σ_s σ_s,e) P_e(t)`` last.

    Parameters
    ----------
    vib : ndarray, shape (n_t, n_thermal)
        The heat [W] the drive took from the heat map and path map at its samples.

    Returns
    -------
    ndarray, shape (n_source + 1, n_t, n_thermal)
        [W]: each source of :data:`~.setup.MAP_SOURCES`, then the residual.
    """
    t, v = model.cycle.time, model.cycle.speed
    sh = source_map.shares(model, heat_map, model.sample_class[: t.size], v, hist.temperature)
    parts = sh * vib[None]
    return np.concatenate([parts, (vib - parts.sum(axis=0))[None]])


def one_way_history(model: DriveModel, heat_map: HeatMap, T_ref: float) -> TemperatureHistory:
    """Temperatures with the heat of every element fixed at its value at ``T_ref`` [°C]
    (one-way coupling: heat → temperature, no feedback on the properties).

    Parameters
    ----------
    model : DriveModel
    heat_map : HeatMap
    T_ref : float
        Temperature [°C] of the properties, inside the map.
    """
    from scipy.interpolate import PchipInterpolator

    t, v = model.cycle.time, model.cycle.speed
    table = heat_map.on_speeds(model.sample_class, v)[:, :, list(model.thermal)]
    P = np.maximum(PchipInterpolator(heat_map.temperatures, table, axis=1)(T_ref), 0.0)
    P = P + model.spec.c_rr * np.outer(v, model.normal_load)
    return simulate_temperatures(t, v, P, model.nodes, model.T0, max_temperature=model.spec.t_max)
