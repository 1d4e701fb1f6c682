"""The command-line contract: outputs, exit codes, one-line errors, no silent overwrite."""

from __future__ import annotations

import csv
import math
import sys
import tomllib
from pathlib import Path

import pytest

from clihelp import run_cli
from ridetherm import cli
from ridetherm.presets import TABLE3
from ridetherm.scenario import load_scenario, paper_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    mp = pytest.MonkeyPatch()
    mp.setattr(sys, "argv", ["ridetherm", "paper", "--out", str(out), "--overwrite"])
    with pytest.raises(SystemExit) as e:
        cli.main()
        raise SystemExit(0)
    mp.undo()
    assert (e.value.code or 0) == 0
    return out


def read_csv(p):
    with open(p, newline="") as f:
        return list(csv.DictReader(f))


def test_paper_reproduces_table3_within_factor_3_and_claims(paper_out):
    rows = read_csv(paper_out / "table3.csv")
    assert {"powertrain", "element", "rms_W", "mean_W", "energy_J", "paper_rms_W"} <= set(rows[0])
    assert len(rows) == 6
    got = {(r["powertrain"], r["element"]): float(r["rms_W"]) for r in rows}
    for (p, el), v in got.items():
        assert (
            float(
                next(r for r in rows if (r["powertrain"], r["element"]) == (p, el))["paper_rms_W"]
            )
            == TABLE3[p][el]
        )
        assert 1 / 3 < v / TABLE3[p][el] < 3, (p, el, v)
    for p in ("ice", "em"):
        assert got[(p, "tyre")] > got[(p, "suspension")] > got[(p, "mount")]
    assert got[("em", "tyre")] > got[("ice", "tyre")]
    assert got[("em", "suspension")] < got[("ice", "suspension")]
    assert got[("em", "mount")] < got[("ice", "mount")]
    for r in rows:
        assert math.isfinite(float(r["mean_W"])) and float(r["energy_J"]) > 0


#: Our Table 3 with the preset defaults (seed 1). The run is deterministic: a change here is a
#: change of the physics, the defaults or the numerics, and must be explained.
OURS = {("ice", "tyre"): 4681798.297918982, ("ice", "suspension"): 26225.666301719102,
        ("ice", "mount"): 2.6613939267276887, ("em", "tyre"): 4699350.32572006,
        ("em", "suspension"): 19783.045172083224, ("em", "mount"): 0.5542894607826613}  # fmt: skip


def test_paper_values_are_pinned_and_within_a_factor_2(paper_out):
    rows = read_csv(paper_out / "table3.csv")
    for r in rows:
        key = (r["powertrain"], r["element"])
        assert float(r["rms_W"]) == pytest.approx(OURS[key], rel=1e-9), key
        assert 0.5 < float(r["ratio_to_paper"]) < 2.0, key  # README: within a factor of 2


def test_paper_writes_inputs_and_figures(paper_out):
    for f in (
        "inputs.csv",
        "paper-ice.toml",
        "paper-em.toml",
        "fig3_em_mount_power.png",
        "fig5_input_coherence.png",
        "coherence.csv",
        "report.html",
    ):
        assert (paper_out / f).stat().st_size > 0, f
    inputs = read_csv(paper_out / "inputs.csv")
    src = {(r["scenario"], r["field"]): r["source"] for r in inputs}
    assert src[("paper-ice", "road.A0")].startswith("assumption")
    assert src[("paper-em", "vehicle.m2")] == "paper Table 1 (EM)"
    assert src[("paper-ice", "vehicle.x8")] == "paper Table 2"


def test_paper_refuses_to_overwrite(paper_out, monkeypatch, capsys):
    before = (paper_out / "table3.csv").read_bytes()
    code, _, err = run_cli(["paper", "--out", paper_out], monkeypatch, capsys)
    assert code == 2
    assert "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert (paper_out / "table3.csv").read_bytes() == before


