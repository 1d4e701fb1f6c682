"""What a drive gives: the temperature of every element over the cycle, its heat by source
and by phase, the time above the limits, the damping that faded (:class:`DriveResult`)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...analysis.temperature import TemperatureHistory, simulate_temperatures
from ...excitation.cycles import DriveCycle, Phase
from ...io.scenario import SPEED_MIN
from .heatmap import HeatMap, PathMap
from .setup import DriveModel, damping_factors, shaft_rpm
from .torque import REACTION_NOTE, reaction_heat

__all__ = ["DriveResult"]


@dataclass(frozen=True, eq=False)
class DriveResult:
    """Element temperatures and heat over a drive.

    Attributes
    ----------
    scenario : str
        Scenario name.
    powertrain : str
        ``"ice"``, ``"em"`` or ``"none"``.
    method : str
        ``"quasi-steady"`` (heat map) or ``"co-simulation"``.
    cycle : DriveCycle
    history : TemperatureHistory
        Temperatures [°C], heat in and out [J] of each thermal element over time.
    kinds : tuple of str
        Kind of each element.
    vibration_power, rolling_power : ndarray, shape (n_t, n_thermal)
        Vibration (damping) heat and rolling-resistance heat [W] at the samples.
    rolling_heat : ndarray, shape (n_t, n_thermal)
        Cumulative rolling-resistance heat [J] (exact for the linear speed trace).
    rpm : ndarray, shape (n_t,)
        Engine or motor speed [rpm].
    limits : ndarray, shape (n_thermal,)
        Temperature limit of each element [°C] (NaN: none).
    damping_end : ndarray, shape (n_thermal, 2)
        ``c/c_ref`` of the linear and the quadratic damping coefficients at the end [-].
    damping_start : ndarray, shape (n_thermal, 2)
        The same at the start.
    heat_map : HeatMap or None
        The map (quasi-steady only).
    path_map : PathMap or None
        The last path map (quasi-steady with more than one pass).
    notes : tuple of str
        What a reader of the numbers must know (assumptions, warnings).
    events : tuple of DriveEvent
        The road events the drive met (:mod:`.events`), in time order; their spikes are in
        ``history``.
    reaction_power : ndarray, shape (n_t, n_thermal), optional
        The part of ``vibration_power`` the drive unit's torque reaction gives [W],
        quasi-static (:mod:`.torque`); zeros for a unit that only heaves.
    source_power : ndarray, shape (n_source + 1, n_t, n_thermal), optional
        The part of ``vibration_power`` less ``reaction_power`` each source of
        :data:`~.setup.MAP_SOURCES` gives [W], then the residual the parts leave
        (quasi-steady with the split by source, :func:`~.quasi_steady.split_by_source`).
    baseline : ndarray, shape (n_t, n_thermal), optional
        Temperatures [°C] of the same drive without vibration heat (rolling resistance,
        the start and the air temperatures alone): what the element would reach anyway. A
        mount's is its bay air approached from its start; ``history`` less ``baseline`` is
        the rise vibration causes.
    """

    scenario: str
    powertrain: str
    method: str
    cycle: DriveCycle
    history: TemperatureHistory
    kinds: tuple[str, ...]
    vibration_power: np.ndarray
    rolling_power: np.ndarray
    rolling_heat: np.ndarray
    rpm: np.ndarray
    limits: np.ndarray
    damping_end: np.ndarray
    damping_start: np.ndarray
    heat_map: HeatMap | None = None
    notes: tuple[str, ...] = field(default=())
    events: tuple[Any, ...] = field(default=())
    baseline: np.ndarray | None = None
    reaction_power: np.ndarray | None = None
    path_map: PathMap | None = None
    source_power: np.ndarray | None = None

    @property
    def vibration_rise(self) -> np.ndarray:
        """Temperature rise [K] that vibration causes, ``history − baseline``, shape
        (n_t, n_thermal) (zeros where no baseline was computed)."""
        if self.baseline is None:
            return np.zeros_like(self.history.temperature)
        return self.history.temperature - self.baseline

    @property
    def names(self) -> tuple[str, ...]:
        """Element names, in column order."""
        return self.history.names

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self.history.time

    @property
    def vibration_heat(self) -> np.ndarray:
        """Cumulative vibration heat ∫P_vib dt [J], shape (n_t, n_thermal): the heat put in
        less the rolling-resistance heat."""
        return self.history.heat_in - self.rolling_heat

    def time_above_limits(self) -> np.ndarray:
        """Time [s] each element spends above its own limit (NaN where it has none)."""
        out = np.full(len(self.names), np.nan)
        for j, lim in enumerate(self.limits):
            if np.isfinite(lim):
                out[j] = self.history.time_above(float(lim))[j]
        return out

    def phases(self) -> tuple[Phase, ...]:
        """The cycle's phases within the computed time (the whole drive if it has none)."""
        t0, t1 = float(self.time[0]), float(self.time[-1])
        out = [
            Phase(p.name, max(p.start, t0), min(p.end, t1), p.source)
            for p in self.cycle.phases
            if p.start < t1 and p.end > t0
        ]
        return tuple(out) or (Phase("Whole drive", t0, t1, "drive"),)

    @property
    def reaction_heat(self) -> np.ndarray:
        """The torque reaction's share of each element's vibration heat over the drive [J]
        (trapezoids over the samples)."""
        if self.reaction_power is None:
            return np.zeros(len(self.names))
        P, t = self.reaction_power, self.time
        return (0.5 * (P[1:] + P[:-1]) * np.diff(t)[:, None]).sum(axis=0)

    @property
    def source_heat(self) -> np.ndarray | None:
        """Each element's vibration heat over the drive by source [J], shape
        (n_source + 1, n_thermal): the road, the powertrain's orders, then the residual
        (trapezoids over the samples, as :attr:`reaction_heat`); None without the split."""
        if self.source_power is None:
            return None
        P, t = self.source_power, self.time
        return (0.5 * (P[:, 1:] + P[:, :-1]) * np.diff(t)[None, :, None]).sum(axis=1)

    def summary_rows(self) -> list[dict[str, Any]]:
        """One row per element: peak and final temperature, time above the limit, heat."""
        h = self.history
        above = self.time_above_limits()
        rise = self.vibration_rise
        by = self.source_heat
        rows = []
        for j, name in enumerate(self.names):
            lim = float(self.limits[j])
            rows.append(
                {
                    "scenario": self.scenario,
                    "method": self.method,
                    "element": name,
                    "kind": self.kinds[j],
                    "start_C": float(h.temperature[0, j]),
                    "peak_C": float(h.peak[j]),
                    "final_C": float(h.final[j]),
                    "no_vibration_peak_C": float(self.baseline[:, j].max())
                    if self.baseline is not None
                    else "",
                    "vibration_rise_peak_K": float(rise[:, j].max()),
                    "limit_C": lim if math.isfinite(lim) else "",
                    "time_above_limit_s": float(above[j]) if math.isfinite(lim) else "",
                    "vibration_heat_J": float(self.vibration_heat[-1, j]),
                    "torque_reaction_heat_J": float(self.reaction_heat[j]),
                    "road_heat_J": "" if by is None else float(by[0, j]),
                    "powertrain_orders_heat_J": "" if by is None else float(by[1, j]),
                    "source_residual_J": "" if by is None else float(by[2, j]),
                    "rolling_heat_J": float(self.rolling_heat[-1, j]),
                    "heat_to_air_J": float(h.heat_out[-1, j]),
                    "stored_J": float(h.stored[-1, j]),
                    "c_linear_over_ref": float(self.damping_end[j, 0]),
                    "c_quadratic_over_ref": float(self.damping_end[j, 1]),
                }
            )
        return rows

    def phase_rows(self) -> list[dict[str, Any]]:
        """Heat per element and phase [J]: vibration and rolling resistance apart, to the
        air, stored."""
        rows = []
        t = self.time
        for p in self.phases():
            for j, name in enumerate(self.names):

                def at(x: np.ndarray, s: float, j: int = j) -> float:
                    return float(np.interp(s, t, x[:, j]))

                vib = at(self.vibration_heat, p.end) - at(self.vibration_heat, p.start)
                rr = at(self.rolling_heat, p.end) - at(self.rolling_heat, p.start)
                out = at(self.history.heat_out, p.end) - at(self.history.heat_out, p.start)
                stored = float(self.history.capacity[j]) * (
                    at(self.history.temperature, p.end) - at(self.history.temperature, p.start)
                )
                rows.append(
                    {
                        "scenario": self.scenario,
                        "method": self.method,
                        "phase": p.name,
                        "start_s": p.start,
                        "end_s": p.end,
                        "element": name,
                        "kind": self.kinds[j],
                        "vibration_J": vib,
                        "rolling_J": rr,
                        "heat_to_air_J": out,
                        "stored_J": stored,
                    }
                )
        return rows

    def kind_heat(self) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
        """Heat per phase and element kind, summed over the elements of each kind.

        Returns
        -------
        phases, kinds : list of str
        vibration, rolling : ndarray, shape (n_phase, n_kind)
            Vibration heat and rolling-resistance heat [J].
        """
        rows = self.phase_rows()
        phases = list(dict.fromkeys(row["phase"] for row in rows))
        kinds = list(dict.fromkeys(self.kinds))
        vib = np.zeros((len(phases), len(kinds)))
        rr = np.zeros_like(vib)
        for row in rows:
            i, k = phases.index(row["phase"]), kinds.index(row["kind"])
            vib[i, k] += row["vibration_J"]
            rr[i, k] += row["rolling_J"]
        return phases, kinds, vib, rr

    def event_rows(self) -> list[dict[str, Any]]:
        """The rows of ``events.csv``: one per road event and element."""
        from .events import event_rows

        return event_rows(self.scenario, self.method, self.names, self.kinds, self.events)

    def trace_rows(self) -> Iterator[dict[str, Any]]:
        """Tidy rows of the temperature traces, one per sample and element (a generator: a
        long drive is written without holding every row)."""
        h = self.history
        for k in range(h.time.size):
            for j, name in enumerate(self.names):
                yield {
                    "scenario": self.scenario,
                    "method": self.method,
                    "time_s": float(h.time[k]),
                    "speed_kmh": float(h.speed[k] * 3.6),
                    "rpm": float(self.rpm[k]),
                    "element": name,
                    "kind": self.kinds[j],
                    "temperature_C": float(h.temperature[k, j]),
                    "vibration_W": float(self.vibration_power[k, j]),
                    "rolling_W": float(self.rolling_power[k, j]),
                }


