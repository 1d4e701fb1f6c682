"""Batched engine, Monte Carlo and sweeps: equal to single runs, reproducible, failure-safe."""

from __future__ import annotations

import dataclasses
import itertools
import tracemalloc

import numpy as np
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

from ridetherm import batch, integrate
from ridetherm.batch import (
    monte_carlo,
    parse_vary,
    road_realisation,
    simulate_summaries,
    sweep,
    sweep_dataset,
)
from ridetherm.chain import Chain, DamperLaw, Element, SpringLaw
from ridetherm.errors import InputError
from ridetherm.excitation import HarmonicSeries, ice_force, paper_road
from ridetherm.integrate import KernelState, lane_layout, pack_lanes, rk4_lanes, rk4_numpy
from ridetherm.presets import MASSES, paper_chain
from ridetherm.scenario import build, paper_scenario
from ridetherm.simulate import Case, Solver, pack_cases, simulate

REL = 1e-12
STEPS = 1500  # 1.5 s: every element past its transient, sin(ωt) arguments small


def _short(s, steps=STEPS, **solver):
    return s.model_copy(update={"solver": s.solver.model_copy(update={"steps": steps, **solver})})


def _close(a, b, rel=REL):
    np.testing.assert_allclose(a, b, rtol=rel, atol=0)


def _same_summaries(fast, ref, rel=REL):
    np.testing.assert_array_equal(fast.success, ref.success)
    for name in ("rms", "energy", "mean", "work_in"):
        _close(getattr(fast, name)[ref.success], getattr(ref, name)[ref.success], rel)
    assert fast.messages == ref.messages


def test_vectorised_kernel_equals_numpy_reference():
    road = paper_road(speed=20.0, A0=2e-2, B0=4e-5, seed=3)
    cases = [
        Case(paper_chain(MASSES[k]), road, ice_force(rpm=r))
        for k, r in (("ice", 1500), ("em", 900))
    ]
    masses, spring, damper, forced, uniq, index = pack_cases(cases)
    h, N = 1e-3, 400
    exc = np.empty((3, len(uniq), 2 * N + 1))
    for e, u in enumerate(uniq):
        exc[0, e], exc[1, e] = u.road.sample(0.0, 0.5 * h, 2 * N + 1)
        exc[2, e] = u.force.sample(0.0, 0.5 * h, 2 * N + 1)[0]
    q, v, acc = rk4_numpy(masses, spring, damper, forced, tuple(exc), index, h, N, 1)
    st = KernelState.zeros(2, 3)
    cols = tuple(np.ascontiguousarray(a[index].T) for a in exc)  # one column per run
    rk4_lanes(pack_lanes(masses, spring, damper, forced), cols, h, N, 1, 0, (1.0, 1e3), 3, st)
    _close(st.y[:, :3], q[:, -1])
    _close(st.y[:, 3:], v[:, -1])
    _close(st.acc, acc)


def test_shared_excitation_batch_equals_single_runs():
    s = _short(paper_scenario("ice"))
    grid = [5e3, 7e3, 9e3]
    r = sweep(s, [("vehicle.x9", grid)])
    for i, x9 in enumerate(grid):
        sv = s.model_copy(update={"vehicle": s.vehicle.model_copy(update={"x9": x9})})
        one = simulate(*build(sv), store=False)
        _close(r.rms[i], one.rms[0])
        _close(r.energy[i], one.energy[0])
        _close(r.mean[i], one.mean[0])


@pytest.mark.parametrize("group", [None, 64])
def test_own_excitation_batch_equals_single_runs_and_simulate(group, monkeypatch):
    """Runs with their own road, in one group or two (which share their chunk bases), over
    several time chunks."""
    s = _short(paper_scenario("em"))
    case, solver = build(s)
    solver = dataclasses.replace(solver, chunk=600)  # three time chunks, partial blocks
    kids = np.random.SeedSequence(11).spawn(70)  # more than one lane group, a partial one
    cases = [Case(case.chain, road_realisation(s, c), case.force) for c in kids]
    if group:
        monkeypatch.setattr(batch, "GROUP_OWN", group)
    fast = simulate_summaries(cases, solver)
    _same_summaries(fast, simulate(cases, solver, store=False))
    for b in (0, 69):
        one = simulate(cases[b], solver, store=False)
        _close(fast.rms[b], one.rms[0])
        _close(fast.energy[b], one.energy[0])
        _close(fast.residual[b], one.residual[0], 1e-9)  # a difference of large numbers


