"""Command-line interface: parse, call the public functions, print, exit code.

Exit codes: 0 success, 1 a run failed (diverged), 2 usage or input error. Errors are printed
on stderr in one line; a traceback only with ``--debug``.
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from . import __version__
from .errors import InputError, RidethermError, SimulationError
from .simulate import ratio

app = typer.Typer(
    name="ridetherm",
    help=(
        "Heat that vertical vibration puts into a car's tyre, suspension damper and powertrain "
        "mount (Demić's three-mass model, ICE and EM powertrains).\n\n"
        "Start with `ridetherm paper` (reproduces the paper's Table 3 with the built-in "
        "defaults), then `ridetherm run scenarios/paper-ice.toml` for your own scenario. "
        "Results go to a new folder under ./ridetherm-out/ unless --out is given."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="markdown",
)
out_console = Console()
err_console = Console(stderr=True, highlight=False, soft_wrap=True)

_STATE = {"debug": False}

OutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        help="Folder for the results. Default: a new folder ./ridetherm-out/<command>-<time>.",
        show_default=False,
    ),
]
OverwriteOpt = Annotated[
    bool, typer.Option("--overwrite", help="Replace earlier results in --out (atomically).")
]


def _version(value: bool) -> None:
    if value:
        from ._vector import VECTOR_WIDTH

        out_console.print(f"ridetherm {__version__}; compiled kernels: {VECTOR_WIDTH}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print version.")
    ] = False,
) -> None:
    _STATE["debug"] = debug


def _fmt(x: float) -> str:
    return f"{x:.4g}" if np.isfinite(x) else "—"


def _pct(x: float) -> str:
    """A relative change as a signed percentage; "—" where it is undefined."""
    return f"{100 * x:+.2f} %" if np.isfinite(x) else "—"


def _sci(x: float) -> str:
    return f"{x:.2e}" if np.isfinite(x) else "—"


def _print_assumptions(scenarios) -> None:
    from .scenario import assumptions

    t = Table(title="Assumed values (not given by the paper)", title_justify="left")
    for c in ("field", "value", "unit", "source"):
        t.add_column(c)
    seen = set()
    for s in scenarios:
        for field, val, unit, src in assumptions(s):
            key = (field, repr(val))
            if key in seen:
                continue
            seen.add(key)
            t.add_row(f"{s.label}: {field}" if field.startswith("powertrain") else field,
                      "all 0" if val is None else str(val), unit, src)  # fmt: skip
    out_console.print(t)


def _write_inputs(out: Path, scenarios) -> None:
    from .output import write_atomic, write_csv
    from .scenario import dump_scenario, sourced_fields

    rows = []
    for s in scenarios:
        write_atomic(out / f"{s.name}.toml", dump_scenario(s))
        for field, val, unit, src in sourced_fields(s):
            rows.append({"scenario": s.name, "field": field, "value": val, "unit": unit,
                         "source": src})  # fmt: skip
    write_csv(out / "inputs.csv", rows, ("scenario", "field", "value", "unit", "source"))


def _print_checks(study, check) -> None:
    r = study.result
    t = Table(title="Numerical checks (SPEC §4–5)", title_justify="left")
    for c in ("run", "element", "ΔRMS, step halved", "Δenergy, step halved",
              "mean·T vs energy", "energy residual"):  # fmt: skip
        t.add_column(c, justify="left" if c in ("run", "element") else "right")
    d_rms, d_e = check.rms_change(), check.energy_change()
    d_me = ratio(r.mean * study.solver.duration, r.energy) - 1.0
    for b, lab in enumerate(study.labels):
        for i, el in enumerate(r.element_names):
            t.add_row(lab, el, _pct(d_rms[b, i]), _pct(d_e[b, i]), _pct(d_me[b, i]),
                      _sci(r.relative_residual[b]) if i == 0 else "")  # fmt: skip
    out_console.print(t)
    out_console.print(
        "[dim]Step halved: the same runs with solver.substeps × 2 (same output samples). "
        "mean·T vs energy: the mean of the sampled power times the duration against ∫P dt "
        "integrated inside the RK4 step; they agree at a converged step. Energy residual: "
        "|∫(−F1 q̇0 + F_in q̇3)dt − Σ∫P dt − Δ(kinetic + spring)| / Σ∫P dt. A large Δ means "
        "the step is not converged for that element: raise solver.substeps.[/dim]"
    )


def _warn(study) -> None:
    for w in study.warnings:
        err_console.print(f"[yellow]ridetherm: warning:[/yellow] {w}")


def _coherence_outputs(study, outdir: Path, paper_numbers: bool) -> list:
    """Compute the coherence of every run, write coherence.csv, print a summary."""
    from .output import write_csv
    from .spectral import coherence_table
    from .study import coherence

    results = coherence(study)
    cols: dict[str, list] = {}
    for res, lab in zip(results, study.labels, strict=True):
        a = study.scenarios[study.labels.index(lab)].analysis
        tab = coherence_table(res, f_range=(a.f_min, a.f_max), powertrain=lab)
        for k, v in tab.items():
            cols.setdefault(k, []).append(v)
    cols = {k: np.concatenate(v) for k, v in cols.items()}
    order = ("powertrain", "kind", "input", "output", "frequency_Hz", "coherence",
             "n_averages", "significance", "valid")  # fmt: skip
    n = len(cols["coherence"])
    rows = ({k: (cols[k][i].item() if hasattr(cols[k][i], "item") else cols[k][i])
             for k in order} for i in range(n))  # fmt: skip
    write_csv(outdir / "coherence.csv", rows, order)

    t = Table(title="Coherence (mean over valid bins in the analysis band)", title_justify="left")
    for c in ("run", "n_d", "signif. (α=5 %)", "γ² inputs", "valid bins", "paper Fig. 5"):
        t.add_column(c, justify="right" if c != "run" else "left")
    paper_fig5 = {"ice": "≈0.06", "em": "≈0.13"}
    for res, lab in zip(results, study.labels, strict=True):
        m = res.mask_ordinary_inputs[:, 0, 1]
        val = f"{res.ordinary_inputs[m, 0, 1].mean():.3f}" if m.any() else "no common power"
        t.add_row(lab, str(res.n_averages), f"{res.significance:.3f}", val, str(int(m.sum())),
                  paper_fig5.get(lab, "") if paper_numbers else "")  # fmt: skip
    out_console.print(t)
    t2 = Table(title="Partial coherence γ²·(other input) per output, mean over valid bins",
               title_justify="left")  # fmt: skip
    t2.add_column("run")
    t2.add_column("output")
    for name in results[0].input_names:
        t2.add_column(f"{name}", justify="right")
    t2.add_column("multiple", justify="right")
    for res, lab in zip(results, study.labels, strict=True):
        for j, out_name in enumerate(res.output_names):
            cells = []
            for i in range(len(res.input_names)):
                mk = res.mask_partial[:, i, j]
                cells.append(f"{res.partial[mk, i, j].mean():.3f}" if mk.any() else "—")
            mm = res.mask_multiple[:, j]
            cells.append(f"{res.multiple[mm, j].mean():.3f}" if mm.any() else "—")
            t2.add_row(lab, out_name, *cells)
    out_console.print(t2)
    out_console.print(
        "[dim]Coherence estimates are biased upward by ≈1/n_d; values below the significance "
        "level are indistinguishable from independent signals (SPEC §6).[/dim]"
    )
    return results


def _save_figures(
    study, results, outdir: Path, *, time_histories: bool = True, write: bool = True
) -> list:
    """Render the study's figures once, write them as PNG files if asked; return them."""
    from .figures import study_figures
    from .output import write_atomic

    figs = study_figures(study, results, time_histories=time_histories)
    if write:
        for f in figs:
            write_atomic(outdir / f.filename, f.png)
    return figs