def _rolling(model: DriveModel, t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rolling-resistance heat [W] at the samples and its exact cumulative integral [J]."""
    P = model.spec.c_rr * np.outer(v, model.normal_load)
    E = np.concatenate(
        [np.zeros((1, P.shape[1])), np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t)[:, None], axis=0)]
    )
    return P, E


def _notes(model: DriveModel) -> tuple[str, ...]:
    sp = model.spec
    notes = [
        "thermal nodes, bay air and temperature laws are estimates (sources in the [drive] "
        "table's documentation), not measurements",
        f"tyre heat = vibration damping heat + rolling resistance C_rr F_z v (C_rr = "
        f"{sp.c_rr:g}, F_z the static load of each tyre)",
        "tyre coefficients are held constant with temperature",
    ]
    if "mount" in model.kinds and model.powertrain in ("ice", "em"):
        notes.append(
            "the mounts' bay air is at its warm value from the start (after a cold "
            "start the real bay warms over 10–20 min: early mount temperatures are "
            "overstated)"
        )
        notes.append(
            "rise from vibration = the drive's temperature less that of the same drive without "
            "vibration heat (start, air and rolling resistance alone); a mount's temperature "
            "is mostly its assumed bay air, its rise the vibration's own share"
        )
    if model.powertrain == "ice":
        notes.append("engine speed from a speed-based gear schedule (idle at standstill)")
    elif model.powertrain == "em":
        notes.append(
            f"motor speed through one reduction {model.motor_ratio:.4g}:1 and rolling "
            f"radius {sp.wheel_radius:g} m"
        )
    if model.step_note:
        notes.append(model.step_note)
    if model.scenario.road.kind == "paper":
        notes.append(
            "the paper's road law (A0 + B0 f)/v grows without bound as the speed falls; "
            f"below {SPEED_MIN:g} m/s the heat is interpolated to standstill"
        )
    return tuple(notes)


def _result(
    model: DriveModel,
    method: str,
    hist: TemperatureHistory,
    vib: np.ndarray,
    heat_map: HeatMap | None,
    extra: Sequence[str] = (),
    events: Sequence[Any] = (),
    *,
    path_map: PathMap | None = None,
    source_power: np.ndarray | None = None,
) -> DriveResult:
    t, v = hist.time, hist.speed
    rr, rr_E = _rolling(model, t, v)
    # the same drive without vibration heat: the rise vibration causes over what the start,
    # the air and rolling resistance give anyway (the mounts' bay air is an assumption)
    base = simulate_temperatures(
        t, v, rr, model.nodes, model.T0, max_temperature=model.spec.t_max
    ).temperature
    return DriveResult(
        scenario=model.scenario.name,
        powertrain=model.powertrain,
        method=method,
        cycle=model.cycle,
        history=hist,
        kinds=model.kinds,
        vibration_power=vib,
        rolling_power=rr,
        rolling_heat=rr_E,
        rpm=shaft_rpm(model, v),
        limits=model.limits,
        damping_end=damping_factors(model, hist.final),
        damping_start=damping_factors(model, hist.temperature[0]),
        heat_map=heat_map,
        notes=_notes(model)
        + tuple(extra)
        + ((REACTION_NOTE,) if "torque" in (f.name for f in model.vehicle.forces) else ()),
        events=tuple(events),
        baseline=base,
        path_map=path_map,
        source_power=source_power,
        reaction_power=reaction_heat(model, t)[:, list(model.thermal)],
    )