def test_quarter_car_and_long_chains_go_through_the_right_kernels():
    el = Element("tyre", SpringLaw((2e5,)), DamperLaw((300.0,)))
    sus = Element("damper", SpringLaw((2e4, 0.0, 1e5)), DamperLaw((1500.0, 800.0)))
    quarter = Chain((40.0, 400.0), (el, sus), forced=-1)
    mounts = [Element(f"mount{i}", sus.spring, sus.damper) for i in (1, 2)]
    long = Chain((40.0, 400.0, 60.0, 20.0), (el, sus, *mounts))
    road = paper_road(speed=20.0, A0=2e-3, B0=0.0, seed=2, f_max=50.0)
    solver = Solver(steps=800)
    for chain in (quarter, long):
        cases = [
            Case(chain, road, ice_force(rpm=1500.0)),
            Case(chain, road, HarmonicSeries([], [], [])),
        ]
        _same_summaries(simulate_summaries(cases, solver), simulate(cases, solver, store=False))
    assert pack_lanes(*pack_cases([Case(long, road, ice_force(rpm=1500.0))])[:4]) is None


def test_failed_runs_are_marked_and_the_others_kept():
    s = _short(paper_scenario("ice"), max_deflection=0.05)
    r = sweep(s, [("road.A0", [2e-3, 5.0, 4e-3])], unsafe=True)  # the pre-check would refuse
    assert r.success.tolist() == [True, False, True]
    assert "diverged" in r.messages[1] and "'tyre'" in r.messages[1]
    assert np.all(np.isnan(r.rms[1])) and np.all(np.isfinite(r.rms[[0, 2]]))
    sv = s.model_copy(update={"road": s.road.model_copy(update={"A0": 4e-3})})
    _close(r.rms[2], simulate(*build(sv), store=False).rms[0])
    # non-finite state with no bounds: same run, time and element as the general kernel
    stiff = paper_chain(MASSES["ice"], {"x1": 1e12})
    road = paper_road(speed=20.0, A0=2e-2, B0=4e-5, seed=1)
    cases = [Case(paper_chain(MASSES["ice"]), road, ice_force(rpm=1500)),
             Case(stiff, road, ice_force(rpm=1500))]  # fmt: skip
    solver = Solver(steps=300, max_deflection=np.inf, max_rate=np.inf)
    fast, ref = simulate_summaries(cases, solver), simulate(cases, solver, store=False)
    _same_summaries(fast, ref)
    assert not fast.success[1] and fast.fail_time[1] == ref.fail_time[1]
    assert "non-finite" in fast.messages[1]


@pytest.mark.parametrize("quantity", ["deflection", "rate"])
def test_bounds_between_the_largest_element_and_the_root_sum_square(quantity):
    """The lane kernel first checks the sum of squares over the elements, then each element:
    a bound every element stays within, but their root sum square does not, stops nothing;
    one just below the largest element stops the run at the same output step as the general
    kernel's check of each element."""
    s = _short(paper_scenario("ice"), steps=400)
    case, solver = build(s)
    one = simulate(case, solver)
    base, x = (one.q0, one.q) if quantity == "deflection" else (one.q0_dot, one.v)
    D = np.diff(np.concatenate([base[0][:, None], x[0]], axis=1), axis=1)  # (T, elements)
    largest, rss = np.abs(D).max(), np.sqrt((D**2).sum(axis=1)).max()
    bound = 0.5 * (largest + rss)
    assert largest < bound < rss  # the case this test is about
    field = "max_deflection" if quantity == "deflection" else "max_rate"
    cases = [case, case]
    for b, ok in ((bound, True), (0.999 * largest, False)):
        sv = dataclasses.replace(solver, **{field: b})
        fast, ref = simulate_summaries(cases, sv), simulate(cases, sv, store=False)
        assert fast.success.tolist() == ref.success.tolist() == [ok, ok]
        if ok:
            _same_summaries(fast, ref)
        else:
            np.testing.assert_array_equal(fast.fail_time, ref.fail_time)
            np.testing.assert_array_equal(fast.fail_element, ref.fail_element)


