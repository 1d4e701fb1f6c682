"""``ridetherm compare``: several vehicles on one solver grid and one analysis, and what a
comparison writes (``compare`` and ``paper`` share it).

Imports only the standard library, typer and rich at module level, so ``--help`` stays fast.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from .common import (
    ChecksOpt,
    MemoryOpt,
    OutOpt,
    OverwriteAnyOpt,
    OverwriteOpt,
    PlotsOpt,
    ReportOpt,
    UnsafeOpt,
    claim_out,
    command_line,
    fmt,
    out,
    progress_bar,
    sizes,
    styled,
    table,
    warn,
)
from .outputs import (
    coherence_outputs,
    print_assumptions,
    print_checks,
    print_review_comparison,
    reviews_of,
    with_reviews,
    write_inputs,
)

__all__ = ["compare", "write_study"]


def print_comparison(comp, study) -> None:
    """One table per element (or element kind): each scenario's RMS, mean power and energy,
    each with its ratio to the first scenario (``×``); beside the paper's own vehicles also the
    paper's Table 3 value and its ratio to the paper's first value."""
    from ..io.scenario import is_paper
    from ..model.presets import TABLE3

    ratios = {q: comp.ratio(q) for q in ("rms", "mean", "energy")}
    first = comp.names[0]
    paper = {b: s.powertrain.kind for b, s in enumerate(study.scenarios) if is_paper(s)}
    by_kind = comp.basis == "kind"
    for g, group in enumerate(comp.groups):
        rows = []
        for b, name in enumerate(comp.names):
            n = [str(int(comp.count[b, g]))] if by_kind else []
            rows.append(
                [
                    name,
                    *n,
                    *[
                        c
                        for q in ratios
                        for c in (fmt(getattr(comp, q)[b, g]), _ratio(ratios[q][b, g]))
                    ],
                ]
            )
        published = [TABLE3[paper[b]].get(group) for b in sorted(paper)] if not by_kind else []
        if published and published[0] and all(published):
            for b, pv in zip(sorted(paper), published, strict=True):
                rows.append(
                    [
                        styled(f"Table 3: {comp.names[b]}", "dim"),
                        fmt(pv),
                        _ratio(pv / published[0]),
                        "",
                        "",
                        "",
                        "",
                    ]
                )
        cols = [
            "scenario",
            *(["n"] if by_kind else []),
            "RMS [W]",
            "×",
            "mean [W]",
            "×",
            "energy [J]",
            "×",
        ]
        what = group if not by_kind else f"{group} (total over the vehicle's {group} elements)"
        out.print(table(f"{what} (× = ratio to {first})", cols, rows, right=cols[1:]))


def print_table3(study) -> None:
    """The paper's Table 3 beside the paper's own vehicles' RMS."""
    from ..studies.paper import paper_table3

    rows = [r for r in paper_table3(study) if r["paper_rms_W"] != ""]
    out.print(
        table(
            "Table 3 — RMS thermal power [W], the paper's own vehicles",
            ("run", "element", "RMS [W]", "paper [W]", "ratio"),
            [
                (
                    r["scenario"],
                    r["element"],
                    fmt(r["rms_W"]),
                    fmt(r["paper_rms_W"]),
                    _ratio(r["ratio_to_paper"]),
                )
                for r in rows
            ],
            right=("RMS [W]", "paper [W]", "ratio"),
        )
    )


def _ratio(x: float | str) -> str:

    if x == "" or x is None:
        return "—"
    return f"{float(x):.3f}" if math.isfinite(float(x)) else "—"


def _convergence(study):
    """The convergence checks of a study (:mod:`ridetherm.studies.convergence`), with a
    progress bar."""
    from ..studies.convergence import convergence

    total = len(study.cases) * study.solver.steps * study.solver.substeps * 11
    cb, stop = progress_bar(total, "convergence checks", threshold=0)
    try:
        return convergence(study, progress=cb)
    finally:
        stop()