def test_default_out_folders_never_collide(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scen = tmp_path / "s.toml"
    scen.write_text("[solver]\nsteps = 200\n[road]\nharmonics = 5\n")
    for _ in range(2):
        code, _, err = run_cli(["run", scen, "--no-plots"], monkeypatch, capsys)
        assert code == 0, err
    folders = sorted((tmp_path / "ridetherm-out").iterdir())
    assert len(folders) == 2 and all((f / "summary.csv").exists() for f in folders)


def test_run_writes_summary_and_histories(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    code, _, err = run_cli(
        ["run", ROOT / "scenarios" / "explicit-road.toml", "--out", out, "--histories"],
        monkeypatch, capsys,
    )  # fmt: skip
    assert code == 0, err
    rows = read_csv(out / "summary.csv")
    assert [r["element"] for r in rows] == ["tyre", "suspension", "mount"]
    assert all(r["powertrain"] == "ice" for r in rows)
    hist = read_csv(out / "histories.csv")
    assert len(hist) == 5001 and "P_mount_W" in hist[0]
    assert all(float(h["P_tyre_W"]) >= 0 for h in hist)


def test_shipped_scenarios_equal_the_presets():
    assert load_scenario(ROOT / "scenarios" / "paper-ice.toml") == paper_scenario("ice")
    assert load_scenario(ROOT / "scenarios" / "paper-em.toml") == paper_scenario("em")
    with open(ROOT / "scenarios" / "explicit-road.toml", "rb") as f:
        assert tomllib.load(f)["road"]["kind"] == "table"


BAD = [
    ("[vehicle]\nm1 = 0.0\n", "vehicle.m1"),
    ("[vehicle]\nm2 = -1600.0\n", "vehicle.m2"),
    ("[vehicle]\nx8 = nan\n", "vehicle.x8"),
    ("[vehicle]\nx1 = inf\n", "vehicle.x1"),
    ("[solver]\ndt = 0.0\n", "solver.dt"),
    ("[solver]\ndt = -1e-3\n", "solver.dt"),
    ("[road]\nspeeed = 20.0\n", "road.speeed"),
    ("[road]\nf_max = 800.0\n", "road.f_max"),
    ("bogus = 1\n", "bogus"),
]


@pytest.mark.parametrize(("text", "field"), BAD)
def test_bad_input_one_line_exit_2(text, field, tmp_path, monkeypatch, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text(text)
    out = tmp_path / "o"
    code, _, err = run_cli(["run", scen, "--out", out], monkeypatch, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], err
    assert "Traceback" not in err
    assert not (out / "summary.csv").exists()


def test_divergence_exit_1_names_time_and_element(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "div.toml"
    scen.write_text("[road]\nf_max = 45.0\n[solver]\ndt = 0.01\nsteps = 400\n")
    out = tmp_path / "o"
    # the stability pre-check refuses this step ...
    code, _, err = run_cli(["run", scen, "--out", out], monkeypatch, capsys)
    assert code == 2 and "solver.dt" in err and "--unsafe" in err
    assert len(err.strip().splitlines()) == 1
    # ... and forced with --unsafe the run really diverges
    code, _, err = run_cli(["run", scen, "--out", out, "--unsafe"], monkeypatch, capsys)
    err = "\n".join(x for x in err.splitlines() if "warning" not in x)
    assert code == 1
    assert "diverged at t = " in err and "'tyre'" in err and len(err.strip().splitlines()) == 1
    assert not (out / "summary.csv").exists()


def test_help_is_useful(monkeypatch, capsys):
    code, out, _ = run_cli(["--help"], monkeypatch, capsys)
    assert code == 0 and "paper" in out and "run" in out
    code, out, _ = run_cli(["run", "--help"], monkeypatch, capsys)
    assert code == 0 and "--out" in out and "--overwrite" in out


def test_no_command_overwrites_another_commands_results(paper_out, monkeypatch, capsys):
    """`run` into a folder of `paper` results would replace its inputs.csv and figures."""
    before = {p.name: p.read_bytes() for p in paper_out.iterdir()}
    scen = ROOT / "scenarios" / "paper-ice.toml"
    for args in (["run", scen], ["coherence", scen], ["montecarlo", scen, "--runs", "2"],
                 ["sweep", scen, "--vary", "vehicle.x9=7000"]):  # fmt: skip
        code, _, err = run_cli([*args, "--out", paper_out], monkeypatch, capsys)
        assert code == 2 and "--overwrite" in err, (args, err)
    assert {p.name: p.read_bytes() for p in paper_out.iterdir()} == before


def test_coherence_csv_columns_and_command(paper_out, tmp_path, monkeypatch, capsys):
    rows = read_csv(paper_out / "coherence.csv")
    cols = {"powertrain", "kind", "input", "output", "frequency_Hz", "coherence", "n_averages"}
    assert cols <= set(rows[0])
    assert {r["kind"] for r in rows} == {"ordinary", "partial", "multiple"}
    assert {r["powertrain"] for r in rows} == {"ice", "em"}
    f = [float(r["frequency_Hz"]) for r in rows]
    assert 0.05 <= min(f) and max(f) <= 500.0
    assert all(0.0 <= float(r["coherence"]) <= 1.0 for r in rows)
    scen = tmp_path / "s.toml"
    scen.write_text(
        '[powertrain]\nkind = "em"\n[solver]\nsteps = 4000\n[analysis]\nnperseg = 512\n'
    )
    code, out, err = run_cli(["coherence", scen, "--out", tmp_path / "c"], monkeypatch, capsys)
    assert code == 0, err
    assert "n_d" in out and (tmp_path / "c" / "coherence.csv").exists()
    assert (tmp_path / "c" / "partial_mount_em.png").exists()
    code, _, err = run_cli(["coherence", ROOT / "scenarios" / "paper-ice.toml", "--out",
                            tmp_path / "d"], monkeypatch, capsys)  # fmt: skip
    assert code == 0, err
    bad = tmp_path / "b.toml"
    bad.write_text("[solver]\nsteps = 100\n")  # nperseg 2048 > 101 samples
    code, _, err = run_cli(["coherence", bad, "--out", tmp_path / "e"], monkeypatch, capsys)
    assert code == 2 and "analysis.nperseg" in err
