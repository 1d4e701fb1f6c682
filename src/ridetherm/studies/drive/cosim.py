"""The co-simulation that cross-checks the quasi-steady drive: vibration windows in sequence
along the cycle with every element at its own current temperature, temperatures updated
between batches of windows (:func:`drive_cosim`), and the two compared
(:func:`compare_methods`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from ...analysis.temperature import TemperatureHistory, simulate_temperatures
from ...errors import InputError
from .events import _EVENT_NOTE, EventHeat
from .result import DriveResult, _result
from .setup import DriveModel, Progress, _Roads, mean_heat, operating_cases, shaft_rpm, vehicle_at
from .torque import reaction_heat

__all__ = ["compare_methods", "drive_cosim"]


def drive_cosim(
    model: DriveModel,
    *,
    until: float | None = None,
    progress: Progress | None = None,
) -> DriveResult:
    """Temperatures over the drive by vibration windows in sequence (the cross-check).

    At every cycle sample a vibration window at that speed and shaft speed, every element at
    its own current temperature, on the stretch of road the car meets then: the window of
    sample ``t_k`` averages the road's time ``[t_k − w/2, t_k + w/2]`` (``w`` =
    ``cosim.window``, by default the cycle's sample step, so that the windows of consecutive
    samples tile the road met along the drive). The windows of ``cosim.update`` seconds of
    drive form one batch, after which the temperatures are integrated over those seconds and
    the properties updated. Each window restarts from rest, its road ``map.settle`` (at
    least :data:`COSIM_SETTLE`) seconds earlier, and leaves the settling part out (see the
    module notes).

    Parameters
    ----------
    model : DriveModel
    until : float, optional
        End of the co-simulation [s] (default ``cosim.until``, else the whole drive).
    progress : callable, optional
        ``progress(done, total)`` in cycle samples.

    Returns
    -------
    DriveResult
    """
    c = model.cycle
    end = until if until is not None else model.spec.cosim.until
    t_end = c.time[-1] if end is None else min(c.time[0] + float(end), c.time[-1])
    n = int(np.searchsorted(c.time, t_end, side="right"))
    if n < 2:
        raise InputError(
            "drive.cosim.until", end, f">= the cycle's first step ({c.time[1] - c.time[0]:g} s)"
        )
    cm = _cosim_model(model)
    settle = cm.settle_steps * cm.solver.dt
    t, v = c.time[:n], c.speed[:n]
    rpm = shaft_rpm(cm, v)
    rr = cm.spec.c_rr * np.outer(v, cm.normal_load)
    reaction = reaction_heat(cm, t)[:, list(cm.thermal)]  # the unit's torque, quasi-static
    road_time = t - 0.5 * cm.window - settle  # the averaged part is centred on the sample
    roads = _Roads(cm)
    th = list(cm.thermal)
    T_now = cm.T0.copy()
    parts: list[TemperatureHistory] = []
    vib = np.zeros((n, len(th)))
    # the road's events, on the road met then; their runs are of their own length, led in
    # by map.settle as the quasi-steady drive's (a window's settling is not theirs)
    kicks = EventHeat(model, road_time=True)
    met = [p for p in cm.events if p.time <= t[-1]]
    a = 0
    while a < n - 1:
        b = int(np.searchsorted(t, t[a] + cm.spec.cosim.update + 1e-9, side="right")) - 1
        b = min(max(b, a + 1), n - 1)
        idx = np.arange(a, b + 1)
        cases = operating_cases(
            cm,
            vehicle_at(cm, T_now),
            v[idx],
            cm.sample_class[idx],
            rpm=rpm[idx],
            road_time=road_time[idx],
            roads=roads,
        )
        labels = [f"t = {t[k]:g} s (v = {v[k]:.3g} m/s)" for k in idx]
        P = mean_heat(cm, cases, labels)[:, th] + reaction[idx]
        vib[a : b + 1] = P  # a block's first row replaces the previous block's last
        here = [p for p in met if (t[a] < p.time or a == 0) and p.time <= t[b]]
        h = simulate_temperatures(
            t[idx],
            v[idx],
            P + rr[idx],
            cm.nodes,
            T_now,
            max_temperature=cm.spec.t_max,
            impulses=kicks.impulses(tuple(here)),
        )
        parts.append(h)
        T_now = h.final
        a = b
        if progress is not None:
            progress(b, n - 1)
    hist = _join(parts)
    extra = [
        f"co-simulation: per cycle sample one {cm.window:g} s vibration window on the road met "
        f"then (restarted from rest, {settle:g} s settling left out); element properties at "
        f"their own temperatures, updated every {cm.spec.cosim.update:g} s"
    ]
    if cm.events:
        extra.append(_EVENT_NOTE + "; on the stretch of road met then")
    return _result(cm, "co-simulation", hist, vib, None, extra, kicks.events(hist))


#: Settling of each co-simulation window [s], at least (measured on the realistic full cars
#: at 30 m/s against one continuous run over the same road: 1 s windows restarted from rest
#: after 1 s of settling hold 0.1–0.5 % less heat in the dampers, 0.4–0.7 % in the mounts;
#: after 2 s within 0.06 %, after 3 s within 0.05 %; the start's deficit decays as the
#: slowest mode, ζ ≈ 0.12 for a body mode above a damper's knee). A 32 s map run dilutes the
#: same deficit 32-fold, so the map keeps ``map.settle``.
COSIM_SETTLE = 2.0


def _cosim_model(model: DriveModel) -> DriveModel:
    """The model with the co-simulation's window (default: the cycle's median step) and
    settling (``map.settle``, at least :data:`COSIM_SETTLE`), in whole steps of the drive's
    solver (its step refined for high orders, if need be)."""
    w = model.spec.cosim.window
    if w is None:
        w = float(np.median(np.diff(model.cycle.time)))
    dt = model.solver.dt
    settle = max(model.settle_steps, round(COSIM_SETTLE / dt))
    steps = settle + max(1, round(w / dt))
    return replace(model, settle_steps=settle, solver=replace(model.solver, steps=steps))


def _join(parts: Sequence[TemperatureHistory]) -> TemperatureHistory:
    """Histories of consecutive intervals as one (each starts where the previous ends)."""
    p0 = parts[0]
    n_nodes = p0.capacity.size
    time = [p0.time]
    speed, T, P, hin, hout = (
        [p0.speed],
        [p0.temperature],
        [p0.heat_power],
        [p0.heat_in],
        [p0.heat_out],
    )
    for p in parts[1:]:
        off_in, off_out = hin[-1][-1], hout[-1][-1]
        P[-1] = P[-1].copy()
        P[-1][-1] = p.heat_power[0]  # the heat at a boundary is the next interval's start
        time.append(p.time[1:])
        speed.append(p.speed[1:])
        T.append(p.temperature[1:])
        P.append(p.heat_power[1:])
        hin.append(p.heat_in[1:] + off_in)
        hout.append(p.heat_out[1:] + off_out)
    return TemperatureHistory(
        names=p0.names,
        time=np.concatenate(time),
        speed=np.concatenate(speed),
        temperature=np.concatenate(T),
        heat_power=np.concatenate(P),
        heat_in=np.concatenate(hin),
        heat_out=np.concatenate(hout),
        capacity=p0.capacity.copy(),
        ambient=p0.ambient.copy(),
        impulse_time=np.concatenate([p.impulse_time for p in parts]),
        impulse_energy=np.concatenate([p.impulse_energy for p in parts]).reshape(-1, n_nodes),
        impulse_before=np.concatenate([p.impulse_before for p in parts]).reshape(-1, n_nodes),
    )


def compare_methods(quasi: DriveResult, cosim: DriveResult) -> list[dict[str, Any]]:
    """Final temperatures of the quasi-steady drive against the co-simulation's.

    The quasi-steady temperatures are taken at the co-simulation's end time. The difference
    is given in kelvin and as a percentage of the co-simulation's temperature rise.

    Returns
    -------
    list of dict
        One row per element: ``final_quasi_C``, ``final_cosim_C``, ``rise_cosim_K``,
        ``difference_K``, ``difference_pct_of_rise``.
    """
    if quasi.names != cosim.names:
        raise InputError(
            "cosim",
            cosim.names,
            f"the elements of the quasi-steady drive ({', '.join(quasi.names)})",
        )
    t_end = float(cosim.time[-1])
    rows = []
    for j, name in enumerate(quasi.names):
        tq = float(np.interp(t_end, quasi.time, quasi.history.temperature[:, j]))
        tc = float(cosim.history.temperature[-1, j])
        rise = tc - float(cosim.history.temperature[0, j])
        diff = tq - tc
        rows.append(
            {
                "scenario": quasi.scenario,
                "element": name,
                "kind": quasi.kinds[j],
                "until_s": t_end,
                "final_quasi_C": tq,
                "final_cosim_C": tc,
                "rise_cosim_K": rise,
                "difference_K": diff,
                "difference_pct_of_rise": 100 * diff / rise if rise != 0 else "",
            }
        )
    return rows