def test_monte_carlo_streams_are_reproducible_and_independent():
    s = _short(paper_scenario("ice"), steps=300)
    a = monte_carlo(s, 12, seed=7)
    b = monte_carlo(s, 12, seed=7)
    np.testing.assert_array_equal(a.rms, b.rms)
    c = monte_carlo(s, 6, seed=7)  # run i uses child i of the same root: a prefix
    np.testing.assert_array_equal(c.rms, a.rms[:6])
    assert not np.allclose(monte_carlo(s, 6, seed=8).rms, c.rms)
    kids = np.random.SeedSequence(7).spawn(200)
    ph = np.array([road_realisation(s, k).phases for k in kids])
    corr = np.corrcoef(ph)[np.triu_indices(200, 1)]
    assert abs(corr.mean()) < 0.01 and np.abs(corr).max() < 0.6  # 83 phases per row
    r = s.road
    same = paper_road(speed=r.speed, A0=r.A0, B0=r.B0, harmonics=r.harmonics, f_min=r.f_min,
                      f_max=r.f_max, spacing=r.spacing, seed=kids[3])  # fmt: skip
    np.testing.assert_array_equal(road_realisation(s, kids[3]).phases, same.phases)
    # the scenario's own realisation is one of the inputs, not one of the runs
    _close(a.reference["rms"], simulate(*build(s), store=False).rms[0])
    st = a.statistics("rms")
    assert np.all(st["p2.5"] <= st["mean"]) and np.all(st["mean"] <= st["p97.5"])
    assert np.all((0 <= st["reference_percentile"]) & (st["reference_percentile"] <= 100))


def test_sweep_dataset_coordinates_and_netcdf_round_trip(tmp_path):
    s = _short(paper_scenario("ice"), steps=400)
    r = sweep(s, [parse_vary("powertrain.rpm=1000:3000:3"), parse_vary("road.speed=10,30")])
    ds = sweep_dataset(r)
    assert ds["rms_W"].dims == ("powertrain.rpm", "road.speed", "element")
    np.testing.assert_array_equal(ds["powertrain.rpm"], [1000.0, 2000.0, 3000.0])
    assert ds["road.speed"].attrs["units"] == "m/s" and ds.attrs["complete"] == 1
    sv = s.model_copy(update={
        "powertrain": s.powertrain.model_copy(update={"rpm": 3000.0}),
        "road": s.road.model_copy(update={"speed": 10.0})})  # fmt: skip
    one = simulate(*build(sv), store=False)
    _close(ds["energy_J"].sel({"powertrain.rpm": 3000.0, "road.speed": 10.0}).values, one.energy[0])
    ds.to_netcdf(tmp_path / "s.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "s.nc", engine="scipy") as back:
        np.testing.assert_array_equal(back["rms_W"].values, ds["rms_W"].values)
        assert list(back["element"].values) == ["tyre", "suspension", "mount"]


def test_interrupted_sweep_keeps_the_finished_runs():
    s = _short(paper_scenario("ice"), steps=200)

    def stop_after_first(done, total):
        if done < total:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt) as e:
        sweep(s, [("vehicle.m2", np.linspace(1200, 2000, 5))], group=2, progress=stop_after_first)
    p = e.value.partial
    assert not p.complete and p.done.tolist() == [True, True, False, False, False]
    assert np.all(np.isfinite(p.rms[:2])) and np.all(np.isnan(p.rms[2:]))
    assert sweep_dataset(p).attrs["complete"] == 0


