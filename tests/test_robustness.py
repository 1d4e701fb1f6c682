"""Bad input, fuzzing of the scenario loader, round trips, crash safety, long runs (issue 6)."""

from __future__ import annotations

import math
import os
import sys
import tomllib
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clihelp import run_cli
from ridetherm import cli
from ridetherm.errors import InputError
from ridetherm.output import write_atomic
from ridetherm.scenario import Scenario, build, dump_scenario, paper_scenario, parse_scenario
from ridetherm.simulate import Solver, simulate
from ridetherm.stability import precheck

ROOT = Path(__file__).resolve().parents[1]
FUZZ = int(os.environ.get("RIDETHERM_FUZZ_EXAMPLES", "150"))  # raise for a deeper search


CHAIN2 = """[vehicle]
kind = "chain"
masses = [40.0, 400.0]
[[vehicle.elements]]
name = "tyre"
spring = [2e5]
damper = [{d1}]
{more}
[powertrain]
kind = "none"
"""

#: (scenario text, field the one-line message must name)
BAD_FILES = [
    ("[vehicle]\nm1 = 0.0\n", "vehicle.m1"),
    ("[vehicle]\nm2 = -1600.0\n", "vehicle.m2"),
    ('[vehicle]\nm3 = "375 mm"\n', "m3"),
    ('[vehicle]\nm1 = "heavy"\n', "m1"),
    ("[vehicle]\nx8 = nan\n", "vehicle.x8"),
    ("[vehicle]\nx1 = inf\n", "vehicle.x1"),
    ("[vehicle]\nx9 = -1.0\n", "vehicle.x9"),
    ('[vehicle]\nforce_law = "typo"\n', "vehicle.force_law"),
    ('[vehicle]\nkind = "truck"\n', "vehicle.kind"),
    ("colour = 1\n", "colour"),
    ("[road]\nspeeed = 20.0\n", "road.speeed"),
    ("[road]\nspeed = 0.0\n", "road.speed"),
    ("[road]\nf_max = 800.0\n", "road.f_max"),
    ("[road]\nharmonics = 0\n", "road.harmonics"),
    ('[road]\nspacing = "cubic"\n', "road.spacing"),
    ("[road]\nseed = -1\n", "road.seed"),
    ("[road]\nf_min = 0.0\n", "road.f_min"),
    ("[road]\nf_min = 100.0\nf_max = 50.0\n", "road.f_max"),
    (
        '[road]\nkind = "table"\nfrequencies = [1.0, 2.0]\n'
        "amplitudes = [0.001]\nphases = [0.0, 0.0]\n",
        "road.amplitudes",
    ),
    (
        '[road]\nkind = "table"\nfrequencies = [-1.0]\namplitudes = [0.001]\nphases = [0.0]\n',
        "road.frequencies[0]",
    ),
    ("[powertrain]\nrpm = 0.0\n", "powertrain.rpm"),
    ("[powertrain]\nrod_ratio = 1.5\n", "powertrain.rod_ratio"),
    ('[powertrain]\nkind = "diesel"\n', "powertrain.kind"),
    ('[powertrain]\nkind = "em"\npoles = 7\n', "powertrain.poles"),
    ('[powertrain]\nkind = "em"\neps = [0.01, -0.01]\n', "powertrain.eps[1]"),
    ('[powertrain]\nkind = "em"\norder_basis = "electromagnetic"\n', "powertrain.rpm"),
    ('[powertrain]\nkind = "em"\nphases = [0.0]\n', "powertrain.phases"),
    ("[solver]\ndt = 0.0\n", "solver.dt"),
    ("[solver]\ndt = -1e-3\n", "solver.dt"),
    ('[solver]\ndt = "1 kg"\n', "dt"),
    ("[solver]\nsteps = 0\n", "solver.steps"),
    ("[solver]\nsteps = 1.5\n", "solver.steps"),
    ("[solver]\nsubsteps = 0\n", "solver.substeps"),
    (CHAIN2.format(d1="8e3", more=""), "vehicle.elements"),
    (
        CHAIN2.format(
            d1="-8e3", more='[[vehicle.elements]]\nname = "s"\nspring = [1e4]\ndamper = [1e3]\n'
        ),
        "vehicle.elements[0].damper[0]",
    ),
    ("[solver\ndt = 1\n", "SCENARIO"),
    ('name = "../escaped"\n', "name"),
    ('name = "a/b"\n', "name"),
    (
        CHAIN2.format(
            d1="8e3", more='[[vehicle.elements]]\nname = "tyre"\nspring = [1e4]\ndamper = [1e3]\n'
        ),
        "vehicle.elements.name",
    ),
    (
        CHAIN2.format(
            d1="8e3", more='[[vehicle.elements]]\nname = "s"\nspring = [1e4]\ndamper = [1e3]\n'
        ).replace("masses = [40.0, 400.0]", 'masses = [40.0, 400.0]\nmass_names = ["a", "b", "c"]'),
        "vehicle.mass_names",
    ),
    (
        CHAIN2.format(
            d1="8e3", more='[[vehicle.elements]]\nname = "s,t"\nspring = [1e4]\ndamper = [1e3]\n'
        ),
        "vehicle.elements[1].name",
    ),
]


