"""Shared set-up of the tests: a plotting backend without a display, and one run of
``ridetherm paper`` that the command-line and report tests read (it is the slowest command;
running it once keeps the suite fast)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")

import pytest
from hypothesis import HealthCheck, settings

from clihelp import run_main

# Hypothesis's deadline of 200 ms an example and its "too slow" health check are wall-clock
# limits, which a busy machine breaks: off here, as every time limit in the tests (hang.py)
settings.register_profile("ridetherm", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ridetherm")

#: Fixtures that take seconds to make (a whole command's run, a Dask cluster): every test that
#: uses one is ``slow`` (the marker of pyproject.toml; the others carry it where they are)
SLOW_FIXTURES = frozenset({"paper_run", "full_car_run", "walk", "cluster", "scheduler_address"})


#: Session fixtures that several files read: those files form one group of xdist's
#: ``--dist loadgroup`` (pyproject.toml), on one worker, so that each runs once in the suite
#: and not once on every worker that runs one of the files
SHARED_FIXTURES = frozenset({"paper_run", "full_car_run"})
SHARED_GROUP = "paper-and-full-car"

#: The groups that take the longest (minutes on two cores: kernels compiled for their own
#: topologies, the oracle on long records, whole commands, a browser, a server, a cluster),
#: longest first. xdist hands out the groups in collection order (``--no-loadscope-reorder``):
#: these start first, so that none of them is left to run alone at the end while the other
#: worker is idle (the drive unit's and the design study's groups each compile a kernel of
#: their own: started last, they were the suite's tail). The paper-and-full-car group and the
#: hardware file start together; the what-if page's file, which reuses the full car's kernel
#: compiled by the first, comes after them. Only the order changes; every test runs as before.
LONG_GROUPS = (
    "tests/test_hardware.py",
    SHARED_GROUP,
    "tests/test_serve.py",
    "tests/test_core.py",
    "tests/test_walkthrough.py",
    "tests/test_drive.py",
    "tests/test_hostile_commands.py",
    "tests/test_drive_unit.py",
    "tests/test_batch.py",
    "tests/test_cluster.py",
    "tests/test_design.py",
    "tests/test_drive_quasi_steady.py",
    "tests/test_executor.py",
)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    shared = set()
    for item in items:
        names = getattr(item, "fixturenames", ())
        if SLOW_FIXTURES.intersection(names):
            item.add_marker(pytest.mark.slow)
        if SHARED_FIXTURES.intersection(names):
            shared.add(item.path)
    rank = {g: i for i, g in enumerate(LONG_GROUPS)}
    order = {}
    for item in items:
        # a file is one group (its module fixtures made once), as under --dist loadfile
        if item.path in shared:
            group = SHARED_GROUP
        else:
            group = item.path.relative_to(config.rootpath).as_posix()
        item.add_marker(pytest.mark.xdist_group(group))
        order[item.nodeid] = rank.get(group, len(LONG_GROUPS))
    items.sort(key=lambda item: order[item.nodeid])  # stable: the rest keep their order


class PaperRun(NamedTuple):
    """The output folder of ``ridetherm paper --out FOLDER`` and what it printed."""

    folder: Path
    stdout: str
    stderr: str


@pytest.fixture(scope="session")
def paper_run(tmp_path_factory: pytest.TempPathFactory) -> PaperRun:
    """``ridetherm paper --out FOLDER`` (figures and report included), run once."""
    folder = tmp_path_factory.mktemp("paper") / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = run_main(["paper", "--out", folder])
    assert code == 0, stderr.getvalue()
    return PaperRun(folder, stdout.getvalue(), stderr.getvalue())


#: The shipped scenarios.
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="session")
def full_car_run(tmp_path_factory: pytest.TempPathFactory) -> PaperRun:
    """``ridetherm run FILE --histories`` of the shipped mid-size ICE full car, shortened to
    1 s (Welch segments of 256 samples to fit), run once: the suite's one full-car topology."""
    import tomllib

    import tomli_w

    data = tomllib.loads((SCENARIOS / "realistic-full-ice.toml").read_text(encoding="utf-8"))
    data["solver"]["duration"] = "1 s"
    data["analysis"]["nperseg"] = 256
    base = tmp_path_factory.mktemp("full-car")
    scenario = base / "realistic-full-ice.toml"
    scenario.write_text(tomli_w.dumps(data), encoding="utf-8")
    folder = base / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = run_main(["run", scenario, "--out", folder, "--histories"])
    assert code == 0, stderr.getvalue()
    return PaperRun(folder, stdout.getvalue(), stderr.getvalue())