def test_summary_memory_is_flat_in_the_number_of_runs():
    s = _short(paper_scenario("ice"), steps=2000)
    case, solver = build(s)
    kids = np.random.SeedSequence(1).spawn(192)
    cases = [Case(case.chain, road_realisation(s, c), case.force) for c in kids]
    peaks = []
    for B in (64, 192):
        simulate_summaries(cases[:B], solver, group=64)
        tracemalloc.start()
        simulate_summaries(cases[:B], solver, group=64)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.1 * peaks[0] + 2**20
    assert peaks[1] < 64 * 2**20


@pytest.mark.parametrize(
    ("vary", "field"),
    [
        ("powertrain.rpm", "--vary"),
        ("nosuch.field=1:2:3", "--vary"),
        ("road.harmonics=10.5,20", "--vary road.harmonics"),
        ("road.speed=-5,10", "--vary road.speed"),
        ("solver.dt=1e-3,2e-3", "--vary"),
        ("road.kind=1,2", "--vary"),
    ],
)
def test_bad_sweep_fields_name_the_field(vary, field):
    s = _short(paper_scenario("ice"), steps=50)
    with pytest.raises(InputError) as e:
        sweep(s, [parse_vary(vary)])
    assert e.value.field == field


def test_cli_montecarlo_and_sweep_write_their_files(tmp_path):
    from ridetherm.cli_batch import register
    from ridetherm.scenario import dump_scenario

    app = typer.Typer()
    register(app)
    sc = tmp_path / "short.toml"
    sc.write_text(dump_scenario(_short(paper_scenario("ice"), steps=200)), encoding="utf-8")
    run = CliRunner().invoke
    res = run(app, ["montecarlo", str(sc), "--runs", "8", "--out", str(tmp_path / "mc")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "mc" / "montecarlo.csv").read_text().count("\n") == 1 + 9
    res = run(
        app, ["sweep", str(sc), "--vary", "vehicle.x9=5000:9000:3", "--out", str(tmp_path / "sw")]
    )
    assert res.exit_code == 0, res.output
    with xr.open_dataset(tmp_path / "sw" / "sweep.nc", engine="scipy") as ds:
        assert ds["mean_W"].shape == (3, 3) and ds.attrs["complete"] == 1
    assert (tmp_path / "sw" / "sweep.png").exists()
    res = run(app, ["sweep", str(sc), "--vary", "vehicle.x9=1,2", "--out", str(tmp_path / "sw")])
    assert res.exit_code != 0 and isinstance(res.exception, InputError)  # no silent overwrite


def test_cli_sweep_interrupted_saves_the_finished_runs_and_exits_130(tmp_path, monkeypatch):
    import ridetherm.batch as batch
    from ridetherm.cli_batch import register
    from ridetherm.scenario import dump_scenario

    real = batch.sweep

    def interrupted(s, vary, progress=None, group=None, unsafe=False):
        def stop(done, total):
            if done < total:
                raise KeyboardInterrupt

        return real(s, vary, progress=stop, group=1)

    monkeypatch.setattr(batch, "sweep", interrupted)
    app = typer.Typer()
    register(app)
    sc = tmp_path / "short.toml"
    sc.write_text(dump_scenario(_short(paper_scenario("ice"), steps=100)), encoding="utf-8")
    out = tmp_path / "sw"
    res = CliRunner().invoke(
        app, ["sweep", str(sc), "--vary", "vehicle.m3=300,400", "--out", str(out)]
    )
    assert res.exit_code == 130
    with xr.open_dataset(out / "sweep.nc", engine="scipy") as ds:
        assert ds.attrs["complete"] == 0 and ds["done"].values.tolist() == [1, 0]


def _lane_inputs(B=70, N=120, k=2):
    """Packed paper chains (x9 varied) and their own roads and forces on the half-step grid."""
    road0 = paper_road(speed=20.0, A0=2e-2, B0=4e-5, seed=5)
    cases = [
        Case(paper_chain(MASSES["ice"], {"x9": 4e3 + 50.0 * b}), road0, ice_force(rpm=900 + b))
        for b in range(B)
    ]
    masses, spring, damper, forced, _, _ = pack_cases(cases)
    h, m = 1e-3 / k, 2 * N * k + 1
    t0 = np.arange(B)[None, :] * 1e-3  # a different stretch of road per run
    tt = t0 + np.arange(m)[:, None] * 0.5 * h
    q0, q0d = road0(tt.ravel())
    fin = ice_force(rpm=1500)(tt.ravel())[0]
    exc = tuple(a.reshape(m, B) for a in (q0, q0d, fin))
    return pack_lanes(masses, spring, damper, forced), exc, h, N, k


def _lanes(params, exc, h, N, k, chunks=1):
    st = KernelState.zeros(params.shape[0], 3)
    edges = np.linspace(0, N, chunks + 1).astype(int)
    for a, b in itertools.pairwise(edges.tolist()):
        rows = slice(2 * a * k, 2 * b * k + 1)
        rk4_lanes(params, tuple(x[rows] for x in exc), h, b - a, k, a, (1.0, 1e3), 3, st)
    return st


def _same_state(a, b):
    for name in ("y", "acc", "sum_p", "sum_p2", "status", "fail_step"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_lane_kernel_reads_every_excitation_layout_alike():
    """(m, B) columns, the (G, m, W) lane layout and the side-by-side road give the same bits."""
    params, exc, h, N, k = _lane_inputs()
    ref = _lanes(params, exc, h, N, k)
    q0, q0d, fin = exc
    for W in (64, 128):
        lay = [lane_layout(a, W) for a in (q0, q0d, fin)]
        _same_state(_lanes(params, tuple(lay), h, N, k), ref)
        road = np.concatenate(lay[:2], axis=2)  # each row: the q0 lanes, then the q̇0 lanes
        st = KernelState.zeros(params.shape[0], 3)
        rk4_lanes(params, (road, lay[2]), h, N, k, 0, (1.0, 1e3), 3, st)
        _same_state(st, ref)
    with pytest.raises(ValueError, match="excitation f_in has shape"):
        rk4_lanes(params, (q0, q0d, fin[:, :5]), h, N, k, 0, (1.0, 1e3), 3, ref)


def test_lane_kernel_chunks_join_exactly():
    """Splitting the record into time chunks (stage 0 redone at each start) changes no bit."""
    params, exc, h, N, k = _lane_inputs()
    _same_state(_lanes(params, exc, h, N, k, chunks=3), _lanes(params, exc, h, N, k))


def test_lane_kernel_general_layout_equals_the_paper_specialisation(monkeypatch):
    """The weighted form for any chain gives the paper layout's numbers (to rounding)."""
    params, exc, h, N, k = _lane_inputs()
    assert integrate.lane_topology(params) == integrate._TOPO_PAPER
    ref = _lanes(params, exc, h, N, k)
    monkeypatch.setattr(integrate, "lane_topology", lambda p: integrate._TOPO_ANY)
    st = _lanes(params, exc, h, N, k)
    for name in ("y", "acc", "sum_p", "sum_p2"):
        _close(getattr(st, name), getattr(ref, name), 1e-13)


def test_a_quadratic_tyre_damper_takes_the_general_lane_kernel():
    """The paper specialisation assumes eq. 1's linear tyre damper: a paper chain whose tyre
    damper has a quadratic term runs in the general form, and equals single runs."""
    s = _short(paper_scenario("ice"), steps=400)
    case, solver = build(s)
    tyre, *rest = case.chain.elements
    cases = []
    for c2 in (0.0, 500.0):
        quad = Element(tyre.name, tyre.spring, DamperLaw((tyre.damper.coefficients[0], c2)))
        chain = Chain(case.chain.masses, (quad, *rest), case.chain.mass_names, case.chain.forced)
        cases.append(Case(chain, case.road, case.force))
    masses, spring, damper, forced, _, _ = pack_cases(cases)
    params = pack_lanes(masses, spring, damper, forced)
    assert integrate.lane_topology(params[:1]) == integrate._TOPO_PAPER
    assert integrate.lane_topology(params) == integrate._TOPO_ANY
    fast = simulate_summaries(cases, solver)
    _same_summaries(fast, simulate(cases, solver, store=False))
    assert not np.isclose(fast.energy[0, 0], fast.energy[1, 0], rtol=1e-3)  # it matters


def test_runs_with_their_own_frequencies_equal_single_runs():
    """Roads and forces whose harmonics differ between runs (frequency families, not one
    shared basis) go into the right lanes: sweep over the engine speed and the road's harmonic
    count against single runs."""
    s = _short(paper_scenario("ice"), steps=400)
    rpm, harmonics = [900.0, 1500.0, 2400.0], [40, 83]
    r = sweep(s, [("powertrain.rpm", rpm), ("road.harmonics", harmonics)])
    for i, v in enumerate(rpm):
        for j, nh in enumerate(harmonics):
            sv = s.model_copy(
                update={
                    "powertrain": s.powertrain.model_copy(update={"rpm": v}),
                    "road": s.road.model_copy(update={"harmonics": nh}),
                }
            )
            one = simulate(*build(sv), store=False)
            _close(r.rms[i, j], one.rms[0])
            _close(r.energy[i, j], one.energy[0])


def test_lane_kernel_synthesises_a_road_as_the_sampled_one():
    """A LaneRoad evaluated block by block inside the kernel (three blocks of
    ``_SUB_STEPS`` output steps here, the last one partial, over two time chunks)
    integrates as the same road sampled beforehand."""
    params, _, h, _, k = _lane_inputs()
    B, N = params.shape[0], 2 * integrate._SUB_STEPS + 40
    m = 2 * N * k + 1
    t = np.arange(m) * 0.5 * h
    om = 2 * np.pi * np.array([1.3, 4.0, 11.0, 27.0, 60.0])
    basis = np.concatenate([np.sin(np.outer(t, om)), np.cos(np.outer(t, om))], axis=1)
    G, P = integrate.lane_groups(B), basis.shape[1]
    coef = np.zeros((2, G * 64, P))  # value and rate weights of each run, padding lanes zero
    coef[:, :B] = np.random.default_rng(3).standard_normal((2, B, P)) * [[[1e-3]], [[1e-2]]]
    q0, q0d = (basis @ c[:B].T for c in coef)  # (m, B) each
    lane_coef = np.concatenate([c.reshape(G, 64, P).transpose(0, 2, 1) for c in coef], axis=2)
    fin = ice_force(rpm=1500)(t)[0]
    ref = KernelState.zeros(B, 3)
    rk4_lanes(params, (q0, q0d, fin), h, N, k, 0, (1.0, 1e3), 3, ref)
    st = KernelState.zeros(B, 3)
    for a, b in ((0, 2 * N // 3), (2 * N // 3, N)):
        rows = slice(2 * a * k, 2 * b * k + 1)
        road = integrate.LaneRoad(basis[rows], lane_coef)
        rk4_lanes(params, (road, fin[rows]), h, b - a, k, a, (1.0, 1e3), 3, st)
    np.testing.assert_array_equal(st.status, ref.status)
    for name in ("acc", "sum_p", "sum_p2"):
        _close(getattr(st, name), getattr(ref, name), 1e-12)
    with pytest.raises(ValueError, match="LaneRoad of basis"):
        rk4_lanes(params, (integrate.LaneRoad(basis[:5], lane_coef), fin), h, N, k, 0,
                  (1.0, 1e3), 3, st)  # fmt: skip


def test_one_blas_thread_covers_numpy_and_scipy_blas_and_restores_them():
    """Both OpenBLAS libraries (NumPy's, and SciPy's that the kernels call) run one thread
    inside the block, and their thread counts come back after it, also on an error."""
    from ridetherm._blas import _openblas_libraries, blas_controls, one_blas_thread

    ctl = blas_controls()
    if not ctl:
        pytest.skip("no OpenBLAS loaded (another BLAS: nothing to control)")
    assert len(ctl) == len(_openblas_libraries())  # every one found, SciPy's included
    before = [get() for get, _ in ctl]
    with pytest.raises(RuntimeError), one_blas_thread():
        assert [get() for get, _ in ctl] == [1] * len(ctl)
        raise RuntimeError
    assert [get() for get, _ in ctl] == before
