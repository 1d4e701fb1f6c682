"""The HTML report (issue 4): content from the run, assumptions marked, figures, overwrite
safety, the ``ridetherm report`` command, and a real headless-browser check."""

from __future__ import annotations

import csv
import html
import os
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from clihelp import run_cli, run_main
from ridetherm import __version__
from ridetherm.errors import InputError
from ridetherm.report import (
    build_report,
    format_number,
    plausibility_warnings,
    write_report,
)
from ridetherm.scenario import dump_scenario, paper_scenario, parse_scenario, sourced_fields
from ridetherm.study import run_scenarios

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium", path="/usr/bin")


@pytest.fixture(scope="module")
def paper_report(tmp_path_factory):
    """`ridetherm paper --out DIR --no-plots --no-report`, then `ridetherm report DIR`."""
    out = tmp_path_factory.mktemp("paper")
    for args in (["paper", "--out", out, "--no-plots", "--no-report"], ["report", out]):
        assert run_main(args) == 0, args
    path = out / "report.html"
    return out, path, path.read_text(encoding="utf-8")


def _short(powertrain: str, steps: int = 4096):
    data = tomllib.loads(dump_scenario(paper_scenario(powertrain)))
    data["solver"]["steps"] = steps
    return parse_scenario(data)


@pytest.fixture(scope="module")
def short_study():
    return run_scenarios([_short("ice"), _short("em")])


def test_report_table3_numbers_are_the_runs(paper_report):
    out, _, text = paper_report
    with open(out / "table3.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    for r in rows:
        for key in ("rms_W", "paper_rms_W", "ratio_to_paper", "mean_W", "energy_J"):
            s = format_number(float(r[key]))
            assert f"<td>{s}</td>" in text, (r["powertrain"], r["element"], key, s)
    assert "holds: EM tyre &gt; ICE tyre" in text or "EM tyre &gt; ICE tyre" in text
    assert f"ridetherm {__version__}" in text
    assert "ridetherm report" in text  # the command line
    assert "road.seed = 1" in text


def test_report_marks_every_assumption(paper_report):
    out, _, text = paper_report
    body = text.split('id="inputs"', 1)[1]
    rows = re.findall(r"<tr( class=\"assumed\")?><td>([^<]*)</td>(.*?)</tr>", body)
    by_field: dict[str, list[bool]] = {}
    for cls, field, rest in rows:
        by_field.setdefault(html.unescape(field), []).append(
            bool(cls) and '<span class="badge">assumed</span>' in rest
        )
    s = paper_scenario("ice")
    n_assumed = 0
    for field, _, _, src in sourced_fields(s):
        marked = by_field[field]
        if src.startswith("assumption"):
            n_assumed += 1
            assert all(marked), field
        else:
            assert not any(marked), field
    assert n_assumed >= 5  # A0, B0, v, phases, rod ratio, …
    for name in ("paper-ice", "paper-em"):  # the scenario files are embedded
        toml = (out / f"{name}.toml").read_text(encoding="utf-8")
        assert html.escape(toml) in text


def test_report_has_all_figures_as_data_uris(paper_report):
    _, _, text = paper_report
    imgs = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    # Fig. 3, power of each run, Fig. 5, Figs. 6–11, multiple coherence of each run
    assert len(imgs) == 12
    for num in (3, 5, 6, 7, 8, 9, 10, 11):
        assert f"<figcaption>Fig. {num} — " in text, num
    assert "http://" not in text and "https://" not in text  # nothing external


def test_report_checks_and_warnings(paper_report, short_study):
    _, _, text = paper_report
    for word in ("step halved", "sampling bias", "Adaptive cross-check", "relative residual"):
        assert word in text
    w = plausibility_warnings(short_study)
    assert any("tyre damping 8000 N s/m" in x for x in w)
    assert any("tyre RMS power" in x for x in w)
    assert any("mean suspension power" in x for x in w)
    assert "outside the literature range" in text


def test_report_from_python_and_extra_warnings(short_study):
    text = build_report(short_study, command="pytest", extra_warnings=["extra note"],
                        adaptive_duration=0.02)  # fmt: skip
    assert "extra note" in text and "<code>pytest</code>" in text
    assert text.count("data:image/png;base64,") == 12


def test_write_report_refuses_and_replaces_atomically(short_study, tmp_path, monkeypatch):
    p = tmp_path / "report.html"
    p.write_text("OLD", encoding="utf-8")
    with pytest.raises(InputError, match="--overwrite"):
        write_report(short_study, p, adaptive_duration=0.02)
    assert p.read_text(encoding="utf-8") == "OLD"

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        write_report(short_study, p, overwrite=True, adaptive_duration=0.02)
    assert p.read_text(encoding="utf-8") == "OLD"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["report.html"]  # no temp left
    monkeypatch.undo()
    write_report(short_study, p, overwrite=True, adaptive_duration=0.02)
    assert p.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")


def test_cli_report_errors(paper_report, tmp_path, monkeypatch, capsys):
    out, path, _ = paper_report
    before = path.stat().st_mtime_ns
    code, _, err = run_cli(["report", out], monkeypatch, capsys)
    assert code == 2 and "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert path.stat().st_mtime_ns == before
    code, _, err = run_cli(["report", tmp_path / "missing"], monkeypatch, capsys)
    assert code == 2 and "FOLDER" in err
    code, _, err = run_cli(["report", tmp_path], monkeypatch, capsys)
    assert code == 2 and "*.toml" in err


def test_report_opens_in_headless_chromium(paper_report, tmp_path):
    if CHROMIUM is None:
        pytest.skip("chromium not installed: apt-get install chromium")
    _, path, text = paper_report
    n_img = text.count("<img ")
    assert n_img == 12  # Fig. 3, 2 power, Fig. 5, Figs. 6–11, 2 multiple coherence
    base = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--enable-logging=stderr", "--v=0"]  # fmt: skip
    url = path.resolve().as_uri()
    dom = subprocess.run(
        [*base, f"--user-data-dir={tmp_path / 'u1'}", "--dump-dom", url],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert dom.returncode == 0, dom.stderr[-2000:]
    body = re.search(r"<body[^>]*>", dom.stdout)
    assert body, dom.stdout[:500]
    tag = body.group(0)
    assert f'data-images-ok="{n_img}/{n_img}"' in tag, tag
    assert 'data-errors="0"' in tag, tag
    console = [ln for ln in dom.stderr.splitlines() if "CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console
    art = ROOT / "test-artifacts"
    art.mkdir(exist_ok=True)
    png = art / "report.png"
    png.unlink(missing_ok=True)
    shot = subprocess.run(
        [*base, f"--user-data-dir={tmp_path / 'u2'}", f"--screenshot={png}",
         "--window-size=1200,3000", url],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert shot.returncode == 0, shot.stderr[-2000:]
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_report_on_a_run_folder(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    code, _, err = run_cli(
        ["run", ROOT / "scenarios" / "realistic-iso-c.toml", "--out", out, "--no-plots"],
        monkeypatch, capsys,
    )  # fmt: skip
    assert code == 0, err
    code, _, err = run_cli(["report", out, "--out", tmp_path / "rep"], monkeypatch, capsys)
    assert code == 0, err
    text = (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")
    # mount power, power of the run, input coherence, 3 partial, multiple coherence
    assert text.count("data:image/png;base64,") == 7
    assert "Fig. 6" not in text  # not the paper's study: no paper figure numbers
    assert "realistic-iso-c.toml" in text
