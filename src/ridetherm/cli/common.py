"""What every command shares: the consoles, the common options, printing and writing helpers.

User text — keys, values, file and folder names — is printed literally: the consoles never
read console markup or emoji codes (``[/bold]`` in a key, ``:100:`` in a value, a file named
``[red]x[/].toml`` are shown as written); our own emphasis is given as styled ``Text``.
Everything here imports only the standard library, typer and rich, so ``--help`` stays fast.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.text import Text

if TYPE_CHECKING:
    from rich.table import Table

    from ..io.folders import OutputFolder
    from ..studies.batch import Execution

T = TypeVar("T")

__all__ = [
    "EXIT_SOME_FAILED",
    "MAX_CSV_ROWS",
    "ChecksOpt",
    "ChunkRunsOpt",
    "FixedRpmOpt",
    "MemoryOpt",
    "OutOpt",
    "OverwriteAnyOpt",
    "OverwriteOpt",
    "PlotsOpt",
    "ReportOpt",
    "ResumeOpt",
    "ScenarioArg",
    "SchedulerOpt",
    "UnsafeOpt",
    "WorkersOpt",
    "batch_folder",
    "check_batch_memory",
    "check_path",
    "check_scheduler",
    "claim_out",
    "command_line",
    "err",
    "failed_exit",
    "fmt",
    "out",
    "pct",
    "png",
    "progress_bar",
    "run_chunked",
    "sci",
    "sizes",
    "styled",
    "table",
    "warn",
]


class _Stdout:
    """Standard output that a closed pipe (``ridetherm run … | head -3``) cannot stop: the
    command goes on and writes all its files; what it would still print is dropped."""

    closed_pipe = False

    def write(self, text: str) -> int:
        if not self.closed_pipe:
            try:
                return sys.stdout.write(text)
            except BrokenPipeError:
                self._close()
        return len(text)

    def flush(self) -> None:
        if not self.closed_pipe:
            try:
                sys.stdout.flush()
            except BrokenPipeError:
                self._close()

    def isatty(self) -> bool:
        return not self.closed_pipe and sys.stdout.isatty()

    def fileno(self) -> int:
        return sys.stdout.fileno()

    def _close(self) -> None:
        import os

        self.closed_pipe = True
        try:  # the interpreter's own flush at exit must not fail either
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, sys.stdout.fileno())
            os.close(null)
        except (OSError, ValueError):
            pass


#: Width of standard output with no terminal at all and no ``$COLUMNS`` [characters]: a batch
#: job's log or a file is read in an editor, where a results table should keep whole names
#: (rich takes the size of a terminal on standard input, output or error, else 80 columns,
#: which cut a full car's element names short).
PIPE_WIDTH = 120


def _width() -> int | None:
    if "COLUMNS" in os.environ:
        return None  # rich reads it
    for stream in (sys.stdin, sys.stdout, sys.stderr):
        try:
            if stream is not None and stream.isatty():
                return None  # rich takes that terminal's size
        except (OSError, ValueError):  # a closed stream
            continue
    return PIPE_WIDTH


#: Standard output and standard error; neither reads markup or emoji codes in any text.
out = Console(
    file=_Stdout(),  # type: ignore[arg-type]
    markup=False,
    emoji=False,
    highlight=False,
    width=_width(),
)
err = Console(stderr=True, markup=False, emoji=False, highlight=False, soft_wrap=True)

OutOpt = Annotated[
    Path | None,
    typer.Option(
        "--out",
        help="Folder for the results; new or empty, or an earlier result with --overwrite. "
        "Default: a new folder under ./ridetherm-out/ named <command>-<date>-<time>.",
        show_default=False,
        metavar="FOLDER",
    ),
]
OverwriteOpt = Annotated[
    bool,
    typer.Option(
        "--overwrite",
        help="Replace the earlier result of the same command in --out (its files, as its "
        "manifest lists them; nothing else). What it replaces or removes is named.",
    ),
]
OverwriteAnyOpt = Annotated[
    bool,
    typer.Option(
        "--overwrite-any",
        help="Like --overwrite, and replace the result of another command too (e.g. a "
        "`run` in the folder given to `coherence`).",
    ),
]
#: ``--plots/--no-plots`` of the commands that write the study's figures.
PlotsOpt = Annotated[bool, typer.Option(help="Write the PNG figures.")]
#: ``--report/--no-report``.
ReportOpt = Annotated[
    bool, typer.Option(help="Write report.html (self-contained, with all figures).")
]
UnsafeOpt = Annotated[
    bool,
    typer.Option("--unsafe", help="Run even if the stability pre-check refuses the step."),
]
MemoryOpt = Annotated[
    str | None,
    typer.Option(
        "--memory-budget",
        metavar="SIZE",
        help="Memory this command may use, e.g. '8 GB' or '75 %'. Default: half "
        "of the available memory (or $RIDETHERM_MEMORY_BUDGET).",
    ),
]

ChecksOpt = Annotated[
    bool,
    typer.Option(
        "--checks/--no-checks",
        help="Run the report's convergence checks: the runs again with the internal step "
        "halved and quartered, on a 4× finer output grid and against the adaptive DOP853 "
        "solver (about ten times the work of the runs).",
    ),
]

FixedRpmOpt = Annotated[
    bool,
    typer.Option(
        "--fixed-rpm",
        help="Where road.speed is varied, keep the scenario's powertrain.rpm at every speed "
        "(default: the rpm follows the speed through the scenario's gear schedule or "
        "reduction).",
    ),
]

ScenarioArg = Annotated[
    Path,
    typer.Argument(
        help="Scenario TOML file (see scenarios/ and docs/scenario-format.md).",
        metavar="SCENARIO",
        show_default=False,
    ),
]


WorkersOpt = Annotated[
    int | None,
    typer.Option(
        "--workers",
        metavar="N",
        help="Run the chunks on a local Dask cluster of N worker processes (one core each). "
        "Default: in this process, on the compiled kernel's threads.",
        show_default=False,
    ),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        metavar="ADDRESS",
        help="Run the chunks on the Dask cluster behind this scheduler, e.g. "
        "tcp://10.0.0.5:8786 (see docs/cluster.md).",
        show_default=False,
    ),
]
ResumeOpt = Annotated[
    Path | None,
    typer.Option(
        "--resume",
        metavar="FOLDER",
        help="Continue an interrupted study in its output folder: the chunks it stored are "
        "kept, only the missing ones computed. Give the same scenario and options.",
        show_default=False,
    ),
]
ChunkRunsOpt = Annotated[
    int,
    typer.Option(
        "--chunk-runs",
        metavar="RUNS",
        help="Runs per chunk (a multiple of 64): the unit that is stored, resumed and "
        "handed to a worker. The results do not depend on it.",
    ),
]


#: Exit code of a batch that finished with some diverged runs.
EXIT_SOME_FAILED = 3

#: Most rows of a per-run CSV (runs × elements); a larger study's runs are in its NetCDF
#: file only (a CSV of 10⁷ runs would take gigabytes and no spreadsheet opens it).
MAX_CSV_ROWS = 1_000_000


def failed_exit(failed: int, total: int) -> None:
    """Warn of the runs of a batch that diverged and exit with :data:`EXIT_SOME_FAILED`
    (nothing happens when none did)."""
    if failed:
        warn(
            f"{failed} of {total} runs diverged; they are marked in the results and left out "
            "of the statistics, which are therefore biased (see each run's status)"
        )
        sys.exit(EXIT_SOME_FAILED)


def check_path(path: Path, option: str, *, what: str = "read") -> None:
    """Refuse a path given as ``option`` that the file system cannot even look up (a name
    too long, a loop of links, no permission on a parent), as one line naming the option;
    a missing path passes (what it must be is the caller's to say)."""
    import os

    from ..io.fserrors import fs_error

    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as e:
        raise fs_error(path, e, what, field=option) from None


#: Schemes of Dask's communication layers (``distributed.comm``): an address without one is
#: TCP.
_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not of the form of a Dask scheduler's address,
    before anything is claimed or printed (whether one answers there is known only once
    connected): ``[SCHEME://]HOST:PORT`` (``HOST`` an IPv6 address in brackets), port 1 …
    65535, or Dask's in-process ``inproc://…``."""
    import re

    from ..errors import InputError

    if address is None:
        return
    form = (
        r"^(?:(?P<scheme>[a-z]+)://)?"
        r"(?P<host>\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+)"  # a name, IPv4, or [IPv6]
        r":(?P<port>[0-9]{1,5})$"
    )
    m = re.match(form, address) if len(address) <= 300 else None
    ok = m is not None and (m["scheme"] or "tcp") in _SCHEMES and 1 <= int(m["port"]) <= 65535
    if not ok and address.startswith("inproc://") and len(address) <= 300:
        ok = address[9:].strip() != "" and not any(c.isspace() for c in address)
    if not ok:
        raise InputError(
            "--scheduler",
            address if len(address) <= 80 else address[:80] + "…",
            "the address of a Dask scheduler, [SCHEME://]HOST:PORT with a port from 1 to "
            "65535 and SCHEME one of " + ", ".join(_SCHEMES) + ", e.g. tcp://10.0.0.5:8786",
            "give the address `dask scheduler` prints",
        )


def batch_folder(
    folder: Path | None,
    resume: Path | None,
    command: str,
    *,
    overwrite: bool,
    overwrite_any: bool = False,
) -> OutputFolder:
    """Claim a batch command's folder: ``--out`` (new, or ``--overwrite``) or ``--resume``."""
    from ..errors import InputError
    from ..io.folders import claim

    if resume is None:
        return claim_out(folder, command, overwrite=overwrite, overwrite_any=overwrite_any)
    if folder is not None and Path(folder).resolve() != Path(resume).resolve():
        raise InputError(
            "--out",
            str(folder),
            f"not given with --resume (the study continues in {resume})",
            "give only --resume FOLDER",
        )
    if overwrite or overwrite_any:
        raise InputError(
            "--overwrite-any" if overwrite_any else "--overwrite",
            True,
            "not given with --resume (a resume keeps the chunks already computed)",
            "give one of them",
        )
    check_path(resume, "--resume")
    return claim(resume, command, overwrite=False, argv=argv(), resume=True, on_finish=say_replaced)


def execution(
    dest: OutputFolder, *, resume: bool, workers: int | None, scheduler: str | None, chunk_runs: int
) -> Execution:
    """The chunk store in the claimed folder (its subfolder ``study``) and where chunks run."""
    from ..studies.batch import Execution, store_exists

    keep = resume and store_exists(dest.path / "study")
    run = Execution(workers=workers, scheduler=scheduler, chunk_runs=chunk_runs)  # checks first
    store = dest.subfolder("study", keep=keep)
    if run.executor == "local":
        err.print(Text(f"ridetherm: starting a local Dask cluster of {workers} worker processes"))
    elif run.executor == "scheduler":
        err.print(Text(f"ridetherm: connecting to the Dask scheduler at {scheduler}"))

    def started(stored: int, total: int) -> None:
        if resume:
            err.print(
                Text(
                    f"ridetherm: resuming {dest.path}: {stored} of {total} chunks are "
                    f"stored, computing the other {total - stored}"
                )
            )

    return Execution(
        workers=workers,
        scheduler=scheduler,
        store=store,
        resume=keep,
        chunk_runs=chunk_runs,
        hint=f"--resume {dest.path}",
        started=started,
    )


def styled(text: str, style: str) -> Text:
    """Our own emphasis: a styled piece of literal text."""
    return Text(text, style=style)


def warn(message: str) -> None:
    """``ridetherm: warning: …`` on standard error."""
    err.print(Text.assemble(styled("ridetherm: warning: ", "yellow"), message))


def fmt(x: Any) -> str:
    """A number in 4 significant digits; "—" where there is none."""
    if x == "" or x is None:
        return "—"
    x = float(x)
    return f"{x:.4g}" if math.isfinite(x) else "—"


def pct(x: float, digits: int = 2) -> str:
    """A relative change [-] as a signed percentage of ``digits`` decimals; "—" where it is
    undefined."""
    if not math.isfinite(x):
        return "—"
    if round(100 * x, digits) == 0:  # never "-0.00 %"
        return f"{0:.{digits}f} %"
    return f"{100 * x:+.{digits}f} %"


def sci(x: float) -> str:
    return f"{x:.2e}" if math.isfinite(x) else "—"


def argv() -> list[str]:
    """The command line of this process as a list, the program named ``ridetherm``."""
    return ["ridetherm", *sys.argv[1:]]


def command_line(args: Sequence[str] | None = None) -> str:
    """The command line of this process, shell-quoted, with the program named ``ridetherm``
    (saved with the results and shown in the report).

    Parameters
    ----------
    args : sequence of str, optional
        The arguments after the program's name; default ``sys.argv[1:]``.
    """
    import shlex

    return shlex.join(["ridetherm", *(sys.argv[1:] if args is None else args)])


def say_replaced(outcome: Any) -> None:
    """``ridetherm: replaced …``: what a finished command replaced or removed of the earlier
    result in its folder (a stopped command says it in its error's last part)."""
    line = outcome.replacements()
    if line:
        err.print(Text(f"ridetherm: {line}"))


def claim_out(
    folder: Path | None,
    command: str,
    *,
    overwrite: bool,
    overwrite_any: bool = False,
    expected_bytes: int = 0,
) -> OutputFolder:
    """Claim the command's output folder before anything is computed (io.folders.claim):
    ``--overwrite`` replaces a result of the same command only, ``--overwrite-any`` one of
    any command; what is replaced is named once the command finishes."""
    from ..io.folders import claim

    return claim(
        folder,
        command,
        overwrite=overwrite,
        overwrite_any=overwrite_any,
        argv=argv(),
        expected_bytes=expected_bytes,
        on_finish=say_replaced,
    )


def table(
    title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]], right: Sequence[str] = ()
) -> Table:
    """A rich table whose cells are literal text."""
    from rich.table import Table

    t = Table(title=title, title_justify="left")
    for c in columns:
        t.add_column(c, justify="right" if c in right else "left")
    for r in rows:
        t.add_row(*[c if isinstance(c, Text) else Text(str(c)) for c in r])
    return t