UnsafeOpt = Annotated[
    bool,
    typer.Option("--unsafe", help="Run even if the stability pre-check refuses the step."),
]


@app.command()
def paper(
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    plots: Annotated[bool, typer.Option(help="Write the PNG figures.")] = True,
    report: Annotated[
        bool, typer.Option(help="Write report.html (self-contained, with all figures).")
    ] = True,
    unsafe: UnsafeOpt = False,
) -> None:
    """Reproduce the paper's study: Table 3 and Figs. 3, 5–11 for the ICE and the EM vehicle.

    Runs both paper vehicles (Tables 1–2) with the paper's solver (RK4, dt = 1 ms, 20 000
    steps) and the built-in defaults for what the paper leaves out, prints Table 3 beside the
    published values with ratios, checks the paper's claims, and writes into the output
    folder: table3.csv, coherence.csv, inputs.csv, the two scenario files, the figures and
    report.html, a self-contained report to hand to colleagues.
    """
    from .output import prepare_out, write_csv
    from .study import paper_claims, paper_study, paper_table3, step_check

    outdir = prepare_out(out, "paper", overwrite=overwrite)
    study = paper_study(unsafe=unsafe)
    _warn(study)
    study.result.raise_on_failure()
    rows = paper_table3(study)
    write_csv(outdir / "table3.csv", rows, ("powertrain", "element", "rms_W", "mean_W",
                                             "energy_J", "paper_rms_W", "ratio_to_paper",
                                             "status"))  # fmt: skip
    _write_inputs(outdir, study.scenarios)

    t = Table(title="Table 3 — RMS thermal power [W]", title_justify="left")
    for c in ("element", "ICE", "ICE paper", "ratio", "EM", "EM paper", "ratio"):
        t.add_column(c, justify="right" if c != "element" else "left")
    by = {(r["powertrain"], r["element"]): r for r in rows}
    for el in study.result.element_names:
        ri, re_ = by[("ice", el)], by[("em", el)]
        t.add_row(el, _fmt(ri["rms_W"]), _fmt(ri["paper_rms_W"]), f"{ri['ratio_to_paper']:.2f}",
                  _fmt(re_["rms_W"]), _fmt(re_["paper_rms_W"]),
                  f"{re_['ratio_to_paper']:.2f}")  # fmt: skip
    out_console.print(t)
    t2 = Table(title="EM / ICE ratio per element", title_justify="left")
    for c in ("element", "ours", "paper"):
        t2.add_column(c, justify="right" if c != "element" else "left")
    for el in study.result.element_names:
        ours = by[("em", el)]["rms_W"] / by[("ice", el)]["rms_W"]
        pap = by[("em", el)]["paper_rms_W"] / by[("ice", el)]["paper_rms_W"]
        t2.add_row(el, f"{ours:.3f}", f"{pap:.3f}")
    out_console.print(t2)
    for claim, ok in paper_claims(study):
        out_console.print(f"  {'[green]holds[/green]' if ok else '[red]FAILS[/red]'}  {claim}")
    _print_checks(study, step_check(study))
    results = _coherence_outputs(study, outdir, paper_numbers=True)
    _print_assumptions(study.scenarios)
    out_console.print(
        "[yellow]Note:[/yellow] the paper's MW tyre power comes from critical-level tyre damping "
        "(x8) and road amplitudes that grow up to 500 Hz; the paper itself says it is "
        "overestimated (SPEC §8). Absolute values depend on the assumed A0, B0, v, r, λ."
    )
    figs = _save_figures(study, results, outdir, write=plots) if plots or report else None
    if report:
        from .report import command_line, write_report

        write_report(study, outdir / "report.html", overwrite=True, command=command_line(),
                     figures=figs, coherence_results=results)  # fmt: skip
        out_console.print(f"Report: [bold]{outdir / 'report.html'}[/bold]")
    out_console.print(f"Results written to [bold]{outdir}[/bold]")