@pytest.mark.parametrize(("text", "field"), BAD_FILES)
def test_bad_scenario_files(text, field, tmp_path, monkeypatch, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text(text, encoding="utf-8")
    code, _, err = run_cli(["run", scen, "--out", tmp_path / "o"], monkeypatch, capsys)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and field in lines[0], err
    assert "Traceback" not in err
    assert not (tmp_path / "o" / "summary.csv").exists()


def test_bad_flags(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "ok.toml"
    scen.write_text("[solver]\nsteps = 100\n[road]\nharmonics = 3\n")
    afile = tmp_path / "afile"
    afile.write_text("x")
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "summary.csv").write_text("precious")
    cases = [
        (["run", scen, "--bogus"], "--bogus"),
        (["run", scen, "--out", afile], "--out"),
        (["run", scen, "--out", taken], "--overwrite"),
        (["run"], "SCENARIO"),
        (["run", tmp_path / "missing.toml"], "SCENARIO"),
        (["frobnicate"], "frobnicate"),
        (["paper", "--out", afile], "--out"),
    ]
    for args, field in cases:
        code, _, err = run_cli(args, monkeypatch, capsys)
        assert code == 2, (args, err)
        assert len(err.strip().splitlines()) == 1 and field.lower() in err.lower(), (args, err)
    assert (taken / "summary.csv").read_text() == "precious"


def test_range_errors_carry_unit_and_default_source(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text("[vehicle]\nm1 = 0.0\n")
    code, _, err = run_cli(["run", scen, "--out", tmp_path / "o"], monkeypatch, capsys)
    assert code == 2
    assert ">= 0.001 kg" in err and "the default is 80 kg (paper Table 1 (ICE))" in err


def test_debug_shows_traceback(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "bad.toml"
    scen.write_text("[vehicle]\nm1 = 0.0\n")
    monkeypatch.setattr(sys, "argv", ["ridetherm", "--debug", "run", str(scen)])
    with pytest.raises(SystemExit) as e:
        cli.main()
    assert e.value.code == 2
    assert "Traceback" in capsys.readouterr().err


# --- fuzzing ----------------------------------------------------------------------------------

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["80 kg", "1 ms", "72 km/h", "1 kg", "paper", "ice", "em", "table", "-1"]),
)
values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(
    st.text(max_size=8), c, max_size=4), max_leaves=12)  # fmt: skip
