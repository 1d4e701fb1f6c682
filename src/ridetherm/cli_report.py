"""The ``ridetherm report`` command: HTML report of an output folder (issue 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register"]


def register(app: typer.Typer) -> None:
    """Add the ``report`` command to the ``ridetherm`` application.

    Parameters
    ----------
    app : typer.Typer
        The application, normally :data:`ridetherm.cli.app`.
    """

    @app.command("report")
    def report(
        folder: Annotated[
            Path,
            typer.Argument(help="Output folder of `ridetherm paper` or `ridetherm run`."),
        ],
        out: Annotated[
            Path | None,
            typer.Option(
                "--out", help="Folder for report.html. Default: FOLDER itself.", show_default=False
            ),
        ] = None,
        overwrite: Annotated[
            bool, typer.Option("--overwrite", help="Replace an earlier report.html (atomically).")
        ] = False,
        unsafe: Annotated[
            bool,
            typer.Option("--unsafe", help="Run even if the stability pre-check refuses the step."),
        ] = False,
    ) -> None:
        """Write report.html for an output folder: inputs, Table 3, figures, checks.

        Re-simulates the scenario files (*.toml) the folder holds (their seeds make the runs
        exact) and writes one self-contained HTML file (figures embedded, readable offline)
        into --out or FOLDER.
        """
        from .cli import out_console
        from .report import command_line, report_folder

        path = report_folder(
            folder, out, overwrite=overwrite, command=command_line(), unsafe=unsafe
        )
        out_console.print(f"Report written to [bold]{path}[/bold]")