@app.command()
def run(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file (see scenarios/).")],
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    histories: Annotated[
        bool, typer.Option("--histories", help="Also write the time histories (histories.csv).")
    ] = False,
    plots: Annotated[bool, typer.Option(help="Write power_<powertrain>.png.")] = True,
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
) -> None:
    """Run one scenario file: print its table and write summary.csv (and histories on request).

    The scenario format is documented in docs/scenario-format.md; ready files are in
    scenarios/.
    """
    from .output import prepare_out, write_atomic, write_csv
    from .scenario import load_scenario
    from .study import run_scenarios, step_check
    from .thermal import SUMMARY_COLUMNS, summary_rows

    s = load_scenario(scenario)
    outdir = prepare_out(out, "run", overwrite=overwrite)
    study = run_scenarios(
        [s], progress=_progress_for(s.solver.steps * s.solver.substeps), unsafe=unsafe
    )
    _warn(study)
    r = study.result
    r.raise_on_failure()
    rows = summary_rows(r, study.labels)
    write_csv(outdir / "summary.csv", rows, (*SUMMARY_COLUMNS, "status"))
    _write_inputs(outdir, study.scenarios)
    t = Table(title=f"{s.name} — dissipated power", title_justify="left")
    for c in ("element", "RMS [W]", "mean [W]", "energy [J]"):
        t.add_column(c, justify="right" if c != "element" else "left")
    for row in rows:
        t.add_row(row["element"], _fmt(row["rms_W"]), _fmt(row["mean_W"]), _fmt(row["energy_J"]))
    out_console.print(t)
    _print_checks(study, step_check(study))
    _print_assumptions(study.scenarios)
    if adaptive > 0:
        from .study import adaptive_check

        fixed, ad = adaptive_check(study.cases[0], study.solver, duration=adaptive)
        fixed.raise_on_failure()
        t = Table(title=f"Adaptive cross-check (DOP853, rtol 1e-9), first {adaptive:g} s",
                  title_justify="left")  # fmt: skip
        for c in ("element", "energy RK4 [J]", "energy DOP853 [J]", "difference"):
            t.add_column(c, justify="right" if c != "element" else "left")
        for i, el in enumerate(r.element_names):
            e0, e1 = fixed.energy[0, i], ad["energy"][i]
            t.add_row(el, _fmt(e0), _fmt(e1), _pct(float(ratio(e0, e1)) - 1.0))
        out_console.print(t)
        if not ad["success"]:
            err_console.print(f"[yellow]ridetherm: warning:[/yellow] DOP853: {ad['message']}")
    if histories:
        write_atomic(outdir / "histories.csv", _histories_csv(r))
    if plots:
        _save_figures(study, None, outdir)
    out_console.print(f"Results written to [bold]{outdir}[/bold]")