KEYS = {
    "vehicle": ["kind", "m1", "m2", "m3", "x1", "x8", "x10", "force_law", "masses", "elements"],
    "road": ["kind", "speed", "A0", "B0", "harmonics", "f_min", "f_max", "spacing", "seed",
             "frequencies", "amplitudes", "phases", "road_class"],
    "powertrain": ["kind", "rpm", "power", "k_r", "eps", "poles", "order_basis", "rod_ratio"],
    "solver": ["dt", "steps", "substeps", "max_rate"],
    "analysis": ["nperseg", "noverlap", "window", "input_order"],
}  # fmt: skip


@st.composite
def scenario_dicts(draw):
    d = {}
    for sec, keys in KEYS.items():
        if draw(st.booleans()):
            chosen = draw(st.lists(st.sampled_from(keys), max_size=3, unique=True))
            d[sec] = {k: draw(values) for k in chosen}
            if draw(st.booleans()):
                d[sec][draw(st.text(max_size=6))] = draw(scalars)
        elif draw(st.integers(0, 9)) == 0:
            d[sec] = draw(values)
    # keep runs short so that the valid ones can be built quickly
    d.setdefault("solver", {})
    if isinstance(d["solver"], dict):
        d["solver"]["steps"] = 50
    return d


@settings(max_examples=2 * FUZZ, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_dicts())
def test_fuzz_scenario_loader_raises_only_input_error(data):
    try:
        s = parse_scenario(data)
        case, solver = build(s)
        precheck(case, solver, unsafe=True)
    except InputError as e:
        assert str(e) and "\n" not in str(e)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=200) | st.text(max_size=200))
def test_fuzz_toml_text(tmp_path_factory, blob):
    from ridetherm.scenario import load_scenario

    p = tmp_path_factory.mktemp("f") / "s.toml"
    p.write_bytes(blob if isinstance(blob, bytes) else blob.encode("utf-8", "surrogatepass"))
    try:
        load_scenario(p)
    except InputError:
        pass


finite = st.floats(min_value=1e-3, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=100, deadline=None)
@given(m1=finite, x8=finite, speed=st.floats(0.1, 1e3), seed=st.integers(0, 2**63),
       rpm=st.floats(1e-3, 1e5),
       pt=st.sampled_from(["ice", "em", "none"]), law=st.sampled_from(["corrected", "as-printed"]),
       dt=st.floats(1e-6, 1e-2), sub=st.integers(1, 50))  # fmt: skip
def test_round_trip_exact(m1, x8, speed, seed, rpm, pt, law, dt, sub):
    pt_d = {"kind": pt} if pt == "none" else {"kind": pt, "rpm": rpm}
    s = parse_scenario({"vehicle": {"m1": m1, "x8": x8, "force_law": law},
                        "road": {"speed": speed, "seed": seed}, "powertrain": pt_d,
                        "solver": {"dt": dt, "substeps": sub}})  # fmt: skip
    back = parse_scenario(tomllib.loads(dump_scenario(s)))
    assert back == s
    assert dump_scenario(back) == dump_scenario(s)


def test_round_trip_of_shipped_scenarios():
    from ridetherm.scenario import load_scenario

    for p in sorted((ROOT / "scenarios").glob("*.toml")):
        s = load_scenario(p)
        assert parse_scenario(tomllib.loads(dump_scenario(s))) == s, p.name


def test_units_are_converted_at_the_boundary():
    s = parse_scenario({"vehicle": {"m1": "80 kg", "m2": "1.6 t"}, "solver": {"dt": "1 ms"},
                        "road": {"speed": "72 km/h"}})  # fmt: skip
    assert (s.vehicle.m1, s.vehicle.m2, s.solver.dt) == (80.0, 1600.0, 0.001)
    assert s.road.speed == pytest.approx(20.0, rel=1e-15)
    assert isinstance(s, Scenario)


# --- crash safety -----------------------------------------------------------------------------


def test_crash_mid_write_leaves_previous_file_intact(tmp_path, monkeypatch):
    target = tmp_path / "table3.csv"
    target.write_text("old results\n")

    def boom(fd):
        raise OSError("disk pulled out")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError, match="disk pulled"):
        write_atomic(target, "new results\n" * 1000)
    assert target.read_text() == "old results\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table3.csv"]  # no temp file left


