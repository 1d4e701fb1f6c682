"""Output folders and files: new dated folders, no silent overwrite, atomic replacement."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from datetime import datetime
from pathlib import Path

from .errors import InputError

__all__ = ["DEFAULT_ROOT", "prepare_out", "remove_empty_created", "write_atomic", "write_csv"]

#: Default parent of output folders (listed in .gitignore).
DEFAULT_ROOT = Path("ridetherm-out")

#: Folders this process created, so that a command that fails leaves no empty folder behind.
_CREATED: list[Path] = []


def remove_empty_created() -> None:
    """Remove the output folders this process created if they are still empty."""
    while _CREATED:
        p = _CREATED.pop()
        try:
            p.rmdir()  # only succeeds on an empty folder
        except OSError:
            pass


def prepare_out(out: Path | None, command: str, *, overwrite: bool) -> Path:
    """The folder a command writes to, created if needed.

    Without ``out`` a new folder ``./ridetherm-out/<command>-<YYYYmmdd-HHMMSS>[-k]`` is made, so
    repeated runs never collide. An explicit ``out`` must be new or empty: a folder that
    already holds anything is refused unless ``overwrite`` (a command writes several files,
    and none of a user's earlier results may be replaced without being asked).
    """
    if out is None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        base = DEFAULT_ROOT / f"{command}-{stamp}"
        path, k = base, 1
        while True:
            try:
                path.mkdir(parents=True, exist_ok=False)
                _CREATED.append(path)
                return path
            except FileExistsError:
                k += 1
                path = base.with_name(f"{base.name}-{k}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "a folder (it is a file)", "name a folder")
    if out.exists() and not overwrite:
        taken = sorted(p.name for p in out.iterdir())
        if taken:
            raise InputError(
                "--out",
                str(out),
                f"a new or empty folder (it holds {len(taken)} entries, e.g. {taken[0]})",
                "pass --overwrite to replace what the command writes, or name another folder",
            )
    if not out.exists():
        out.mkdir(parents=True)
        _CREATED.append(out)
    return out


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write a file so that a crash mid-write leaves any previous version intact.

    The data go to a temporary file in the same folder, are flushed to disk, and replace the
    target with one ``os.replace`` (atomic on POSIX and Windows).
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp makes the file private (0600); results are meant to be shared: the mode of
        # the file replaced, or what the user's umask gives a new file
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(path: Path, rows: Iterable[Mapping[str, object]], columns: Sequence[str]) -> None:
    """Tidy CSV with a header, written atomically; floats with full precision (repr)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    write_atomic(path, buf.getvalue())