@app.command("coherence")
def coherence_cmd(
    scenario: Annotated[Path, typer.Argument(help="Scenario TOML file (see scenarios/).")],
    out: OutOpt = None,
    overwrite: OverwriteOpt = False,
    plots: Annotated[bool, typer.Option(help="Write the coherence figures.")] = True,
    unsafe: UnsafeOpt = False,
) -> None:
    """Frequency-domain analysis of one scenario: ordinary, partial, multiple coherence.

    Inputs are the powertrain force and the road (in the scenario's analysis.input_order),
    outputs the dissipated power of each element. Writes coherence.csv (one row per
    frequency and curve) and the figures; Welch settings come from [analysis].
    """
    from .output import prepare_out
    from .scenario import analysis_settings, load_scenario
    from .study import run_scenarios

    s = load_scenario(scenario)
    analysis_settings(s)  # refuse bad Welch settings before the run
    outdir = prepare_out(out, "coherence", overwrite=overwrite)
    study = run_scenarios([s], unsafe=unsafe)
    _warn(study)
    study.result.raise_on_failure()
    _write_inputs(outdir, study.scenarios)
    results = _coherence_outputs(study, outdir, paper_numbers=False)
    if plots:
        _save_figures(study, results, outdir, time_histories=False)
    out_console.print(f"Results written to [bold]{outdir}[/bold]")


def _histories_csv(r) -> str:
    import io

    cols = ["t_s", "q0_m", "q0_dot_m_s", "f_in_N"]
    data = [r.t, r.q0[0], r.q0_dot[0], r.f_in[0]]
    for j, m in enumerate(r.mass_names):
        cols += [f"q_{m}_m", f"v_{m}_m_s"]
        data += [r.q[0, :, j], r.v[0, :, j]]
    for i, e in enumerate(r.element_names):
        cols.append(f"P_{e}_W")
        data.append(r.power[0, :, i])
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack(data), delimiter=",", header=",".join(cols), comments="",
               fmt="%.17g")  # fmt: skip
    return buf.getvalue()


def _progress_for(total_steps: int):
    """A rich progress callback for long runs (quiet for short ones or without a terminal)."""
    if total_steps < 2_000_000 or not err_console.is_terminal:
        return None
    from rich.progress import Progress

    prog = Progress(console=err_console, transient=True)
    task = prog.add_task("integrating", total=1.0)
    prog.start()

    def cb(done: int, total: int) -> None:
        prog.update(task, completed=done / total)
        if done >= total:
            prog.stop()

    return cb


def _register_commands() -> None:
    from .cli_batch import register as register_batch
    from .cli_report import register as register_report

    register_report(app)
    register_batch(app)


_register_commands()


def main() -> None:
    """Entry point of the ``ridetherm`` console script."""
    try:
        rc = app(standalone_mode=False)  # returns the exit code of typer.Exit / Ctrl-C
        if isinstance(rc, int) and rc:
            sys.exit(rc)
    except SystemExit:
        raise
    except InputError as e:
        _fail(e, 2)
    except SimulationError as e:
        _fail(e, 1)
    except RidethermError as e:
        _fail(e, 1)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        err_console.print("ridetherm: aborted")
        sys.exit(130)
    except KeyboardInterrupt:
        err_console.print("ridetherm: interrupted")
        sys.exit(130)
    except Exception as e:  # usage errors of the CLI parser, and anything unexpected
        if type(e).__name__ == "NoArgsIsHelpError" and getattr(e, "ctx", None) is not None:
            out_console.print(e.ctx.get_help())
            sys.exit(0)
        if hasattr(e, "format_message") and hasattr(e, "exit_code"):  # click-style error
            ctx = getattr(e, "ctx", None)
            hint = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
            err_console.print(f"ridetherm: error: {e.format_message()}{hint}")
            sys.exit(int(e.exit_code))
        if _STATE["debug"]:
            traceback.print_exc()
        else:
            err_console.print(
                f"ridetherm: internal error: {type(e).__name__}: {e} (rerun with --debug)"
            )
        sys.exit(1)


def _fail(e: Exception, code: int) -> None:
    from .output import remove_empty_created

    remove_empty_created()
    if _STATE["debug"]:
        traceback.print_exc()
    err_console.print(f"ridetherm: error: {e}")
    sys.exit(code)
