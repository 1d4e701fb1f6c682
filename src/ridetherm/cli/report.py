"""``ridetherm report``: report.html of an output folder, from the results saved in it.

The report shows what the folder holds; the one thing this command may compute is the
convergence checks (``--checks``) of a folder whose command saved none.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.text import Text

from .common import (
    ChecksOpt,
    UnsafeOpt,
    argv,
    command_line,
    out,
    progress_bar,
    styled,
)

__all__ = ["report_cmd"]


def report_cmd(
    folder: Annotated[
        Path,
        typer.Argument(
            help="Output folder of `ridetherm run`, `compare`, `paper`, `coherence`, "
            "`montecarlo`, `sweep` or `sensitivity`.",
            metavar="FOLDER",
            show_default=False,
        ),
    ],
    dest_folder: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Folder for report.html: new or empty, or an earlier report with "
            "--overwrite. Default: FOLDER itself (report.html is added to its manifest).",
            show_default=False,
            metavar="FOLDER",
        ),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an earlier report.html.")
    ] = False,
    checks: ChecksOpt = True,
    unsafe: UnsafeOpt = False,
) -> None:
    """Write report.html for an output folder from the results saved in it.

    Reads results.nc (or montecarlo.nc, sweep.nc, sensitivity.nc) with its provenance — no
    new simulation of the results — and says whether the folder is complete. The convergence
    checks that compare and paper saved are shown as saved; for a folder without them only --checks
    reruns the saved scenarios with finer steps, with a progress bar. Writes one
    self-contained HTML file (figures embedded, readable offline) into --out or FOLDER.
    Every file the folder's manifest lists is checked against its size and SHA-256 first:
    a file changed since its command wrote it is refused, named.
    """
    from ..present.report import (
        REPORT_NAME,
        build_report,
        claim_report,
        load_folder,
        report_path,
    )

    del unsafe  # the saved runs passed (or were allowed past) the pre-check when they ran
    data = load_folder(folder)  # every file the manifest lists checked, before anything
    report_path(folder, dest_folder, overwrite=overwrite)  # refused before the claim
    with claim_report(
        folder, dest_folder, overwrite=overwrite, argv=argv(), seen=data
    ) as dest:  # held like every command's folder: no second report writes it meanwhile
        cv = None
        if checks and data.study is not None and data.checks is None:
            # the command that made the results saved no checks: this command makes them
            from ..studies.convergence import convergence

            cb, stop = progress_bar(1, "convergence checks", threshold=0)
            try:
                cv = convergence(data.study, progress=cb)
            finally:
                stop()
        text = build_report(
            data,
            command=command_line(),
            checks=cv,
            skipped_checks="The extended convergence checks were not run (--no-checks).",
        )
        dest.write(REPORT_NAME, text)
    out.print(Text.assemble("Report written to ", styled(str(dest.path / REPORT_NAME), "bold")))