@contextlib.contextmanager
def keep_chunks(dest: Any) -> Iterator[None]:
    """An error before any chunk was stored leaves no study behind (nothing to resume)."""
    try:
        yield
    except BaseException as e:
        stored = len(list((dest.path / "study" / "chunks").glob("chunk-*.nc")))
        if not stored:
            dest.drop_subfolder("study")
        elif not any("--resume" in str(n) for n in getattr(e, "__notes__", ())):
            # raised after the runs (e.g. constraints no design meets): they are kept
            e.add_note(
                f"{stored} chunks of runs are stored in {dest.path / 'study'}; continue "
                f"with --resume {dest.path}"
            )
        raise


def check_batch_memory(
    s: Any,
    runs: int,
    *,
    field: str,
    fix: str,
    files: int,
    budget: str | None,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk_runs: int = 4096,
) -> None:
    """Refuse a batch study of ``runs`` runs of scenario ``s`` whose summaries, files and
    local Dask workers (``--workers``: each its own interpreter and kernels) would not fit
    the memory budget, before anything is claimed or run. The executor options are checked
    here too (:class:`~ridetherm.studies.batch.Execution`), so a bad one creates nothing."""
    from ..solve.resources import batch_needs, check_needs
    from ..studies.batch import Execution

    check_scheduler(scheduler)
    run = Execution(workers=workers, scheduler=scheduler, chunk_runs=chunk_runs)
    needs = batch_needs(
        runs, s.solver.steps, s.solver.substeps, sizes(s)[1], field=field, fix=fix, files=files
    )
    check_needs([*needs, *run.needs()], budget)


