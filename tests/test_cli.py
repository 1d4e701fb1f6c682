"""The command-line contract: the paper's Table 3 and claims, the files each command writes,
exit codes, one-line errors, no silent overwrite, help; shipped scenarios against the presets."""

from __future__ import annotations

import csv
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from clihelp import run_cli
from hang import HANG
from ridetherm import __version__
from ridetherm.analysis.ride_metrics import RIDE_COLUMNS
from ridetherm.analysis.thermal import summary_rows
from ridetherm.errors import InputError
from ridetherm.io.datasets import read_results
from ridetherm.io.scenario import FullVehicle, is_paper, load_scenario, paper_scenario
from ridetherm.model.kinematics import deflections, dissipated_power
from ridetherm.model.presets import MASSES, TABLE3, paper_vehicle
from ridetherm.solve.engine import simulate
from ridetherm.studies.build import build, build_vehicle
from ridetherm.studies.paper import PAPER_COLUMNS
from ridetherm.studies.run import coherence, run_scenarios

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def read_csv(p: Path) -> list[dict[str, str]]:
    with open(p, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


# --- ridetherm paper ------------------------------------------------------------------------

#: Our Table 3 with the preset defaults (seed 1). The run is deterministic: a change here is a
#: change of the physics, the defaults or the numerics, and must be explained.
OURS = {
    ("ice", "tyre"): 4681798.297918982,
    ("ice", "suspension"): 26225.666301719102,
    ("ice", "mount"): 2.6613939267276887,
    ("em", "tyre"): 4699350.32572006,
    ("em", "suspension"): 19783.045172083224,
    ("em", "mount"): 0.5542894607826613,
}


def test_paper_table3_columns_rows_and_pinned_values(paper_run):
    rows = read_csv(paper_run.folder / "table3.csv")
    assert tuple(rows[0]) == PAPER_COLUMNS
    assert [(r["scenario"], r["powertrain"], r["element"]) for r in rows] == [
        (f"paper-{p}", p, el) for p in ("ice", "em") for el in ("tyre", "suspension", "mount")
    ]
    for r in rows:
        key = (r["powertrain"], r["element"])
        rms, paper = float(r["rms_W"]), float(r["paper_rms_W"])
        assert r["status"] == "ok"
        assert rms == pytest.approx(OURS[key], rel=1e-9), key
        assert paper == TABLE3[key[0]][key[1]]  # the published value, paper Table 3
        assert float(r["ratio_to_paper"]) == pytest.approx(rms / paper, rel=1e-12)
        # README: the defaults reproduce Table 3 within a factor of 2
        assert 0.5 < rms / paper < 2.0, key
        assert math.isfinite(float(r["mean_W"])) and float(r["energy_J"]) > 0
        # the power is never negative, so its mean is at most its RMS (Cauchy–Schwarz)
        assert 0 < float(r["mean_W"]) < rms


def test_paper_claims_all_hold(paper_run):
    got = {
        (r["powertrain"], r["element"]): float(r["rms_W"])
        for r in read_csv(paper_run.folder / "table3.csv")
    }
    # the paper's qualitative findings from its Table 3
    for p in ("ice", "em"):
        assert got[(p, "tyre")] > got[(p, "suspension")] > got[(p, "mount")]
    assert got[("em", "tyre")] > got[("ice", "tyre")]
    assert got[("em", "suspension")] < got[("ice", "suspension")]
    assert got[("em", "mount")] < got[("ice", "mount")]
    # and the command says so, claim by claim
    holds = [ln for ln in paper_run.stdout.splitlines() if ln.strip().startswith("holds")]
    assert len(holds) == 5 and "FAILS" not in paper_run.stdout, paper_run.stdout


FIGURES = [
    "fig3_em_mount_power.png",
    "fig5_input_coherence.png",
    *[
        f"fig{n}_partial_{el}_{p}.png"
        for n, (el, p) in enumerate(
            [(e, p) for e in ("tyre", "suspension", "mount") for p in ("ice", "em")], 6
        )
    ],
    "power_paper-ice.png",
    "power_paper-em.png",
    "multiple_paper-ice.png",
    "multiple_paper-em.png",
    "comparison.png",
]


def test_paper_writes_its_files_and_a_complete_manifest(paper_run):
    folder = paper_run.folder
    expected = {
        "table3.csv",
        "compare.csv",
        "inputs.csv",
        "coherence.csv",
        "paper-ice.toml",
        "paper-em.toml",
        "results.nc",
        "report.html",
        *FIGURES,
    }
    names = {p.name for p in folder.iterdir()}
    assert names == expected | {"manifest.json"}
    for name in expected:
        assert (folder / name).stat().st_size > 0, name
    for name in FIGURES:
        assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["complete"] is True and manifest["command"] == "paper"
    assert manifest["version"] == __version__  # the manifest names the software that wrote it
    listed = {f["name"]: f for f in manifest["files"]}
    assert set(listed) == expected
    for name, rec in listed.items():  # sizes and digests of what is on disk
        data = (folder / name).read_bytes()
        assert rec["bytes"] == len(data) and rec["sha256"] == hashlib.sha256(data).hexdigest()


def test_paper_inputs_name_every_value_and_its_source(paper_run):
    rows = read_csv(paper_run.folder / "inputs.csv")
    assert tuple(rows[0]) == ("scenario", "field", "value", "unit", "source")
    src = {(r["scenario"], r["field"]): r["source"] for r in rows}
    unit = {(r["scenario"], r["field"]): r["unit"] for r in rows}
    assert src[("paper-ice", "road.A0")].startswith("default: calibration")
    assert src[("paper-ice", "road.speed")].startswith("default: assumption")
    assert src[("paper-ice", "vehicle.x8")] == "default: paper Table 2"
    assert unit[("paper-ice", "vehicle.x10")] == "N s²/m²"
    # the masses come from the paper's Table 1, for both vehicles
    assert "paper Table 1 (EM)" in src[("paper-em", "vehicle.m2")]
    assert "paper Table 1 (ICE)" in src[("paper-ice", "vehicle.m2")]
    # the scenario files written beside the results are the paper's scenarios
    for p in ("ice", "em"):
        assert load_scenario(paper_run.folder / f"paper-{p}.toml") == paper_scenario(p)


def test_paper_refuses_to_overwrite(paper_run, monkeypatch, capsys):
    before = {p.name: p.read_bytes() for p in paper_run.folder.iterdir()}
    code, _, err = run_cli(["paper", "--out", paper_run.folder], monkeypatch, capsys)
    assert code == 2
    assert "--overwrite" in err and len(err.strip().splitlines()) == 1, err
    assert {p.name: p.read_bytes() for p in paper_run.folder.iterdir()} == before


def test_no_command_overwrites_another_commands_results(paper_run, monkeypatch, capsys):
    """`run` into a folder of `paper` results would replace its inputs.csv and figures."""
    before = {p.name: p.read_bytes() for p in paper_run.folder.iterdir()}
    scen = SCENARIOS / "paper-ice.toml"
    for args in (
        ["run", scen],
        ["coherence", scen],
        ["montecarlo", scen, "--runs", "2"],
        ["sweep", scen, "--vary", "vehicle.x9=7000"],
    ):
        code, _, err = run_cli([*args, "--out", paper_run.folder], monkeypatch, capsys)
        assert code == 2 and "--overwrite" in err, (args, err)
        assert len(err.strip().splitlines()) == 1, (args, err)
    assert {p.name: p.read_bytes() for p in paper_run.folder.iterdir()} == before


def test_coherence_csv_of_the_paper(paper_run):
    rows = read_csv(paper_run.folder / "coherence.csv")
    assert tuple(rows[0]) == (
        "scenario",
        "powertrain",
        "kind",
        "input",
        "output",
        "frequency_Hz",
        "coherence",
        "n_averages",
        "significance",
        "valid",
    )
    assert {r["kind"] for r in rows} == {"ordinary", "partial", "multiple"}
    assert {(r["scenario"], r["powertrain"]) for r in rows} == {
        ("paper-ice", "ice"),
        ("paper-em", "em"),
    }
    f = [float(r["frequency_Hz"]) for r in rows]
    assert 0.05 <= min(f) and max(f) <= 500.0  # the analysis band of paper §2
    assert all(0.0 <= float(r["coherence"]) <= 1.0 for r in rows)
    # Welch over 20 s in segments of 2048 samples, half overlap: (20001 − 1024) // 1024 = 18
    assert {r["n_averages"] for r in rows} == {"18"}
    # a masked bin is written as 0 and marked invalid, never as NaN
    assert all(float(r["coherence"]) == 0.0 for r in rows if r["valid"] == "False")


# --- ridetherm run ----------------------------------------------------------------------------


def test_run_writes_summary_and_histories(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    code, _, err = run_cli(
        ["run", SCENARIOS / "explicit-road.toml", "--out", out, "--histories", "--no-plots"],
        monkeypatch,
        capsys,
    )
    assert code == 0, err
    rows = read_csv(out / "summary.csv")
    assert tuple(rows[0]) == (
        "scenario",
        "powertrain",
        "element",
        "rms_W",
        "mean_W",
        "energy_J",
        *RIDE_COLUMNS,
        "status",
    )
    assert [(r["scenario"], r["powertrain"], r["element"]) for r in rows] == [
        ("explicit-road", "ice", el) for el in ("tyre", "suspension", "mount")
    ]
    hist = read_csv(out / "histories.csv")
    assert len(hist) == 5001  # steps + 1 output samples
    assert tuple(hist[0]) == (
        "t_s",
        "road_tyre_m",
        "road_rate_tyre_m_s",
        "force_powertrain_N",
        "q_unsprung_m",
        "v_unsprung_m_s",
        "q_sprung_m",
        "v_sprung_m_s",
        "q_powertrain_m",
        "v_powertrain_m_s",
        "P_tyre_W",
        "P_suspension_W",
        "P_mount_W",
    )
    data = np.array([[float(x) for x in h.values()] for h in hist])
    np.testing.assert_array_equal(data[:, 0], np.arange(5001) * 1e-3)
    # the written power is eq. 9 of the written velocities and road rate (17 digits: exact)
    s = load_scenario(SCENARIOS / "explicit-road.toml")
    case, _ = build(s)
    v = case.vehicle
    p = dissipated_power(
        v.dampers, deflections(v.incidence, v.road_elements, data[:, [5, 7, 9]], data[:, [2]])
    )
    np.testing.assert_allclose(data[:, 10:], p, rtol=1e-12, atol=0)
    assert np.all(data[:, 10:] >= 0)
    # and the summary's mean is that of the written samples
    for i, r in enumerate(rows):
        assert float(r["mean_W"]) == pytest.approx(data[:, 10 + i].mean(), rel=1e-12)
    assert {p.name for p in out.iterdir()} == {
        "summary.csv",
        "road.csv",  # the road's IRI per track
        "histories.csv",
        "inputs.csv",
        "explicit-road.toml",
        "results.nc",
        "manifest.json",
    }
    # results.nc, which `ridetherm report` reads, holds the summary's numbers (both exact)
    saved = read_results(out / "results.nc").results[0]
    assert saved.element_names == ("tyre", "suspension", "mount")
    for i, r in enumerate(rows):
        for q, col in (("rms", "rms_W"), ("mean", "mean_W"), ("energy", "energy_J")):
            assert float(r[col]) == getattr(saved, q)[0, i], (q, i)


def test_run_of_a_full_car_names_every_dof_element_contact_and_force(full_car_run):
    hist = full_car_run.folder / "histories.csv"
    header = hist.read_text(encoding="utf-8").splitlines()[0].split(",")
    corners = ("fl", "fr", "rl", "rr")
    want = ["t_s"]
    for c in corners:
        want += [f"road_tyre_{c}_m", f"road_rate_tyre_{c}_m_s"]
    want += ["force_powertrain_N", "force_torque_N"]
    for d, u in (
        ("body", "m"),
        ("pitch", "rad"),
        ("roll", "rad"),
        *[(f"wheel_{c}", "m") for c in corners],
        ("powertrain", "m"),
        ("powertrain_pitch", "rad"),
        ("powertrain_roll", "rad"),
    ):
        want += [f"q_{d}_{u}", f"v_{d}_{u}_s"]
    for c in corners:
        want += [f"P_{e}_{c}_W" for e in ("tyre", "suspension", "bump_stop", "rebound_stop")]
    want += ["P_bar_f_W", "P_bar_r_W", "P_mount_1_W", "P_mount_2_W", "P_mount_3_W"]
    assert header == want
    rows = read_csv(full_car_run.folder / "summary.csv")
    assert [r["element"] for r in rows] == [w[2:-2] for w in want if w.startswith("P_")]
    assert all(r["status"] == "ok" for r in rows)
    # every damped element heats; a bar is a spring only, a stop heats only once reached
    for r in rows:
        heats = float(r["mean_W"]) > 0
        assert (
            heats
            if r["element"].startswith(("tyre", "suspension", "mount"))
            else (not r["element"].startswith("bar") or not heats)
        ), r
    assert {p.suffix for p in full_car_run.folder.iterdir()} >= {".png"}  # power figures


def test_default_out_folders_never_collide(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scen = tmp_path / "s.toml"
    scen.write_text("[solver]\nsteps = 200\n[road]\nharmonics = 5\n", encoding="utf-8")
    for _ in range(3):
        code, _, err = run_cli(["run", scen, "--no-plots"], monkeypatch, capsys)
        assert code == 0, err
    folders = sorted((tmp_path / "ridetherm-out").iterdir())
    assert len(folders) == 3
    assert all(f.name.startswith("run-") and (f / "summary.csv").exists() for f in folders)


BAD = [
    ("[vehicle]\nm1 = 0.0\n", "vehicle.m1"),
    ("[vehicle]\nm2 = -1600.0\n", "vehicle.m2"),
    ("[vehicle]\nx8 = nan\n", "vehicle.x8"),
    ("[vehicle]\nx1 = inf\n", "vehicle.x1"),
    ("[solver]\ndt = 0.0\n", "solver.dt"),
    ("[solver]\ndt = -1e-3\n", "solver.dt"),
    ("[road]\nspeeed = 20.0\n", "road.speeed"),
    ("[road]\nf_max = 800.0\n", "road.f_max"),
    ('[vehicle]\nkind = "full"\nbody_mass = "-1 t"\n', "vehicle.body_mass"),
    ("bogus = 1\n", "bogus"),
]


@pytest.mark.parametrize(("text", "field"), BAD)
def test_bad_input_one_line_exit_2(text, field, tmp_path, monkeypatch, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text(text, encoding="utf-8")
    out = tmp_path / "o"
    code, _, err = run_cli(["run", scen, "--out", out], monkeypatch, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], err
    assert "Traceback" not in err
    assert not out.exists()  # refused before anything is written


def test_divergence_exit_1_names_time_and_element(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "div.toml"
    scen.write_text("[road]\nf_max = 45.0\n[solver]\ndt = 0.01\nsteps = 400\n", encoding="utf-8")
    out = tmp_path / "o"
    # the stability pre-check refuses this step, naming the sub-steps that make it stable ...
    code, _, err = run_cli(["run", scen, "--out", out], monkeypatch, capsys)
    assert code == 2 and "solver.dt" in err and "solver.substeps >=" in err, err
    assert "--unsafe" in err and len(err.strip().splitlines()) == 1
    # ... and forced with --unsafe the run really diverges
    code, _, err = run_cli(["run", scen, "--out", out, "--unsafe"], monkeypatch, capsys)
    lines = [x for x in err.splitlines() if "warning" not in x]
    assert code == 1
    assert len(lines) == 1 and "diverged at t = " in lines[0] and "'tyre'" in lines[0], err
    assert "--unsafe: internal step 10 ms exceeds the RK4 stability limit" in err
    assert not (out / "summary.csv").exists()


_WIDE_TABLE = """
from ridetherm.cli.common import out, table
cols = ["element", "start", "peak", "final", "limit", "above", "vib.", "roll.", "c/c0"]
rows = [["suspension_rl", "20.0", "48.5", "48.2", "120", "0", "0.6949", "1391", "0.754"]]
out.print(table("t", cols, rows, right=cols[1:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize(("columns", "whole"), [(None, True), ("60", False)])
def test_a_piped_table_keeps_whole_names_unless_columns_says_otherwise(columns, whole):
    # with no terminal at all (a batch job's log), rich would take 80 columns and cut this
    # wider table's names short ("suspension_…"); $COLUMNS still decides where it is set
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    if columns is not None:
        env["COLUMNS"] = columns
    p = subprocess.run(
        [sys.executable, "-c", _WIDE_TABLE],
        stdin=subprocess.DEVNULL,  # no terminal on any standard stream
        capture_output=True,
        text=True,
        env=env,
        check=True,
        timeout=HANG,
    )
    assert ("suspension_rl" in p.stdout) is whole, p.stdout
    assert ("0.6949" in p.stdout) is whole, p.stdout


def test_help_is_useful(monkeypatch, capsys):
    code, out, _ = run_cli(["--help"], monkeypatch, capsys)
    assert code == 0
    for command in ("paper", "run", "coherence", "report", "montecarlo", "sweep"):
        assert command in out, command
    code, out, _ = run_cli(["run", "--help"], monkeypatch, capsys)
    assert code == 0
    for option in ("--out", "--overwrite", "--histories", "--unsafe", "--adaptive"):
        assert option in out, option
    monkeypatch.setenv("COLUMNS", "250")  # a wide terminal: no example cut short
    code, out, _ = run_cli(["sweep", "--help"], monkeypatch, capsys)
    text = "".join(c for c in out if c not in "│ \n")  # the help as one line, no box
    assert code == 0 and "road.road_class=B,C,D" in text and "vehicle.masses[1]" in text
    # where the results go by default, as the option's help says it
    assert "under./ridetherm-out/named<command>-<date>-<time>" in text
    code, out, _ = run_cli(["--version"], monkeypatch, capsys)
    assert code == 0 and f"ridetherm {__version__}" in out


# --- shipped scenarios ----------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.name)
def test_shipped_scenarios_load_and_build(path):
    s = load_scenario(path)
    assert s.name == path.stem  # the file name is the scenario's name
    case, solver = build(s)
    assert len(case.roads) == len(case.vehicle.road_elements) >= 1
    assert solver.duration > 0


def test_shipped_paper_scenarios_are_the_presets():
    plain = {"sources": {}, "description": ""}
    for p in ("ice", "em"):
        s = load_scenario(SCENARIOS / f"paper-{p}.toml")
        assert s.model_copy(update=plain) == paper_scenario(p).model_copy(update=plain)
        assert is_paper(s) and is_paper(paper_scenario(p))
        v, ref = build(s)[0].vehicle, paper_vehicle(MASSES[p])  # paper Tables 1–2
        np.testing.assert_array_equal(v.inertias, ref.inertias)
        assert [el.spring for el in v.elements] == [el.spring for el in ref.elements]
        assert [el.damper for el in v.elements] == [el.damper for el in ref.elements]
    # a paper scenario with any other setting is not the paper's: no Table 3 beside it
    s = paper_scenario("ice")
    assert not is_paper(s.model_copy(update={"solver": s.solver.model_copy(update={"steps": 10})}))


def test_explicit_road_chain_is_the_paper_ice_vehicle_element_by_element():
    # the file says so in its header
    v = build(load_scenario(SCENARIOS / "explicit-road.toml"))[0].vehicle
    ref = paper_vehicle(MASSES["ice"])
    for name in ("inertias", "incidence", "force_weights"):
        np.testing.assert_array_equal(getattr(v, name), getattr(ref, name), err_msg=name)
    assert [(e.spring, e.damper) for e in v.elements] == [
        (e.spring, e.damper) for e in ref.elements
    ]
    assert v.element_names == ref.element_names and v.element_kinds == ref.element_kinds


def test_realistic_full_ice_vehicle_is_the_full_car_default():
    # the full-car defaults are the mid-size ICE car of scenarios/realistic-full-ice.toml with
    # the paper's laws: the same masses, geometry, tyres and mount; its wheel rates (the file
    # gives its springs at the damper, to 3 digits); the file adds what a real car has (dyno
    # tables for the default's linear dampers, stops, bars)
    # — and its lumped mount becomes a drive unit on three mounts that share its rate and
    # damping
    v = build(load_scenario(SCENARIOS / "realistic-full-ice.toml"))[0].vehicle
    ref = build_vehicle(FullVehicle())
    dofs = [v.dof_names.index(n) for n in ref.dof_names]
    np.testing.assert_allclose(v.inertias[dofs], ref.inertias, rtol=1e-15)
    assert set(v.dof_names) - set(ref.dof_names) == {"powertrain_pitch", "powertrain_roll"}
    shared = [v.element_names.index(n) for n in ref.element_names if n != "mount"]
    mine = v.incidence[np.ix_(shared, dofs)]
    theirs = ref.incidence[[ref.element_names.index(v.element_names[e]) for e in shared]]
    np.testing.assert_allclose(mine, theirs, rtol=1e-15, err_msg="incidence")
    np.testing.assert_allclose(v.force_weights[0, dofs], ref.force_weights[0], rtol=1e-15)
    for e in shared:
        a, b = v.elements[e], ref.elements[ref.element_names.index(v.elements[e].name)]
        rtol = 1e-4 if a.kind == "suspension" else 1e-15
        np.testing.assert_allclose(a.spring.values, b.spring.values, rtol=rtol, err_msg=a.name)
        if a.kind != "suspension":
            np.testing.assert_allclose(a.damper.values, b.damper.values, rtol=1e-15)
    assert set(v.element_kinds) - set(ref.element_kinds) == {"bar", "stop"}
    mounts = [el for el in v.elements if el.kind == "mount"]
    (lumped,) = (el for el in ref.elements if el.kind == "mount")
    for law in ("spring", "damper"):
        total = sum(getattr(el, law).values[0] for el in mounts)
        assert total == pytest.approx(getattr(lumped, law).values[0], rel=1e-12), law


# --- studies of several scenarios -----------------------------------------------------------


def _short(s, steps: int = 2000, **update):
    return s.model_copy(update={"solver": s.solver.model_copy(update={"steps": steps}), **update})


def test_two_scenarios_of_one_powertrain_kind_keep_their_results_apart():
    base = paper_scenario("ice")
    a = _short(base, name="soft", vehicle=base.vehicle.model_copy(update={"x9": 5000.0}))
    b = _short(
        base,
        name="hard",
        vehicle=base.vehicle.model_copy(update={"x9": 9000.0}),
        analysis=base.analysis.model_copy(update={"nperseg": 512}),
    )
    study = run_scenarios([a, b])
    assert study.names == ["soft", "hard"] and study.powertrains == ["ice", "ice"]
    for s in (a, b):  # each result is its own scenario's, equal to a run of it alone
        alone = simulate(*build(s), store=False)
        np.testing.assert_allclose(study.result_of(s.name).rms, alone.rms, rtol=1e-12)
    assert not np.allclose(study.result_of("soft").rms, study.result_of("hard").rms)
    rows = summary_rows(study.results, study.names, study.powertrains)
    assert [r["scenario"] for r in rows] == ["soft"] * 3 + ["hard"] * 3
    # and each scenario's own analysis settings: 2000 steps in 2048- or 512-sample segments
    with pytest.raises(InputError, match=r"analysis\.nperseg"):
        coherence(study)
    study_ok = run_scenarios([a.model_copy(update={"analysis": b.analysis}), b])
    soft, hard = coherence(study_ok)
    assert soft.n_averages == hard.n_averages == (2001 - 256) // 256
    with pytest.raises(InputError, match="name"):
        run_scenarios([a, a])


@pytest.mark.slow
def test_coherence_command(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(
        'name = "em-short"\n[powertrain]\nkind = "em"\n[solver]\nsteps = 4000\n'
        "[analysis]\nnperseg = 512\n",
        encoding="utf-8",
    )
    out = tmp_path / "c"
    code, stdout, err = run_cli(["coherence", scen, "--out", out], monkeypatch, capsys)
    assert code == 0, err
    assert "n_d" in stdout
    rows = read_csv(out / "coherence.csv")
    assert {r["scenario"] for r in rows} == {"em-short"}
    # (4001 − 256) // 256 = 14 Welch averages
    assert {r["n_averages"] for r in rows} == {"14"}
    names = {p.name for p in out.iterdir()}
    assert {"partial_mount_em-short.png", "input_coherence.png", "multiple_em-short.png"} <= names
    bad = tmp_path / "b.toml"
    bad.write_text("[solver]\nsteps = 100\n", encoding="utf-8")  # nperseg 2048 > 101 samples
    code, _, err = run_cli(["coherence", bad, "--out", tmp_path / "e"], monkeypatch, capsys)
    assert code == 2 and "analysis.nperseg" in err and len(err.strip().splitlines()) == 1
    bad.write_text(
        '[solver]\nsteps = 4000\n[analysis]\ninput_order = ["force", "force"]\n', encoding="utf-8"
    )
    code, _, err = run_cli(["coherence", bad, "--out", tmp_path / "f"], monkeypatch, capsys)
    assert code == 2 and "analysis.input_order" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "e").exists() and not (tmp_path / "f").exists()


def test_two_scenarios_study_refuses_different_grids():
    a, b = _short(paper_scenario("ice"), name="a"), _short(paper_scenario("ice"), 1000, name="b")
    with pytest.raises(InputError, match="solver"):
        run_scenarios([a, b])


def test_a_command_collects_garbage_in_larger_batches_and_gives_the_caller_its_own(
    monkeypatch, capsys
):
    import gc

    from ridetherm import cli

    seen = []
    monkeypatch.setattr(cli, "_run", lambda: seen.append(gc.get_threshold()))
    before = gc.get_threshold()
    try:
        gc.set_threshold(700, 10, 10)
        code, _, _ = run_cli(["--version"], monkeypatch, capsys)
        assert code == 0
        assert seen == [(cli.GC_THRESHOLD, 10, 10)]
        assert gc.get_threshold() == (700, 10, 10)  # the caller's, back
    finally:
        gc.set_threshold(*before)
