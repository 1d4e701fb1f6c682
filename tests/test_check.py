"""``ridetherm check``: a scenario validated and described, nothing written; the vehicle
overview it prints (static loads that carry the weight, the front axle's share from the
moment balance) and the warnings on values that look like a unit slip."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from clihelp import run_cli
from ridetherm.cli.check import zeta_text
from ridetherm.io.scenario import load_scenario, paper_scenario, parse_scenario
from ridetherm.model.statics import STANDARD_GRAVITY
from ridetherm.studies.build import build
from ridetherm.studies.overview import vehicle_overview
from ridetherm.studies.plausible import input_warnings, mode_warnings

HERE = Path(__file__).resolve().parent
EV = HERE / "scenarios" / "my-compact-ev.toml"


def variant(tmp_path: Path, old: str, new: str, name: str) -> Path:
    text = EV.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_check_of_a_valid_scenario_describes_it_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    before = listing(tmp_path)
    code, out, err = run_cli(["check", EV], monkeypatch, capsys)
    assert code == 0, err
    assert listing(tmp_path) == before  # no output folder, no file
    assert out.startswith("valid: my-compact-ev")
    for part in ("masses and inertias", "geometry", "static loads", "modes at rest", "pre-check"):
        assert part in out
    assert "nothing written" in out
    assert err == ""  # no warnings for a plausible car


def test_overview_loads_carry_the_weight_and_share_it_by_the_moment_balance():
    s = load_scenario(EV)
    ov = vehicle_overview(s, build(s)[0])
    v = s.vehicle
    masses = v.body_mass + v.powertrain.mass + 2 * (v.front.unsprung + v.rear.unsprung)
    assert ov.total_mass == pytest.approx(masses, rel=1e-12)
    tyres = [x for _, k, x in ov.static_load if k == "tyre"]
    assert sum(tyres) == pytest.approx(STANDARD_GRAVITY * masses, rel=1e-9)
    # front axle: the body by its lever b/(a + b), the drive unit at x behind the centre of
    # gravity, and the front wheels themselves
    x_pt = -v.powertrain.mounts[0].x
    front = (
        v.body_mass * v.b / (v.a + v.b)
        + v.powertrain.mass * (v.b - x_pt) / (v.a + v.b)
        + 2 * v.front.unsprung
    )
    assert ov.front_share == pytest.approx(front / masses, rel=1e-9)
    wheelbase = dict((n, x) for n, x, _ in ov.geometry)["wheelbase (derived)"]
    assert wheelbase == pytest.approx(v.a + v.b, rel=1e-12)
    # a linear car: the operating point is the state at rest
    rest = [m.f_n for m in ov.modes if m.state == "at rest"]
    op = [m.f_n for m in ov.modes if m.state == "operating point"]
    np.testing.assert_allclose(op, rest, rtol=1e-9)
    assert [m.dominant for m in ov.body_modes()] == ["body", "pitch", "roll", "powertrain"]


def test_a_chain_carries_its_whole_weight_on_its_one_tyre():
    s = paper_scenario("ice")
    ov = vehicle_overview(s, build(s)[0])
    tyre = dict((n, x) for n, _, x in ov.static_load)["tyre"]
    assert tyre == pytest.approx(STANDARD_GRAVITY * (80 + 1600 + 375), rel=1e-12)
    assert ov.front_share is None and ov.geometry == ()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('road_class = "C"', 'road_class = "Q"', "road.road_class"),
        ('dt = "0.5 ms"', 'dt = "40 ms"', "road.f_max"),  # the record's Nyquist frequency
        ('suspension = { spring = ["30 kN/m"]', 'suspension = { spring = ["0 kN/m"]', "vehicle"),
    ],
    ids=["unknown-class", "step-too-coarse", "no-spring"],
)
def test_check_refuses_a_faulty_scenario_in_one_line_and_writes_nothing(
    old, new, field, tmp_path, monkeypatch, capsys
):
    path = variant(tmp_path, old, new, "faulty")
    monkeypatch.chdir(tmp_path)
    before = listing(tmp_path)
    code, out, err = run_cli(["check", path], monkeypatch, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ridetherm: error: "), err
    assert field in lines[0]
    assert "valid:" not in out
    assert listing(tmp_path) == before


def test_a_bare_speed_meant_in_km_h_is_warned_with_the_fix(tmp_path, monkeypatch, capsys):
    path = variant(tmp_path, 'speed = "100 km/h"', "speed = 100", "slip")
    code, _, err = run_cli(["check", path], monkeypatch, capsys)
    assert code == 0  # a warning, not a refusal
    (line,) = [x for x in err.splitlines() if x.startswith("ridetherm: warning: road.speed")]
    assert "100 m/s (360 km/h)" in line and 'write speed = "100 km/h"' in line
    # the motor speed that fits 100 km/h is now far too slow for the wheel at 360 km/h
    assert any("powertrain.rpm" in x and "times the wheel" in x for x in err.splitlines())


def test_a_bare_spring_meant_in_kn_m_shows_in_the_body_modes():
    s = load_scenario(EV)
    data = s.model_dump(mode="python", exclude_unset=True)
    for axle in ("front", "rear"):
        data["vehicle"][axle]["suspension"]["spring"] = [28.0]  # meant as kN/m
    slip = parse_scenario(data)
    ov = vehicle_overview(slip, build(slip)[0])
    wheels = [n for n, k, _, _ in ov.inertias if k == "wheel"]
    found = mode_warnings(ov.modes, wheels)
    assert found and all("outside the 0.5–3 Hz" in w for w in found)
    assert mode_warnings(vehicle_overview(s, build(s)[0]).modes, wheels) == []
    assert input_warnings(s, build(s)[0].vehicle) == []


def test_damping_ratios_never_print_as_minus_zero():
    assert zeta_text(-1e-6) == "0.000"
    assert zeta_text(0.2374) == "0.237"


def test_check_imports_no_plotting_no_datasets_no_kernel_compiler():
    import subprocess
    import sys

    from hang import HANG

    code = (
        "import sys; from ridetherm import cli; sys.argv = ['ridetherm', 'check', "
        f"{str(EV)!r}]\n"
        "try:\n    cli.main()\nexcept SystemExit as e:\n    assert not e.code\n"
        "heavy = [m for m in ('matplotlib', 'xarray', 'numba', 'scipy.signal', 'jinja2', "
        "'netCDF4', 'h5netcdf') if m in sys.modules]\n"
        "print('HEAVY', heavy)"
    )
    env = {**os.environ, "COLUMNS": "200"}
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG, env=env
    )
    assert r.returncode == 0, r.stderr
    assert "HEAVY []" in r.stdout


def test_the_overview_takes_the_pre_checks_operating_point_as_its_own():
    """``check`` linearises once: the pre-check's equivalent vehicle gives the same modes at
    the operating point as the overview's own linearisation (a car with table dampers and
    stops, whose operating point differs from rest)."""
    from ridetherm.solve.stability import precheck

    s = load_scenario(HERE.parent / "scenarios" / "realistic-full-ev.toml")
    case, solver = build(s)
    shared = vehicle_overview(s, case, operating=precheck(case, solver).equivalent)
    own = vehicle_overview(s, case)
    assert shared == own
    rest = [m.zeta for m in own.modes if m.state == "at rest"]
    op = [m.zeta for m in own.modes if m.state == "operating point"]
    assert not np.allclose(op, rest, rtol=1e-3)  # the linearisation did change the modes


def test_a_unit_slip_is_said_before_the_step_it_makes_unstable(tmp_path, monkeypatch, capsys):
    """``speed = 100`` meant as km/h runs the car at 360 km/h, where its stops make the step
    unstable: the refusal (exit 2, the step) comes after the warning that names the slip."""
    text = (HERE.parent / "scenarios" / "realistic-full-ev.toml").read_text(encoding="utf-8")
    assert 'speed = "26.8 m/s"' in text
    path = tmp_path / "slip.toml"
    path.write_text(text.replace('speed = "26.8 m/s"', "speed = 100", 1), encoding="utf-8")
    code, _, err = run_cli(["check", path], monkeypatch, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert lines[-1].startswith("ridetherm: error: solver.dt")
    slip = [i for i, x in enumerate(lines) if "road.speed = 100 m/s (360 km/h)" in x]
    assert slip and slip[0] < len(lines) - 1 and 'speed = "100 km/h"' in lines[slip[0]]
