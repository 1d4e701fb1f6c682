"""Command-line commands for many runs: ``ridetherm montecarlo`` and ``ridetherm sweep``.

Thin like :mod:`ridetherm.cli`: parse, call :mod:`ridetherm.batch`, print, write. The lead's
``cli.py`` adds them with ``register(app)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

__all__ = ["register"]


def _progress(total_runs: int, label: str, *, min_runs: int = 200):
    """A rich progress bar over runs (quiet for small batches or without a terminal)."""
    from .cli import err_console

    if total_runs < min_runs or not err_console.is_terminal:
        return None, lambda: None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    prog = Progress(
        "[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
        TimeRemainingColumn(), console=err_console, transient=True,
    )  # fmt: skip
    task = prog.add_task(label, total=total_runs)
    prog.start()

    def cb(done: int, total: int) -> None:
        prog.update(task, completed=done)

    return cb, prog.stop


def _save_png(fig, path: Path) -> None:
    import io

    from .output import write_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    write_atomic(path, buf.getvalue())


def _print_warnings(warnings) -> None:
    from .cli import err_console

    for w in warnings:
        err_console.print(f"[yellow]ridetherm: warning:[/yellow] {w}")


def _write_scenario(outdir: Path, s) -> None:
    from .output import write_atomic
    from .scenario import dump_scenario

    write_atomic(outdir / f"{s.name}.toml", dump_scenario(s))


def montecarlo(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file with a random road.")],
    runs: Annotated[int, typer.Option("--runs", help="Number of road realisations (>= 2).")] = 1000,
    seed: Annotated[
        int | None,
        typer.Option(help="Root seed of the phase streams. Default: the scenario's road.seed."),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Folder for the results. Default: a new folder ./ridetherm-out/montecarlo-<time>.",
            show_default=False,
        ),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace earlier results in --out (atomically).")
    ] = False,
    plots: Annotated[bool, typer.Option(help="Write montecarlo.png (histograms).")] = True,
    unsafe: Annotated[
        bool, typer.Option("--unsafe", help="Run even if the stability pre-check refuses the step.")
    ] = False,
) -> None:
    """How much one road realisation tells: the spread over N random road phase sets.

    Redraws the road phases (eq. 8) N times from independent, reproducible streams
    (numpy SeedSequence(seed).spawn(N)), runs every realisation at full length, and prints per
    element the mean, standard deviation and 95 % interval of the RMS power, mean power and
    energy, with the scenario's own realisation (the single one the paper shows) placed in
    that distribution. Writes montecarlo.csv (statistics), runs.csv (every run) and the
    scenario file.
    """
    from .batch import MONTECARLO_COLUMNS, monte_carlo
    from .cli import _fmt, out_console
    from .errors import SimulationError
    from .output import prepare_out, write_csv
    from .scenario import load_scenario

    s = load_scenario(scenario)
    outdir = prepare_out(out, "montecarlo", overwrite=overwrite)
    cb, stop = _progress(runs, "realisations")
    try:
        mc = monte_carlo(s, runs, seed=seed, progress=cb, unsafe=unsafe)
    finally:
        stop()
    _print_warnings(mc.warnings)
    n_ok = int(mc.success.sum())
    if n_ok < 2:
        b = int(np.flatnonzero(~mc.success)[0])
        raise SimulationError(f"only {n_ok} of {mc.runs} runs succeeded; first failure: "
                              f"{mc.messages[b]}")  # fmt: skip
    write_csv(outdir / "montecarlo.csv", mc.rows(), MONTECARLO_COLUMNS)
    run_rows = []
    for b in range(mc.runs):
        ok = bool(mc.success[b])
        for i, el in enumerate(mc.element_names):
            run_rows.append({"run": b, "element": el,
                             "rms_W": float(mc.rms[b, i]) if ok else "",
                             "mean_W": float(mc.mean[b, i]) if ok else "",
                             "energy_J": float(mc.energy[b, i]) if ok else "",
                             "status": "ok" if ok else mc.messages[b]})  # fmt: skip
    write_csv(outdir / "runs.csv", run_rows, ("run", "element", "rms_W", "mean_W", "energy_J",
                                              "status"))  # fmt: skip
    _write_scenario(outdir, s)

    for quantity, title in (("rms", "RMS power [W]"), ("mean", "mean power [W]"),
                            ("energy", "energy [J]")):  # fmt: skip
        st = mc.statistics(quantity)
        t = Table(title=f"{s.name} — {title} over {n_ok} road realisations (seed {mc.seed})",
                  title_justify="left")  # fmt: skip
        for c in ("element", "mean", "std", "95 % interval", "this scenario's road", "percentile"):
            t.add_column(c, justify="left" if c == "element" else "right")
        for i, el in enumerate(mc.element_names):
            t.add_row(el, _fmt(st["mean"][i]), _fmt(st["std"][i]),
                      f"{_fmt(st['p2.5'][i])} … {_fmt(st['p97.5'][i])}",
                      _fmt(st["reference"][i]),
                      f"{st['reference_percentile'][i]:.1f} %")  # fmt: skip
        out_console.print(t)
    out_console.print(
        f"[dim]'this scenario's road': road.seed = {s.road.seed}, the single realisation a "
        "`run` gives (the paper shows one). 95 % interval: 2.5–97.5 % percentiles of the runs; "
        "montecarlo.csv also has the 95 % confidence interval of the mean.[/dim]"
    )
    if n_ok < mc.runs:
        out_console.print(f"[yellow]{mc.runs - n_ok} of {mc.runs} runs diverged[/yellow] and are "
                          "left out (see runs.csv).")  # fmt: skip
    if plots:
        from .plots.sweep import plot_distribution

        _save_png(plot_distribution(mc), outdir / "montecarlo.png")
    out_console.print(f"Results written to [bold]{outdir}[/bold]")


def sweep(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file.")],
    vary: Annotated[
        list[str],
        typer.Option(
            "--vary",
            help="FIELD=START:STOP:COUNT (or FIELD=V1,V2,…), a numeric "
            "scenario field by dotted path, e.g. powertrain.rpm=800:6000:53. Once or "
            "twice.",
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Folder for the results. Default: a new folder ./ridetherm-out/sweep-<time>.",
            show_default=False,
        ),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace earlier results in --out (atomically).")
    ] = False,
    plots: Annotated[bool, typer.Option(help="Write sweep.png.")] = True,
    unsafe: Annotated[
        bool, typer.Option("--unsafe", help="Run even if the stability pre-check refuses the step.")
    ] = False,
) -> None:
    """How the heat moves as the design moves: one or two fields over a grid.

    Every grid point is a full-length run of the scenario with the field(s) replaced (each
    value validated like the scenario file). Writes sweep.nc (NetCDF, an xarray Dataset with
    one coordinate per field and per element: rms_W, mean_W, energy_J, success), sweep.csv,
    and sweep.png (a line per element for one field, a map per element for two). Ctrl-C
    keeps the finished runs: sweep.nc is written with the attribute complete = 0.
    """
    from .batch import parse_vary, sweep_dataset
    from .batch import sweep as run_sweep
    from .cli import _fmt, err_console, out_console
    from .errors import InputError, SimulationError
    from .output import prepare_out
    from .scenario import load_scenario

    s = load_scenario(scenario)
    if not 1 <= len(vary) <= 2:
        raise InputError("--vary", len(vary), "given once or twice")
    grids = [parse_vary(v) for v in vary]
    outdir = prepare_out(out, "sweep", overwrite=overwrite)
    total = int(np.prod([len(g) for _, g in grids]))
    cb, stop = _progress(total, "runs", min_runs=100)
    try:
        r = run_sweep(s, grids, progress=cb, unsafe=unsafe)
    except KeyboardInterrupt as e:
        stop()
        partial = getattr(e, "partial", None)
        if partial is None:
            raise
        _write_sweep(outdir, partial, sweep_dataset(partial))
        n = int(partial.done.sum())
        err_console.print(f"ridetherm: interrupted; kept {n} of {partial.done.size} finished "
                          f"runs in {outdir / 'sweep.nc'} (complete = 0)")  # fmt: skip
        # SystemExit passes through typer untouched (a typer.Exit or Abort would be returned
        # as a value with standalone_mode=False, which cli.main does not turn into a code)
        raise SystemExit(130) from None
    finally:
        stop()
    _print_warnings(r.warnings)
    if not r.success.any():
        raise SimulationError(f"every run of the sweep failed; first: {r.messages.flat[0]}")
    _write_sweep(outdir, r, sweep_dataset(r))
    _write_scenario(outdir, s)

    t = Table(title=f"{s.name} — mean dissipated power over {r.success.size} runs "
              f"({' × '.join(r.fields)})", title_justify="left")  # fmt: skip
    for c in ("element", "min [W]", "at", "max [W]", "at"):
        t.add_column(c, justify="left" if c in ("element", "at") else "right")
    for i, el in enumerate(r.element_names):
        m = np.where(r.success, r.mean[..., i], np.nan)
        lo, hi = (
            np.unravel_index(np.nanargmin(m), m.shape),
            np.unravel_index(np.nanargmax(m), m.shape),
        )
        t.add_row(el, _fmt(m[lo]), _at(r, lo), _fmt(m[hi]), _at(r, hi))
    out_console.print(t)
    n_fail = int((~r.success).sum())
    if n_fail:
        out_console.print(f"[yellow]{n_fail} of {r.success.size} runs diverged[/yellow]; they "
                          "are NaN in sweep.nc with success = 0 and their message.")  # fmt: skip
    if plots:
        from .plots.sweep import plot_sweep

        _save_png(plot_sweep(r), outdir / "sweep.png")
    out_console.print(f"Results written to [bold]{outdir}[/bold]")


def _at(r, idx) -> str:
    return ", ".join(f"{f} = {v[i]:.4g}" for f, v, i in zip(r.fields, r.values, idx, strict=True))


def _write_sweep(outdir: Path, r, ds) -> None:
    """sweep.nc (NetCDF 3 via scipy, atomically) and the tidy sweep.csv."""
    from .output import write_atomic, write_csv

    write_atomic(outdir / "sweep.nc", bytes(ds.to_netcdf(engine="scipy")))
    rows = []
    for idx in np.ndindex(*r.success.shape):
        for i, el in enumerate(r.element_names):
            ok = bool(r.success[idx])
            row: dict[str, object] = {f: float(v[j]) for f, v, j in zip(r.fields, r.values, idx,
                                                                      strict=True)}  # fmt: skip
            row.update({"element": el,
                        "rms_W": float(r.rms[(*idx, i)]) if ok else "",
                        "mean_W": float(r.mean[(*idx, i)]) if ok else "",
                        "energy_J": float(r.energy[(*idx, i)]) if ok else "",
                        "status": "ok" if ok else str(r.messages[idx])})  # fmt: skip
            rows.append(row)
    write_csv(outdir / "sweep.csv", rows, (*r.fields, "element", "rms_W", "mean_W", "energy_J",
                                           "status"))  # fmt: skip


def register(app: typer.Typer) -> None:
    """Add the ``montecarlo`` and ``sweep`` commands to the ridetherm app."""
    app.command("montecarlo")(montecarlo)
    app.command("sweep")(sweep)