def run_chunked(
    dest: OutputFolder,
    compute: Callable[[Execution, Any], T],
    *,
    total: int,
    label: str,
    threshold: int,
    resume: bool,
    workers: int | None,
    scheduler: str | None,
    chunk_runs: int,
) -> T:
    """``compute(execution, progress)`` of a batch study in its claimed folder: its chunks
    stored there (:func:`execution`), a progress bar over ``total`` ``label``, and no study
    left behind by an error before the first chunk (:func:`keep_chunks`)."""
    run = execution(
        dest, resume=resume, workers=workers, scheduler=scheduler, chunk_runs=chunk_runs
    )
    cb, stop = progress_bar(total, label, threshold=threshold)
    try:
        with keep_chunks(dest):
            return compute(run, cb)
    finally:
        stop()


def progress_bar(total: int, label: str, *, threshold: int):
    """A progress bar on standard error for long work (none for short work or without a
    terminal): returns ``(callback(done, total), stop)``."""
    if total < threshold or not err.is_terminal:
        return None, lambda: None
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    prog = Progress(
        TextColumn(label, markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    )
    task = prog.add_task(label, total=total)
    prog.start()

    def cb(done: int, total_: int) -> None:
        prog.update(task, completed=done, total=total_)

    return cb, prog.stop


def png(fig: Any) -> bytes:
    """A figure as the PNG bytes a command writes (110 dots per inch)."""
    from ..present.figures import render

    return render(fig, dpi=110)


def sizes(s: Any) -> tuple[int, int, int]:
    """DOFs, elements and excitation columns of a scenario's vehicle (for the estimates)."""
    from ..studies.build import build_vehicle

    v = build_vehicle(s.vehicle)
    return len(v.dofs), len(v.elements), 2 * len(v.road_elements) + len(v.forces)