def test_crash_during_paper_overwrite_keeps_old_table(tmp_path, monkeypatch, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "table3.csv").write_text("old")
    real_replace = os.replace

    def replace_fails_for_table(src, dst):
        if str(dst).endswith("table3.csv"):
            raise OSError("crash while replacing")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace_fails_for_table)
    code, _, _err = run_cli(["paper", "--out", out, "--overwrite", "--no-plots"], monkeypatch,
                           capsys)  # fmt: skip
    assert code != 0
    assert (out / "table3.csv").read_text() == "old"
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


# --- long runs --------------------------------------------------------------------------------


def test_million_steps_bounded_memory_and_exact_time_grid():
    case, _ = build(paper_scenario("ice"))
    sv = Solver(dt=1e-3, steps=1_000_000)
    simulate(case, Solver(steps=10), store=False)  # compile outside the measurement
    tracemalloc.start()
    r = simulate(case, sv, store=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert r.success.all() and np.all(np.isfinite(r.rms))
    # nothing stored: one time chunk of excitation (3 × 32 769 doubles) plus small arrays
    assert peak < 20e6, peak
    t = sv.time()
    k = np.arange(sv.steps + 1)
    assert np.array_equal(t, k * 1e-3) and t[-1] == 1000.0
    # P >= 0, so mean <= RMS (Cauchy-Schwarz) with equality only for constant power
    assert np.all((0 < r.mean) & (r.mean < r.rms))


def test_stored_run_memory_is_what_is_stored_and_excitation_has_no_drift():
    case, _ = build(paper_scenario("em"))
    sv = Solver(dt=1e-3, steps=200_000)
    tracemalloc.start()
    r = simulate(case, sv, store=True)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    stored = sum(a.nbytes for a in (r.q, r.v, r.power, r.q0, r.q0_dot, r.f_in, r.t))
    assert peak < 2.0 * stored + 20e6, (peak, stored)
    # excitation at t_k = k dt deep into the record equals the direct sum at k·dt
    k = np.array([0, 16_384, 16_385, 199_999, 200_000])
    x, _ = case.road(k * 1e-3)
    w = 2 * np.pi * case.road.frequencies
    tol = 2 * np.finfo(float).eps * np.sum(case.road.amplitudes * (w * 200.0 + np.pi))
    np.testing.assert_allclose(r.q0[0, k], x, rtol=0, atol=tol)


NUMERIC_FIELDS = [
    ("vehicle", "m1"), ("vehicle", "m2"), ("vehicle", "m3"), ("vehicle", "x1"),
    ("vehicle", "x3"), ("vehicle", "x5"), ("vehicle", "x8"), ("vehicle", "x10"),
    ("vehicle", "x12"), ("road", "speed"), ("road", "A0"), ("road", "B0"), ("road", "f_min"),
    ("road", "f_max"), ("powertrain", "rpm"), ("powertrain", "crank_radius"),
    ("powertrain", "rod_ratio"), ("solver", "dt"), ("solver", "max_rate"),
]  # fmt: skip
extreme = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1.0, 5e-324, 1.7976931348623157e308]),
)


@settings(max_examples=FUZZ, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(NUMERIC_FIELDS), extreme), min_size=1, max_size=3))
def test_fuzz_extreme_values_end_to_end(changes):
    """Extreme numbers give an InputError or a run that is finite or marked failed."""
    data: dict = {"solver": {"steps": 40}, "road": {"harmonics": 5}}
    for (sec, key), val in changes:
        data.setdefault(sec, {})[key] = val
    try:
        case, solver = build(parse_scenario(data))
        precheck(case, solver, unsafe=True)
        r = simulate(case, solver, store=False)
    except InputError as e:
        assert "\n" not in str(e)
        return
    if r.success[0]:
        assert np.all(np.isfinite(r.rms)) and np.all(np.isfinite(r.energy))
    else:
        assert "diverged at t = " in r.messages[0]


