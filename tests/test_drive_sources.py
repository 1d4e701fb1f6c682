"""The drive's heat by source: road, the drive unit's torque reaction, the powertrain's orders.

Superposition holds exactly for a linear car in the form the parallelogram identity gives it:
road and orders are independent inputs of one linear system, so the response to ``road ±
orders`` is the sum or difference of the responses to each, and the heat, a quadratic form of
the responses, satisfies ``P(r + o) + P(r − o) = 2 (P(r) + P(o))`` for any excitation, any
window and from rest. The cross term ``P(r + o) − P(r) − P(o)`` — the split's residual — is
``(P(r + o) − P(r − o)) / 2``; it averages out over a long run but is not zero in a short one.
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ridetherm.excitation.harmonic import HarmonicSeries
from ridetherm.io.scenario import parse_scenario
from ridetherm.model.laws import PolynomialDamper, PolynomialSpring
from ridetherm.solve.engine import Case
from ridetherm.studies.drive import (
    drive_dataset,
    drive_quasi_steady,
    mean_heat,
    operating_cases,
    setup_drive,
    shaft_rpm,
    vehicle_at,
)
from ridetherm.studies.drive.heatmap import _speed_nodes
from ridetherm.studies.drive.torque import reaction_heat

pytestmark = pytest.mark.slow

#: A short accelerating drive: from rest to 60 km/h in 20 s, held 20 s (so the unit reacts
#: a torque that changes, and the engine changes gear).
CYCLE = "time_s,speed_kmh\n" + "\n".join(f"{t},{min(3.0 * t, 60.0):g}" for t in range(0, 41))


def _scenario(path: str, tmp_path, **powertrain):
    d = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    f = tmp_path / "cycle.csv"
    f.write_text(CYCLE, encoding="utf-8")
    d["drive"] = {"cycle": str(f), "map": {"window": 2.0, "speed_step": 10.0}}
    d["powertrain"].update(powertrain)
    return parse_scenario(d)


def _trapezoid(P: np.ndarray, t: np.ndarray) -> np.ndarray:
    return (0.5 * (P[1:] + P[:-1]) * np.diff(t)[:, None]).sum(axis=0)


def test_superposition_of_road_and_orders_holds_exactly_for_a_linear_car():
    # the paper's three-mass car with its engine's inertia force, on an ISO road, its
    # elements linear (Table 2's linear terms; its cubic springs and quadratic dampers
    # would break superposition)
    d = tomllib.loads(Path("scenarios/paper-ice.toml").read_text(encoding="utf-8"))
    d["road"] = {"kind": "iso8608", "seed": 3}
    d["drive"] = {"cycle": "constant", "speed": 20, "duration": 60, "map": {"window": 4.0}}
    m = setup_drive(parse_scenario(d))
    speeds, _, _, rpm = _speed_nodes(m)
    v, n = speeds[1:], rpm[1:]  # the road speeds (standstill has no road)
    cl = np.zeros(v.size, dtype=np.int64)
    rt = 7.0 * np.arange(v.size)
    veh = vehicle_at(m, 35.0)
    veh = replace(
        veh,
        elements=tuple(
            replace(
                e,
                spring=PolynomialSpring((e.spring.coefficients[0],)),
                damper=PolynomialDamper((e.damper.coefficients[0],)),
            )
            for e in veh.elements
        ),
    )

    def heat(source=None, cases=None):
        cases = cases or operating_cases(m, veh, v, cl, rpm=n, road_time=rt, source=source)
        return mean_heat(m, cases)

    whole, road, orders = heat(), heat("road"), heat("orders")
    flipped = [
        Case(
            c.vehicle,
            c.roads,
            tuple(HarmonicSeries(f.frequencies, -f.amplitudes, f.phases) for f in c.forces),
        )
        for c in operating_cases(m, veh, v, cl, rpm=n, road_time=rt)
    ]
    minus = heat(cases=flipped)
    assert np.all(orders[:, -1] > 1e-3 * whole[:, -1])  # the mount: orders are there
    np.testing.assert_allclose(whole + minus, 2 * (road + orders), rtol=1e-9)
    # the residual is the cross term; it is small against the whole, not zero
    residual = whole - road - orders
    np.testing.assert_allclose(residual, 0.5 * (whole - minus), rtol=1e-6, atol=1e-12)
    assert np.all(np.abs(residual) < 0.05 * whole)


def test_the_drive_splits_each_elements_heat_into_parts_that_add_up(tmp_path):
    m = setup_drive(_scenario("scenarios/realistic-full-ice.toml", tmp_path), base=tmp_path)
    r = drive_quasi_steady(m, by_source=True)
    by, t = r.source_heat, r.time
    rows = {row["element"]: row for row in r.summary_rows()}
    # the torque reaction is its quasi-static value along the cycle, apart from the map's
    Q = _trapezoid(reaction_heat(m, t)[:, list(m.thermal)], t)
    np.testing.assert_array_equal(r.reaction_heat, Q)
    # road, torque, orders and the residual add up to the drive's vibration heat
    whole = _trapezoid(r.vibration_power, t)
    np.testing.assert_allclose(by.sum(axis=0) + r.reaction_heat, whole, rtol=1e-12)
    # ... which is the heat the thermal network took in, linear between the samples
    np.testing.assert_allclose(whole, r.vibration_heat[-1], rtol=1e-3)
    for j, name in enumerate(r.names):
        row = rows[name]
        assert row["road_heat_J"] == by[0, j] and row["source_residual_J"] == by[2, j]
        assert row["road_heat_J"] > 0
        if name.startswith("mount"):
            # an accelerating car: torque reaction and engine orders both heat the mounts
            assert row["torque_reaction_heat_J"] > 0 and row["powertrain_orders_heat_J"] > 0
        if name.startswith("tyre"):  # the engine's orders hardly reach a tyre
            assert row["powertrain_orders_heat_J"] < 1e-3 * row["road_heat_J"]
    assert any("heat by source" in note for note in r.notes)
    ds = drive_dataset(r)
    np.testing.assert_array_equal(
        ds["heat_by_source_J"].sel(source="torque reaction").values, r.reaction_heat
    )
    np.testing.assert_array_equal(
        ds["heat_by_source_J"].sel(source="powertrain orders").values, by[1]
    )


def test_without_orders_the_road_is_the_whole_and_nothing_is_left(tmp_path):
    s = _scenario(
        "scenarios/realistic-full-ice.toml",
        tmp_path,
        reciprocating_mass=0.0,
        gas_torque_ratio=0.0,
    )
    m = setup_drive(s, base=tmp_path)
    r = drive_quasi_steady(m, by_source=True)
    by = r.source_heat
    assert np.all(by[1] == 0.0)  # no orders: no heat from them, exactly
    assert np.all(by[2] == 0.0)  # the road's runs are the whole runs: no residual
    np.testing.assert_allclose(
        by[0] + r.reaction_heat, _trapezoid(r.vibration_power, r.time), rtol=1e-12
    )
    assert np.all(r.reaction_heat[[i for i, k in enumerate(r.kinds) if k == "mount"]] > 0)


def test_without_the_split_the_summary_leaves_its_columns_empty(tmp_path):
    m = setup_drive(_scenario("scenarios/realistic-full-ice.toml", tmp_path), base=tmp_path)
    r = drive_quasi_steady(m)
    assert r.source_heat is None
    row = r.summary_rows()[0]
    assert row["road_heat_J"] == "" and row["powertrain_orders_heat_J"] == ""
    assert np.all(shaft_rpm(m, np.array([0.0])) > 0)  # the engine idles at standstill


def test_ridetherm_drive_prints_and_writes_the_split(tmp_path):
    import csv

    from typer.testing import CliRunner

    from ridetherm.cli import app
    from ridetherm.io.scenario import dump_scenario

    s = _scenario("scenarios/realistic-full-ice.toml", tmp_path)
    f = tmp_path / "ice.toml"
    f.write_text(dump_scenario(s), encoding="utf-8")
    out = tmp_path / "out"
    res = CliRunner().invoke(
        app, ["drive", str(f), "--no-plots", "--out", str(out)], env={"COLUMNS": "200"}
    )
    assert res.exit_code == 0, res.output
    assert "vibration heat by source [kJ]" in res.output
    with open(out / "summary.csv", encoding="utf-8", newline="") as fh:
        rows = {r["element"]: r for r in csv.DictReader(fh)}
    m = rows["mount_1"]
    parts = ("road_heat_J", "torque_reaction_heat_J", "powertrain_orders_heat_J")
    total = sum(float(m[k]) for k in parts) + float(m["source_residual_J"])
    assert total == pytest.approx(float(m["vibration_heat_J"]), rel=1e-3)
    assert all(float(m[k]) > 0 for k in parts)


@pytest.mark.parametrize("source", ["road", "orders"])
def test_a_source_maps_chunk_on_a_worker_is_the_one_batch_map(source):
    from ridetherm.studies.drive.heatmap import (
        _map_chunk,
        _map_columns,
        _points,
        _road_times,
        map_plan,
    )

    d = tomllib.loads(Path("scenarios/realistic-full-ice.toml").read_text(encoding="utf-8"))
    d["drive"] = {"cycle": "constant", "speed": 20, "duration": 60, "map": {"window": 2.0}}
    m = setup_drive(parse_scenario(d))
    speeds, _, _, rpm = _speed_nodes(m)
    T = np.array([20.0, 40.0])
    batch, _ = _map_columns(m, speeds, rpm, T, None, None, source=source)
    keys, where = _points(m, speeds, rpm)
    rt = _road_times(m, len(keys))
    rows = [[t, c, v, n, r] for t in T for (c, v, n), r in zip(keys, rt, strict=True)]
    plan = map_plan(m, np.array(rows), 64, source=source)
    chunk = _map_chunk(plan, 0, len(rows))["heat_W"].reshape(T.size, len(keys), -1)
    np.testing.assert_array_equal(chunk[:, where].transpose(1, 2, 0, 3), batch)
