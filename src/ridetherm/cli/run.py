"""``ridetherm run``: one scenario file, its table, ``summary.csv`` and ``results.nc`` (with
the power histories, for ``ridetherm report``).
"""

from __future__ import annotations

from typing import Annotated

import typer
from rich.text import Text

from .common import (
    MemoryOpt,
    OutOpt,
    OverwriteAnyOpt,
    OverwriteOpt,
    ScenarioArg,
    UnsafeOpt,
    claim_out,
    fmt,
    out,
    pct,
    progress_bar,
    sizes,
    styled,
    table,
    warn,
)
from .outputs import (
    histories_csv,
    print_assumptions,
    print_checks,
    print_review,
    reviews_of,
    write_inputs,
    write_results,
)

__all__ = ["run"]


def run(
    scenario: ScenarioArg,
    folder: OutOpt = None,
    overwrite: OverwriteOpt = False,
    overwrite_any: OverwriteAnyOpt = False,
    histories: Annotated[
        bool, typer.Option("--histories", help="Also write the time histories (histories.csv).")
    ] = False,
    plots: Annotated[bool, typer.Option(help="Write the power figures.")] = True,
    unsafe: UnsafeOpt = False,
    adaptive: Annotated[
        float,
        typer.Option(
            help="Cross-check the first SECONDS against scipy's adaptive DOP853 solver "
            "(slow: about 10 s per simulated second). 0 = off.",
            metavar="SECONDS",
            min=0.0,
        ),
    ] = 0.0,
    memory_budget: MemoryOpt = None,
    by_source: Annotated[
        bool,
        typer.Option(
            "--by-source",
            help="Also split each element's heat by source — road, the drive unit's torque "
            "reaction, the powertrain's orders — one run per source (heat_by_source.csv).",
        ),
    ] = False,
) -> None:
    """Run one scenario file: print its table and write summary.csv and results.nc.

    results.nc holds the results with their provenance and the power histories, for
    `ridetherm report FOLDER`. The scenario format is documented in
    docs/scenario-format.md; ready files are in scenarios/.
    """
    from ..analysis.ride import weighting_bytes
    from ..analysis.thermal import SUMMARY_COLUMNS, summary_rows
    from ..errors import InputError
    from ..io.scenario import load_scenario
    from ..solve.engine import ratio
    from ..solve.resources import check_needs, history_needs
    from ..studies.compare import kind_totals
    from ..studies.run import adaptive_check, run_scenarios, step_check

    s = load_scenario(scenario)
    check_needs(
        history_needs(
            1,
            s.solver.steps,
            s.solver.substeps,
            *sizes(s),
            csv=histories,
            figures=plots,
            # the ride columns of summary.csv weight each run's record (add_ride_columns)
            ride=weighting_bytes(s.solver.steps + 1, 1.0 / s.solver.dt),
            dt=s.solver.dt,
        ),
        memory_budget,
    )
    if adaptive > s.solver.steps * s.solver.dt:
        raise InputError(
            "--adaptive",
            adaptive,
            f"<= the record length {s.solver.steps * s.solver.dt:g} s",
            "cross-check a part of the record",
        )
    with claim_out(folder, "run", overwrite=overwrite, overwrite_any=overwrite_any) as dest:
        cb, stop = progress_bar(
            s.solver.steps * s.solver.substeps, "integrating", threshold=2_000_000
        )
        try:
            study = run_scenarios([s], progress=cb, unsafe=unsafe)
        finally:
            stop()
        for n in study.notes:
            out.print(n)
        for w in study.warnings:
            warn(w)
        study.raise_on_failure()
        rows = summary_rows(study.results, study.names, study.powertrains)
        from ..analysis.ride_metrics import RIDE_COLUMNS, add_ride_columns

        rows = add_ride_columns(
            rows, [c.vehicle for c in study.cases], study.results, study.solver.dt
        )
        dest.write_csv("summary.csv", rows, (*SUMMARY_COLUMNS, *RIDE_COLUMNS, "status"))
        write_inputs(dest, study.scenarios)
        if histories:
            dest.write("histories.csv", histories_csv(study))
        out.print(
            table(
                f"{s.name} — dissipated power",
                ("element", "RMS [W]", "mean [W]", "energy [J]"),
                [
                    (r["element"], fmt(r["rms_W"]), fmt(r["mean_W"]), fmt(r["energy_J"]))
                    for r in rows
                ],
                right=("RMS [W]", "mean [W]", "energy [J]"),
            )
        )
        totals = kind_totals(study.results, [study.cases[0].vehicle.element_kinds])
        if any(c > 1 for c in totals.count[0]):
            out.print(
                table(
                    f"{s.name} — totals per element kind",
                    ("kind", "elements", "RMS of the total [W]", "mean [W]", "energy [J]"),
                    [
                        (
                            k,
                            str(int(totals.count[0, j])),
                            fmt(totals.rms[0, j]),
                            fmt(totals.mean[0, j]),
                            fmt(totals.energy[0, j]),
                        )
                        for j, k in enumerate(totals.kinds)
                    ],
                    right=("elements", "RMS of the total [W]", "mean [W]", "energy [J]"),
                )
            )
        reviews = reviews_of(study)  # printed here, saved in results.nc
        print_review(study, reviews)
        from ..studies.roads import ROAD_COLUMNS, describe, road_summary

        road = road_summary(s, study.solver)
        dest.write_csv("road.csv", road.rows(), ROAD_COLUMNS)
        out.print(styled(describe(road), "dim"))
        if s.road.events:
            from ..analysis.events import EVENT_COLUMNS, event_peaks

            r0, c0 = study.results[0], study.cases[0]
            assert r0.q is not None and r0.v is not None
            assert r0.road is not None and r0.road_rate is not None
            peaks = event_peaks(c0.vehicle, r0.t, r0.q[0], r0.v[0], r0.road[0], r0.road_rate[0])
            dest.write_csv("events.csv", peaks.rows(), EVENT_COLUMNS)
            out.print(
                table(
                    f"{s.name} — over the run with its {len(s.road.events)} road event(s)",
                    ("element", "peak power [W]", "at [s]", "peak force [N]", "travel [mm]"),
                    [
                        (
                            r["element"],
                            fmt(r["peak_power_W"]),
                            fmt(r["peak_power_time_s"]),
                            fmt(r["peak_force_N"]),
                            fmt(1e3 * float(r["travel_m"])),  # type: ignore[arg-type]
                        )
                        for r in peaks.rows()
                    ],
                    right=("peak power [W]", "at [s]", "peak force [N]", "travel [mm]"),
                )
            )
        if by_source:
            _by_source(dest, s, study.results[0].mean[0])
        check = step_check(study)
        print_checks(study, check)
        print_assumptions(study.scenarios)
        write_results(dest, study, check=check, reviews=reviews)
        if plots:
            from ..present.figures import study_figures

            for f in study_figures(study, None):
                dest.write(f.filename, f.png)
        if adaptive > 0:
            fixed, ad = adaptive_check(study.cases[0], study.solver, duration=adaptive)
            fixed.raise_on_failure()
            r = study.results[0]
            a_rows = []
            for i, el in enumerate(r.element_names):
                e0, e1 = fixed.energy[0, i], ad["energy"][i]
                a_rows.append((el, fmt(e0), fmt(e1), pct(float(ratio(e0, e1)) - 1.0)))
            cols = ("element", "energy RK4 [J]", "energy DOP853 [J]", "difference")
            out.print(
                table(
                    f"Adaptive cross-check (DOP853, rtol 1e-9), first {adaptive:g} s",
                    cols,
                    a_rows,
                    right=cols[1:],
                )
            )
            if not ad["success"]:
                warn(f"DOP853: {ad['message']}")
        out.print(Text.assemble("Results written to ", styled(str(dest.path), "bold")))


def _by_source(dest: object, s: object, whole: object) -> None:
    """Print and write (``heat_by_source.csv``) each element's heat by source."""
    from ..studies.sources import heat_by_source

    h = heat_by_source(s, whole=whole)  # type: ignore[arg-type]
    rows = h.rows()
    cols = tuple(rows[0])
    dest.write_csv("heat_by_source.csv", rows, cols)  # type: ignore[attr-defined]
    out.print(
        table(
            f"{h.name} — mean heat by source (each source run alone)",
            cols,
            [tuple(r["element"] if c == "element" else fmt(r[c]) for c in cols) for r in rows],
            right=cols[1:],
        )
    )
    out.print(
        styled(
            "residual: the run with every input less the sum of the sources' (their cross "
            "terms, and for nonlinear elements how far they are from adding up)",
            "dim",
        )
    )