def test_batch_marks_only_the_failed_run_and_keeps_the_rest():
    solver = {"dt": 0.005, "steps": 400}
    good, sv = build(parse_scenario({"road": {"f_max": 90.0}, "solver": solver}))
    bad, _ = build(parse_scenario({"road": {"f_max": 90.0, "A0": 0.2}, "solver": solver}))
    alone = simulate(good, sv)
    assert alone.success.all()
    both = simulate([bad, good], sv)
    assert list(both.success) == [False, True]
    assert "run 0 diverged at t = " in both.messages[0] and "'tyre'" in both.messages[0]
    assert both.messages[1] == "ok" and math.isnan(both.fail_time[1])
    assert np.array_equal(both.rms[1], alone.rms[0])
    assert np.array_equal(both.power[1], alone.power[0])
    assert 0 < both.fail_time[0] < sv.duration


def test_batch_commands_precheck_and_unsafe(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "coarse.toml"
    scen.write_text("[road]\nf_max = 45.0\n[solver]\ndt = 0.01\nsteps = 100\n")
    for args in (["montecarlo", scen, "--runs", "4"],
                 ["sweep", scen, "--vary", "vehicle.x9=1000:7000:3"]):  # fmt: skip
        code, _, err = run_cli([*args, "--out", tmp_path / args[0]], monkeypatch, capsys)
        assert code == 2 and "solver.dt" in err and "--unsafe" in err, err
        assert len(err.strip().splitlines()) == 1
        code, _, err = run_cli([*args, "--out", tmp_path / args[0], "--unsafe", "--no-plots"],
                               monkeypatch, capsys)  # fmt: skip
        # forced, it runs and warns; the Monte Carlo reference road really diverges (exit 1),
        # the sweep keeps the designs that survive and marks the others
        if args[0] == "montecarlo":
            assert code == 1 and "diverged at t = " in err, err
        else:
            assert "--unsafe: internal step 10 ms exceeds the RK4 stability limit" in err
            assert code == 0 and (tmp_path / "sweep" / "sweep.nc").exists(), err
    code, _, err = run_cli(["sweep", scen, "--vary", "vehicle.m1=-1:2:3"], monkeypatch, capsys)
    assert code == 2 and "vehicle.m1" in err and ">= 0.001 kg" in err


def test_zero_damping_element_gives_zero_power_and_no_warning(tmp_path, monkeypatch, capsys):
    scen = tmp_path / "zd.toml"
    scen.write_text("[vehicle]\nx11 = 0.0\nx12 = 0.0\n[solver]\nsteps = 500\n")
    code, out, err = run_cli(["run", scen, "--out", tmp_path / "o"], monkeypatch, capsys)
    assert code == 0, err
    assert "RuntimeWarning" not in err and "nan" not in out.lower()
    rows = (tmp_path / "o" / "summary.csv").read_text().splitlines()
    mount = next(r for r in rows if ",mount," in r)
    assert mount.split(",")[2:5] == ["0.0", "0.0", "0.0"]


def test_written_files_are_readable_by_others(tmp_path):
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "new.csv", "a\n")
        assert (tmp_path / "new.csv").stat().st_mode & 0o777 == 0o644
        (tmp_path / "old.csv").write_text("x")
        os.chmod(tmp_path / "old.csv", 0o640)
        write_atomic(tmp_path / "old.csv", "y")
        assert (tmp_path / "old.csv").stat().st_mode & 0o777 == 0o640  # mode kept on replace
    finally:
        os.umask(old)


def test_paper_no_plots_writes_no_png(tmp_path, monkeypatch, capsys):
    code, _, err = run_cli(["paper", "--out", tmp_path / "p", "--no-plots"], monkeypatch, capsys)
    assert code == 0, err
    names = {p.name for p in (tmp_path / "p").iterdir()}
    assert "report.html" in names and not [n for n in names if n.endswith(".png")]