def write_study(
    dest,
    study,
    *,
    plots: bool,
    report: bool,
    checks: bool,
    paper: bool = False,
    notes: list[str] | None = None,
) -> None:
    """Everything a comparison writes: ``compare.csv``, (``table3.csv``), ``coherence.csv``,
    ``inputs.csv``, the scenario files, ``results.nc``, the figures and ``report.html``.

    With a report and ``checks`` the convergence checks are made and saved in ``results.nc``;
    the report is rendered from ``results.nc`` as written, so that it equals the report
    ``ridetherm report FOLDER`` writes later.
    """
    from ..io.datasets import results_dataset, to_bytes
    from ..present.report import build_report, read_report_data, report_figures
    from ..studies.compare import COMPARE_COLUMNS, comparison
    from ..studies.convergence import with_convergence
    from ..studies.run import step_check

    notes = list(notes or [])
    for w in (*study.warnings, *notes):
        warn(w)
    study.raise_on_failure()
    comp = comparison(study)
    dest.write_csv("compare.csv", comp.rows(), COMPARE_COLUMNS)
    print_comparison(comp, study)
    reviews = reviews_of(study)  # printed here, saved in results.nc
    print_review_comparison(study, reviews)
    if paper:
        from ..studies.paper import PAPER_COLUMNS, paper_claims, paper_table3

        dest.write_csv("table3.csv", paper_table3(study), PAPER_COLUMNS)
        print_table3(study)
        for claim, ok in paper_claims(study):
            out.print(
                Text.assemble(
                    "  ", styled("holds", "green") if ok else styled("FAILS", "red"), f"  {claim}"
                )
            )
    check = step_check(study)
    print_checks(study, check)
    results = coherence_outputs(study, dest)
    write_inputs(dest, study.scenarios)
    print_assumptions(study.scenarios)
    ds = results_dataset(
        study.scenarios,
        study.results,
        coherence=results,
        halved=(check.rms[1], check.energy[1]),
        command=command_line(),
        warnings=[*study.warnings, *notes],
    )
    if report and checks:  # saved with the results: a later `ridetherm report` shows them
        ds = with_convergence(ds, _convergence(study))
    raw = to_bytes(with_reviews(ds, study, reviews))
    dest.write("results.nc", raw)
    if not (plots or report):
        return
    data = read_report_data(raw)
    figs = report_figures(data)
    if plots:
        for f in figs:
            dest.write(f.filename, f.png)
    if report:
        text = build_report(
            data,
            command=command_line(),
            figures=figs,
            skipped_checks="The extended convergence checks were not run (--no-checks).",
        )
        dest.write("report.html", text)
        out.print(Text.assemble("Report: ", styled(str(dest.path / "report.html"), "bold")))


def compare(
    scenarios: Annotated[
        list[Path],
        typer.Argument(
            help="Two or more scenario TOML files; the first is the reference of the ratios.",
            metavar="SCENARIO",
            show_default=False,
        ),
    ],
    folder: OutOpt = None,
    overwrite: OverwriteOpt = False,
    overwrite_any: OverwriteAnyOpt = False,
    plots: PlotsOpt = True,
    report: ReportOpt = True,
    checks: ChecksOpt = True,
    unsafe: UnsafeOpt = False,
    memory_budget: MemoryOpt = None,
) -> None:
    """Compare vehicles on one road and one analysis: the paper's study for any scenarios.

    Each scenario keeps its own vehicle, powertrain and road; all must share one [solver]
    (one time grid) and one [analysis] (one frequency grid), else the command refuses before
    it runs. Prints a table per element — or per element kind (tyre, suspension, mount,
    seat: the totals over a car's corners) when the vehicles differ — with each scenario's
    RMS, mean power and energy and their ratios to the first, and writes compare.csv,
    coherence.csv, inputs.csv, the scenario files, results.nc, the figures and report.html.
    """
    from ..io.scenario import load_scenario
    from ..solve.resources import check_needs, history_needs
    from ..studies.compare import check_comparable, check_welch, own_names
    from ..studies.run import run_scenarios

    loaded = [load_scenario(p) for p in scenarios]
    notes = check_comparable(loaded)
    for s in loaded:
        check_welch(s)
    s0 = loaded[0]
    dofs, els, exc = (max(x) for x in zip(*(sizes(s) for s in loaded), strict=True))
    check_needs(
        history_needs(
            len(loaded),
            s0.solver.steps,
            s0.solver.substeps,
            dofs,
            els,
            exc,
            coherence=True,
            figures=plots or report,
        ),
        memory_budget,
    )
    with claim_out(folder, "compare", overwrite=overwrite, overwrite_any=overwrite_any) as dest:
        total = len(loaded) * s0.solver.steps
        cb, stop = progress_bar(total * s0.solver.substeps, "integrating", threshold=2_000_000)
        try:
            study = own_names(run_scenarios(loaded, progress=cb, unsafe=unsafe))
        finally:
            stop()
        write_study(dest, study, plots=plots, report=report, checks=checks, notes=notes)
        out.print(Text.assemble("Results written to ", styled(str(dest.path), "bold")))
