"""``ridetherm drive``: element temperatures over a drive cycle, for one or more scenarios."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from .common import (
    MemoryOpt,
    OutOpt,
    OverwriteAnyOpt,
    OverwriteOpt,
    PlotsOpt,
    SchedulerOpt,
    UnsafeOpt,
    WorkersOpt,
    check_scheduler,
    claim_out,
    fmt,
    out,
    progress_bar,
    styled,
    table,
    warn,
)

__all__ = ["drive"]

SUMMARY_COLUMNS = (
    "scenario",
    "method",
    "element",
    "kind",
    "start_C",
    "peak_C",
    "final_C",
    "no_vibration_peak_C",
    "vibration_rise_peak_K",
    "limit_C",
    "time_above_limit_s",
    "vibration_heat_J",
    "torque_reaction_heat_J",
    "road_heat_J",
    "powertrain_orders_heat_J",
    "source_residual_J",
    "rolling_heat_J",
    "heat_to_air_J",
    "stored_J",
    "c_linear_over_ref",
    "c_quadratic_over_ref",
)
PHASE_COLUMNS = (
    "scenario",
    "method",
    "phase",
    "start_s",
    "end_s",
    "element",
    "kind",
    "vibration_J",
    "rolling_J",
    "heat_to_air_J",
    "stored_J",
)
TRACE_COLUMNS = (
    "scenario",
    "method",
    "time_s",
    "speed_kmh",
    "rpm",
    "element",
    "kind",
    "temperature_C",
    "vibration_W",
    "rolling_W",
)
MAP_COLUMNS = (
    "scenario",
    "road_class",
    "speed_m_s",
    "shaft_rpm",
    "temperature_C",
    "element",
    "mean_W",
)
COMPARE_COLUMNS = (
    "scenario",
    "element",
    "kind",
    "until_s",
    "final_quasi_C",
    "final_cosim_C",
    "rise_cosim_K",
    "difference_K",
    "difference_pct_of_rise",
)


def _parse_limits(items: list[str]) -> dict[str, object]:
    from ..errors import InputError

    out_: dict[str, object] = {}
    for text in items:
        if "=" not in text:
            raise InputError(
                "--limit",
                text,
                "ELEMENT=°C, e.g. suspension=110 or mount='90 °C'",
                "name an element kind or an element",
            )
        name, value = (x.strip() for x in text.split("=", 1))
        try:
            out_[name] = float(value)
        except ValueError:
            out_[name] = value  # a string with a unit, converted by the schema
    return out_


#: The [drive] fields of a constant-speed drive, with the option that gives each.
_CONSTANT_FIELDS = (("speed", "--speed"), ("duration", "--duration"))
#: An example value of each, as the command line takes it (units as in a scenario).
_EXAMPLE = {"speed": "100km/h", "duration": "30min"}


def _effective(
    path: Path,
    cycle: str | None,
    constant: dict[str, str | None],
    limits: dict[str, object],
):
    """The scenario of ``path`` with its effective [drive] table: the file's, with the
    command's options over it (named as such in the scenario's sources), validated once like
    the file.

    The file's table is laid under the options before it is validated, so that ``--cycle
    constant`` can take its speed and duration from the file's [drive] table (which, read
    alone, refuses them without ``cycle = 'constant'``) or from ``--speed`` and
    ``--duration``; a constant drive's speed and duration in the file are dropped when
    ``--cycle`` names another cycle, since they belong to the cycle it replaces.

    Parameters
    ----------
    path : Path
        The scenario file.
    cycle : str or None
        ``--cycle``.
    constant : dict
        ``{"speed": --speed, "duration": --duration}``: text with a unit as in a scenario
        ("100 km/h", "30 min"; a plain number is in m/s and s), or None where not given.
    limits : dict
        ``--limit`` values by element or kind.

    Raises
    ------
    InputError
        ``--speed`` or ``--duration`` without a constant-speed drive, or missing with one
        (naming the option and the file's field that could give it instead), or a value out
        of the field's range or of the wrong dimension (naming the option).
    """
    from ..errors import InputError
    from ..io.files import parse_toml, read_text
    from ..io.scenario import parse_scenario

    data = parse_toml(read_text(path, what="SCENARIO"), source=path.name)
    if not isinstance(data.get("drive", {}), dict) or not isinstance(data.get("sources", {}), dict):
        return parse_scenario(data, source=path.name)  # refused as the file's own error
    given = dict(data.get("drive", {}))
    sources = dict(data.get("sources", {}))
    file_cycle = given.get("cycle")
    file_constant = isinstance(file_cycle, str) and file_cycle.strip().lower() == "constant"
    if cycle is not None:
        if not cycle.strip():  # not the current folder, which Path("") would name
            raise InputError(
                "--cycle",
                cycle,
                "'wltc3b', 'udds', 'hwfet', 'constant' or the path of a CSV file",
                "name a cycle",
            )
        key = cycle.strip().lower()
        p = Path(cycle)
        shipped = key in ("wltc3b", "udds", "hwfet", "constant")
        given["cycle"] = cycle if shipped or p.is_absolute() else str(Path.cwd() / p)
        sources["drive.cycle"] = "command line (--cycle)"
        if file_constant and key != "constant":
            for name, _ in _CONSTANT_FIELDS:  # the replaced constant drive's own settings
                given.pop(name, None)
                sources.pop(f"drive.{name}", None)
    effective = given.get("cycle", "wltc3b")
    is_constant = isinstance(effective, str) and effective.strip().lower() == "constant"
    for name, option in _CONSTANT_FIELDS:
        value = constant.get(name)
        if value is not None and not is_constant:
            raise InputError(
                option,
                value,
                f"given only with a constant-speed drive (the cycle is {effective!r})",
                f"add --cycle constant, or drop {option}",
            )
        if value is not None:
            given[name] = value
            sources[f"drive.{name}"] = f"command line ({option})"
        elif is_constant and given.get(name) is None:
            raise InputError(
                option,
                None,
                f"given with --cycle constant: the drive's {name}, as {option} or as {name} "
                f"in the [drive] table of {path.name}",
                f"add e.g. {option} {_EXAMPLE[name]}",
            )
    if limits:
        own = given.get("limits")
        given["limits"] = {**(own if isinstance(own, dict) else {}), **limits}
        sources["drive.limits"] = "command line (--limit) over the scenario's"
    data["drive"] = given
    if sources:
        data["sources"] = sources
    cyc = given.get("cycle")
    if isinstance(cyc, str) and any(not c.isprintable() for c in cyc):
        # a path no file system holds (a NUL stops the operating system's own look-up)
        raise InputError(
            "--cycle" if cycle is not None else f"{path.name}: drive.cycle",
            cyc,
            "'wltc3b', 'udds', 'hwfet', 'constant' or the path of a CSV file (printable "
            "characters only)",
            "check the name",
        )
    try:
        return parse_scenario(data, source=path.name)
    except InputError as e:
        for name, option in _CONSTANT_FIELDS:
            if not e.field.endswith(f"drive.{name}"):
                continue
            if constant.get(name) is not None:  # a value the command line gave: its option
                raise InputError(
                    option, constant[name], e.allowed, f"give e.g. {option} {_EXAMPLE[name]}"
                ) from None
            if not is_constant:  # the file's, without a constant-speed drive
                raise InputError(
                    e.field, e.value, e.allowed, f"{e.fix}, or pass --cycle constant"
                ) from None
        if cycle is not None and e.field.endswith("drive.cycle"):  # the command line's
            raise InputError("--cycle", e.value, e.allowed, e.fix) from None
        option = _limit_option(e, limits)
        if option is not None:
            raise InputError(
                option, e.value, e.allowed, "give e.g. --limit suspension=110"
            ) from None
        raise


def _limit_option(e, limits: dict[str, object]) -> str | None:
    """``--limit NAME`` if the refused value is one the command line's ``--limit`` gave (the
    schema names it ``limits.NAME``, or ``drive.limits`` for a limit above ``t_max``)."""
    if not limits or "limits" not in e.field:
        return None
    key = e.field.split("limits", 1)[1].lstrip(".")
    if key in limits:
        return f"--limit {key}"
    given = [v for v in limits.values()]
    try:
        if any(v == e.value or float(v) == float(e.value) for v in given):
            return "--limit"
    except (TypeError, ValueError):
        pass
    return None


def _check_limit_names(model, limits: dict[str, object]) -> None:
    from ..errors import InputError

    known = set(model.names) | set(model.kinds)
    for name in limits:
        if name not in known:
            raise InputError(
                "--limit",
                name,
                "an element kind ("
                + ", ".join(sorted(set(model.kinds)))
                + ") or an element ("
                + ", ".join(model.names)
                + ")",
            )


def _print_summary(r) -> None:
    rows = []
    for row in r.summary_rows():
        rows.append(
            (
                row["element"],
                f"{row['start_C']:.1f}",
                f"{row['peak_C']:.1f}",
                f"{row['final_C']:.1f}",
                f"{row['vibration_rise_peak_K']:.2f}",
                fmt(row["limit_C"]),
                fmt(row["time_above_limit_s"]),
                fmt(row["vibration_heat_J"] / 1e3),
                fmt(row["rolling_heat_J"] / 1e3),
                f"{row['c_linear_over_ref']:.3f}" if row["kind"] != "tyre" else "—",
            )
        )
    cols = ("element", "start", "peak", "final", "rise", "limit", "above", "vib.", "roll.", "c/c₀")
    out.print(
        table(
            f"{r.scenario} ({r.powertrain}) over {r.cycle.name}, {r.method}: temperatures "
            "[°C], the largest rise from vibration over the same drive without it [K], time "
            "above the limit [s], heat from vibration and from rolling resistance [kJ], "
            "damping c/c_ref at the end",
            cols,
            rows,
            right=cols[1:],
        )
    )


def _print_sources(r) -> None:
    by = r.source_heat
    if by is None:
        return
    rows = []
    for j, row in enumerate(r.summary_rows()):
        whole = row["vibration_heat_J"]
        rows.append(
            (
                row["element"],
                fmt(by[0, j] / 1e3),
                fmt(row["torque_reaction_heat_J"] / 1e3),
                fmt(by[1, j] / 1e3),
                fmt(by[2, j] / 1e3),
                fmt(whole / 1e3),
                f"{100 * by[2, j] / whole:+.2f}" if whole > 0 else "—",
            )
        )
    cols = ("element", "road", "torque", "orders", "residual", "whole", "residual [%]")
    out.print(
        table(
            f"{r.scenario} over {r.cycle.name}: vibration heat by source [kJ] (road alone, "
            "the drive unit's torque reaction quasi-static, the powertrain's orders alone; "
            "residual: what the parts do not add up to, for nonlinear elements)",
            cols,
            rows,
            right=cols[1:],
        )
    )


def _print_events(r) -> None:
    if not r.events:
        return
    rows = [
        (
            f"{x['event']} {x['event_kind']}",
            fmt(x["time_s"]),
            fmt(x["speed_kmh"]),
            x["element"],
            fmt(x["energy_J"]),
            fmt(x["peak_power_W"]),
            fmt(x["peak_force_N"]),
            fmt(1e3 * x["travel_m"]),
            f"{x['temperature_before_C']:.2f}",
            fmt(x["spike_K"]),
        )
        for x in r.event_rows()
    ]
    cols = (
        "event",
        "t [s]",
        "v [km/h]",
        "element",
        "energy [J]",
        "peak power [W]",
        "peak force [N]",
        "travel [mm]",
        "before [°C]",
        "spike [K]",
    )
    out.print(
        table(
            f"{r.scenario} over {r.cycle.name}, {r.method}: road events — extra heat (with "
            "minus without the event), peaks over the event's run, the jump ΔT = E/C",
            cols,
            rows,
            right=(*cols[1:3], *cols[4:]),
        )
    )


def _print_phases(results) -> None:
    rows = []
    for r in results:
        phases, kinds, vib, rr = r.kind_heat()
        for i, ph in enumerate(phases):
            for k, kind in enumerate(kinds):
                rows.append((r.scenario, ph, kind, fmt(vib[i, k] / 1e3), fmt(rr[i, k] / 1e3)))
    cols = ("scenario", "phase", "kind", "vibration [kJ]", "rolling [kJ]")
    out.print(table("Heat per phase (all elements of a kind)", cols, rows, right=cols[3:]))


def _map_rows(r) -> list[dict]:
    hm = r.heat_map
    rows = []
    for c, klass in enumerate(hm.classes):
        for i, v in enumerate(hm.speeds):
            for j, T in enumerate(hm.temperatures):
                for e, name in enumerate(hm.element_names):
                    rows.append(
                        {
                            "scenario": r.scenario,
                            "road_class": klass,
                            "speed_m_s": float(v),
                            "shaft_rpm": float(hm.rpm[i]),
                            "temperature_C": float(T),
                            "element": name,
                            "mean_W": float(hm.power[c, i, j, e]),
                        }
                    )
    return rows


def drive(
    scenarios: Annotated[
        list[Path], typer.Argument(help="Scenario TOML files, e.g. an ICE and an EV car.")
    ],
    cycle: Annotated[
        str | None,
        typer.Option(
            "--cycle",
            metavar="CYCLE",
            help="wltc3b, udds, hwfet, constant (with --speed and --duration, or the "
            "[drive] speed and duration) or a CSV file (time_s and speed_kmh or "
            "speed_mps). Default: each scenario's [drive] cycle, else wltc3b.",
        ),
    ] = None,
    speed: Annotated[
        str | None,
        typer.Option(
            "--speed",
            metavar="SPEED",
            help="Speed of a constant-speed drive (--cycle constant), e.g. 100km/h; a plain "
            "number is in m/s. Default: the scenario's [drive] speed.",
            show_default=False,
        ),
    ] = None,
    duration: Annotated[
        str | None,
        typer.Option(
            "--duration",
            metavar="DURATION",
            help="Duration of a constant-speed drive (--cycle constant), e.g. 30min; a plain "
            "number is in s. Default: the scenario's [drive] duration.",
            show_default=False,
        ),
    ] = None,
    limit: Annotated[
        list[str] | None,
        typer.Option(
            "--limit",
            metavar="ELEMENT=°C",
            help="Temperature limit of an element "
            "kind (tyre, suspension, mount) or of one element, e.g. "
            "--limit suspension=110. Repeatable.",
        ),
    ] = None,
    cosim: Annotated[
        bool,
        typer.Option(
            "--cosim",
            help="Also run the direct co-simulation (vibration "
            "windows in sequence along the drive) and compare.",
        ),
    ] = False,
    folder: OutOpt = None,
    overwrite: OverwriteOpt = False,
    overwrite_any: OverwriteAnyOpt = False,
    plots: PlotsOpt = True,
    unsafe: UnsafeOpt = False,
    memory_budget: MemoryOpt = None,
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
) -> None:
    """Temperatures of every tyre, damper and mount over a drive cycle, with damping that
    fades as it warms.

    The heat of each element comes from short vibration runs over a map of speed ×
    temperature (engine speed through the gear schedule, motor speed through its reduction,
    the road re-evaluated at each speed), interpolated along the cycle; one thermal node per
    element integrates it, tyres with their rolling-resistance heat. Prints and writes, per
    scenario: peak and final temperature, time above the limit, heat per element and phase
    (vibration and rolling resistance apart), each element's vibration heat by source (road,
    torque reaction, powertrain orders, and the residual the parts leave), the damping fade
    at the end (c/c_ref). Writes
    summary.csv, phases.csv, temperatures.csv, heatmap.csv, drive-SCENARIO.nc, the inputs,
    and the figures; with --cosim also cosim.csv and cosim-SCENARIO.nc. A road with events
    ([road] events): each is met where the cycle's distance reaches its `at`, its extra heat
    (a short run with it minus one without) put into each element as a jump ΔT = E/C;
    events.csv gives per event and element the time, speed, energy, peaks, travel, the
    temperature before and the spike.
    """
    from ..errors import InputError
    from ..solve.resources import check_needs
    from ..studies.batch import Execution
    from ..studies.drive import (
        build_heat_map,
        compare_methods,
        drive_cosim,
        drive_dataset,
        drive_needs,
        drive_quasi_steady,
        map_runs,
        setup_drive,
    )
    from .outputs import write_inputs

    # the heat maps' short runs in chunks of 64 (a map holds hundreds) on Dask workers
    check_scheduler(scheduler)
    run = Execution(workers=workers, scheduler=scheduler, chunk_runs=64)

    limits = _parse_limits(limit or [])
    constant = {"speed": speed, "duration": duration}
    effective = [(p, _effective(p, cycle, constant, limits)) for p in scenarios]
    names = [s.name for _, s in effective]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError("SCENARIO", dup, "scenarios of distinct names", "rename one")
    try:
        models = [setup_drive(s, base=p.parent) for p, s in effective]
    except InputError as e:  # the cycle the command line named: named as its option
        if cycle is None or not e.field.startswith("cycle"):
            raise
        raise InputError("--" + e.field, e.value, e.allowed, e.fix) from None
    for m in models:
        _check_limit_names(m, limits)
    needs = [n for m in models for n in drive_needs(m, cosim=cosim)]
    check_needs([*needs, *run.needs()], memory_budget)  # with the local workers'
    with claim_out(folder, "drive", overwrite=overwrite, overwrite_any=overwrite_any) as dest:
        results, pairs, compare = [], [], []
        for m in models:
            cb, stop = progress_bar(
                map_runs(m) * (m.solver.steps + m.settle_steps),
                f"{m.scenario.name}: heat map",
                threshold=0,
            )
            try:
                hm = build_heat_map(m, progress=cb, unsafe=unsafe, execution=run)
            finally:
                stop()
            cb, stop = progress_bar(
                m.cycle.time.size, f"{m.scenario.name}: temperatures", threshold=600
            )
            try:
                r = drive_quasi_steady(m, hm, progress=cb, execution=run, by_source=True)
            finally:
                stop()
            results.append(r)
            for w in hm.warnings:
                warn(f"{m.scenario.name}: {w}")
            if cosim:
                cb, stop = progress_bar(
                    m.cycle.time.size, f"{m.scenario.name}: co-simulation", threshold=60
                )
                try:
                    c = drive_cosim(m, progress=cb)
                finally:
                    stop()
                pairs.append((r, c))
                compare += compare_methods(r, c)
        every = [r for r in results] + [c for _, c in pairs]
        dest.write_csv(
            "summary.csv", (row for r in every for row in r.summary_rows()), SUMMARY_COLUMNS
        )
        dest.write_csv("phases.csv", (row for r in every for row in r.phase_rows()), PHASE_COLUMNS)
        dest.write_csv(
            "temperatures.csv", (row for r in results for row in r.trace_rows()), TRACE_COLUMNS
        )
        dest.write_csv("heatmap.csv", (row for r in results for row in _map_rows(r)), MAP_COLUMNS)
        for r in results:
            ds = drive_dataset(r)
            dest.write(f"drive-{r.scenario}.nc", bytes(ds.to_netcdf(engine="scipy")))
        for _, c in pairs:
            dest.write(f"cosim-{c.scenario}.nc", bytes(drive_dataset(c).to_netcdf(engine="scipy")))
        if compare:
            dest.write_csv("cosim.csv", compare, COMPARE_COLUMNS)
        if any(r.events for r in every):
            from ..studies.drive.events import EVENT_COLUMNS

            dest.write_csv(
                "events.csv", (row for r in every for row in r.event_rows()), EVENT_COLUMNS
            )
        write_inputs(dest, [s for _, s in effective])
        for r in results:
            _print_summary(r)
            _print_sources(r)
        for r in every:
            _print_events(r)
        _print_phases(results)
        if compare:
            rows = [
                (
                    x["scenario"],
                    x["element"],
                    fmt(x["final_quasi_C"]),
                    fmt(x["final_cosim_C"]),
                    fmt(x["rise_cosim_K"]),
                    fmt(x["difference_pct_of_rise"]),
                )
                for x in compare
            ]
            cols = (
                "scenario",
                "element",
                "quasi-steady [°C]",
                "co-simulation [°C]",
                "rise [K]",
                "difference [% of rise]",
            )
            out.print(
                table(
                    "Quasi-steady (heat and path maps) against the co-simulation (final °C)",
                    cols,
                    rows,
                    right=cols[2:],
                )
            )
        for note in dict.fromkeys(n for r in every for n in r.notes):
            out.print(styled(f"• {note}", "dim"))
        if plots:
            from ..present.drive import drive_figures

            for f in drive_figures(results, pairs):
                dest.write(f.filename, f.png)
        out.print(Text.assemble("Results written to ", styled(str(dest.path), "bold")))
