"""The live what-if page (``ridetherm serve``).

Without a browser: the knobs of each vehicle kind and of ``--vary``, the design they make
(and what the schema refuses), saving a design, the one-at-a-time runner that drops stale
results, the heat-map cache and its key; then the page itself on a real Bokeh server in this
process, whose slider is moved as a browser's message moves it, and every number it then
displays set against what ``ridetherm run`` (``modes``, ``drive``) gives for the same
scenario. Over HTTP, as a command: the page and every asset it names come from the loopback
server (even with ``BOKEH_RESOURCES=cdn`` in the environment), a non-loopback bind without
``--host`` is refused, Ctrl-C ends the server. The real browser (Chromium through Playwright)
is ``tests/test_serve_browser.py``.
"""

from __future__ import annotations

import asyncio
import csv
import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
import tomllib
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable
from concurrent.futures import Future
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from clihelp import run_cli
from hang import HANG
from ridetherm.errors import InputError
from ridetherm.io.scenario import load_scenario, paper_scenario, parse_scenario
from ridetherm.studies.whatif import (
    HeatMapCache,
    design,
    drive_temperatures,
    evaluate,
    knobs,
    map_key,
    save_scenario,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
#: The display's four significant digits are within 0.05 % of the number; allowed 0.1 %.
REL = 1e-3


# --- knobs, designs, saving --------------------------------------------------------------------


def _full_car() -> tuple[Any, dict]:
    path = SCENARIOS / "realistic-full-ice.toml"
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    return load_scenario(path), raw


def test_default_knobs_are_the_main_spring_damper_mount_and_mass_fields_in_the_files_units():
    s, raw = _full_car()
    ks = knobs(s, raw)
    assert [(k.name, k.shown_unit) for k in ks] == [
        ("vehicle.front.suspension.spring[0]", "kN/m"),  # the file writes "31.36 kN/m"
        # a dyno table: its rebound and compression scales (a factor, no unit)
        ("vehicle.front.suspension.damper.rebound_scale", ""),
        ("vehicle.front.suspension.damper.compression_scale", ""),
        ("vehicle.rear.suspension.spring[0]", "kN/m"),
        ("vehicle.rear.suspension.damper.rebound_scale", ""),
        ("vehicle.rear.suspension.damper.compression_scale", ""),
        ("vehicle.powertrain.mounts[0].spring[0]", "kN/m"),
        ("vehicle.powertrain.mounts[0].damper[0]", "N s/m"),
        ("vehicle.body_mass", "kg"),
    ]
    front = ks[0]
    assert (front.lo_shown, front.base_shown, front.hi_shown) == pytest.approx(
        (15.68, 31.36, 62.72)
    )
    assert front.to_si(31.36) == pytest.approx(31360.0) and front.base == pytest.approx(31360.0)
    assert ks[8].label == "vehicle.body_mass [kg]"
    # the paper's vehicle in its own notation (Demić Table 2)
    assert [k.name for k in knobs(paper_scenario("em"))] == [
        "vehicle.x4",
        "vehicle.x9",
        "vehicle.x6",
        "vehicle.x11",
        "vehicle.m2",
    ]
    # a quarter car without a powertrain: its suspension and its sprung mass; a zero damper
    # has no range ×0.5 … ×2 and is left out
    q = parse_scenario(
        {"vehicle": {"kind": "quarter", "suspension": {"spring": [30e3], "damper": [0.0]}}}
    )
    assert [k.name for k in knobs(q)] == ["vehicle.suspension.spring[0]", "vehicle.sprung"]


def test_vary_takes_ranges_with_units_and_refuses_what_the_page_cannot_slide():
    s, raw = _full_car()
    speed, harm, mass = knobs(
        s,
        raw,
        ["road.speed=50 km/h:130 km/h", "road.harmonics=50:400", "vehicle.body_mass=1 t:2 t"],
    )
    assert speed.shown_unit == "km/h" and speed.base_shown == pytest.approx(26.8 * 3.6)
    assert speed.to_si(72.0) == pytest.approx(20.0)
    assert harm.integer and harm.step == 1 and harm.to_si(201.4) == 201
    assert mass.shown_unit == "t" and mass.base_shown == pytest.approx(1.284)
    (duration,) = knobs(s, raw, ["solver.duration=5 s:40 s"])  # the record's length
    assert (duration.shown_unit, duration.base_shown) == ("s", 20.0)
    # a range written without a unit takes the unit the scenario wrote
    (spring,) = knobs(s, raw, ["vehicle.rear.suspension.spring[0]=12000:48000"])
    assert spring.shown_unit == "kN/m" and (spring.lo_shown, spring.hi_shown) == (12.0, 48.0)
    for text, words in [
        ("vehicle.rear.suspension.damper.rebound_scale=0.5:2:9", "a range LO:HI"),  # a grid
        ("road.road_class=B,C,D", "a range LO:HI"),  # a category
        ("analysis.nperseg=256:1024", "vehicle, road, powertrain or solver"),
        ("vehicle.rear.suspension.damper.rebound_scale=-0.5:2", "must be >= 0"),  # the schema's
        ("vehicle.rear.suspension.damperx[0]=1:2", "a field of the scenario"),
    ]:
        with pytest.raises(InputError) as e:
            knobs(s, raw, [text])
        msg = str(e.value)
        assert "\n" not in msg and "--vary" in msg and words in msg, msg
    with pytest.raises(InputError, match="each field once"):
        knobs(s, raw, ["road.speed=10:30", "road.speed=5:40"])


def test_a_design_takes_the_knob_values_and_the_schema_refuses_a_bad_one():
    s = paper_scenario("ice")
    d = design(s, {"vehicle.x9": 2500.0, "vehicle.m2": 1600.0})
    assert d.vehicle.x9 == 2500.0 and d.vehicle.m2 == 1600.0
    # the changed value says where it came from; the unchanged one keeps its source
    assert "ridetherm serve" in d.sources["vehicle.x9"] and "7000" in d.sources["vehicle.x9"]
    assert "vehicle.m2" not in d.sources or "serve" not in d.sources["vehicle.m2"]
    with pytest.raises(InputError) as e:
        design(s, {"vehicle.x9": -5.0})
    assert "vehicle.x9" in str(e.value) and "-5" in str(e.value)
    (k,) = knobs(s, vary=["vehicle.x9=5 kNs/m:10 kNs/m"])
    assert k.parse("2.4 kNs/m") == pytest.approx(2400.0) and k.parse("6") == pytest.approx(6e3)
    for bad in ("abc", "3 kg", "nan"):
        with pytest.raises(InputError) as e:
            k.parse(bad)
        assert "vehicle.x9" in str(e.value)


def test_save_writes_the_design_and_refuses_to_overwrite_without_asking(tmp_path):
    d = design(paper_scenario("ice"), {"vehicle.x9": 2500.0})
    p = save_scenario(tmp_path / "mine", d)
    assert p == tmp_path / "mine.toml" and load_scenario(p) == d
    with pytest.raises(InputError) as e:
        save_scenario(p, d)
    msg = str(e.value)
    assert str(p) in msg and "does not exist yet" in msg and "replace" in msg
    d2 = design(d, {"vehicle.x9": 3000.0})
    assert load_scenario(save_scenario(p, d2, overwrite=True)).vehicle.x9 == 3000.0
    with pytest.raises(InputError, match="a folder on the way is missing"):
        save_scenario(tmp_path / "no" / "such" / "x.toml", d)


# --- one computation at a time ------------------------------------------------------------------


def test_the_runner_runs_one_job_at_a_time_and_drops_stale_ones():
    from ridetherm.present.whatif import LatestRunner

    posted: queue.Queue[Callable[[], None]] = queue.Queue()  # the page's thread, by hand
    runner = LatestRunner(post=posted.put)
    gate, ran, shown = threading.Event(), [], []

    def job(name: str, wait: bool = False) -> Callable[[Any], None]:
        def work(j: Any) -> None:
            ran.append(name)
            if wait:
                assert gate.wait(HANG)
            j.publish(lambda: shown.append(name))

        return work

    runner.submit(job("first", wait=True))  # runs, and holds the runner
    while not ran:
        time.sleep(0.01)
    runner.submit(job("second"))  # waits …
    runner.submit(job("third"))  # … and is replaced: never run
    assert runner.dropped == 1
    gate.set()
    t0 = time.monotonic()
    while runner.busy and time.monotonic() - t0 < HANG:
        time.sleep(0.01)
    while not posted.empty():
        posted.get()()
    assert ran == ["first", "third"]
    assert shown == ["third"]  # "first" finished after a newer request: dropped, not shown
    runner.close()


# --- temperatures: the heat map cache ------------------------------------------------------------

DRIVE_CAR = {
    "name": "drive-chain",
    "vehicle": {"kind": "paper", "m1": 45, "m2": 442, "m3": 50, "x1": 2.2e5, "x2": 0, "x3": 0,
                "x4": 2.83e4, "x5": 0, "x6": 1.26e5, "x7": 0, "x8": 200, "x9": 2000, "x10": 0,
                "x11": 1000, "x12": 0},
    "road": {"kind": "iso8608", "speed": 20.0},
    "solver": {"duration": "2 s"},
    "analysis": {"nperseg": 512},
    "drive": {"cycle": "constant", "speed": 20, "duration": 60,
              "map": {"window": 2, "speed_step": 10}},
}  # fmt: skip


@pytest.mark.slow
def test_the_heat_map_is_reused_where_its_inputs_stay_and_rebuilt_where_they_change():
    from ridetherm.studies.drive import setup_drive

    s = parse_scenario(DRIVE_CAR)
    same = [
        design(s, {"road.speed": 30.0}),  # each short run has the speed of its map node
        design(s, {"powertrain.rpm": 3000.0}),  # the gear schedule sets the engine speed
        parse_scenario({**DRIVE_CAR, "solver": {"duration": "3 s"}, "name": "other"}),
    ]
    other = [design(s, {"vehicle.x9": 2500.0}), design(s, {"road.seed": 2})]
    key = map_key(setup_drive(s))
    assert all(map_key(setup_drive(x)) == key for x in same)
    assert all(map_key(setup_drive(x)) != key for x in other)
    cache = HeatMapCache()
    r0, kept0 = drive_temperatures(s, cache)
    r1, kept1 = drive_temperatures(same[0], cache)
    assert (kept0, kept1, cache.built) == (False, True, 1)
    # the claim behind the key: the map built for the faster road is the same, bit for bit
    fresh, _ = HeatMapCache().get(setup_drive(same[0]))
    assert (fresh.power == r1.heat_map.power).all()
    assert (r1.history.temperature == r0.history.temperature).all()
    _, kept2 = drive_temperatures(other[0], cache)
    assert not kept2 and cache.built == 2


# --- the page on a real Bokeh server in this process ----------------------------------------------


class InProcessServer:
    """``ridetherm.present.whatif.serve`` on 127.0.0.1 in a thread of this process: the test
    holds the pages and changes their models on the server's loop, as the messages of a
    browser change them."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self.ready = threading.Event()
        self.url = ""
        self.loop: Any = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        assert self.ready.wait(HANG), "the server did not start"
        if self.error is not None:
            raise self.error

    def _run(self) -> None:
        from tornado.ioloop import IOLoop

        from ridetherm.present.whatif import serve

        asyncio.set_event_loop(asyncio.new_event_loop())

        def ready(url: str) -> None:
            self.url, self.loop = url, IOLoop.current()
            self.ready.set()

        try:
            # a page no browser connects to is kept for the test's length (Bokeh: 15 s)
            serve(
                self.app,
                "127.0.0.1",
                0,
                ready=ready,
                unused_session_lifetime_milliseconds=int(HANG * 1e3),
            )
        except BaseException as e:  # shown by the test's thread
            self.error = e
            self.ready.set()

    def open_page(self) -> Any:
        """GET the page (the server makes its document) and return its WhatIfPage."""
        before = set(self.app.pages)
        with urllib.request.urlopen(self.url, timeout=HANG) as r:
            assert r.status == 200
        (page,) = set(self.app.pages) - before
        return page

    def on_page(self, page: Any, f: Callable[[], Any]) -> Any:
        """Run ``f`` on the server's loop with the page's document lock; return its value."""
        fut: Future = Future()

        def call() -> None:
            try:
                fut.set_result(f())
            except BaseException as e:
                fut.set_exception(e)

        page.doc.add_next_tick_callback(call)
        return fut.result(HANG)

    def wait(self, page: Any, what: Callable[[], bool]) -> None:
        t0 = time.monotonic()
        while not self.on_page(page, what):
            assert time.monotonic() - t0 < HANG, "the page did not update"
            time.sleep(0.02)

    def stop(self) -> None:
        self.loop.add_callback(self.loop.stop)
        self.thread.join(HANG)
        assert not self.thread.is_alive()


def _state(page: Any) -> dict[str, Any]:
    return {k: v[0] for k, v in page.state.data.items()}


def _settled(page: Any, after: int) -> Callable[[], bool]:
    """The page shows a design asked for after request ``after`` and computes nothing."""

    def done() -> bool:
        st = _state(page)
        return st["shown"] > after and st["cls"] == "ok" and not page.runner.busy

    return done


def _move(server: InProcessServer, page: Any, field: str, shown: float) -> None:
    """A slider moved to ``shown`` [its unit], as the browser's message moves it."""
    before = server.on_page(page, lambda: page.runner.latest)
    server.on_page(page, lambda: setattr(page.sliders[field], "value", shown))
    server.wait(page, _settled(page, before))


def _number(text: str) -> float:
    return float(text)


def _close(shown: str, expected: float, what: str) -> None:
    v = _number(shown)
    assert math.isclose(v, expected, rel_tol=REL, abs_tol=1e-12), (what, shown, expected)


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _app(path: Path, vary: list[str] | None = None, reports: Path | None = None) -> Any:
    from ridetherm.present.whatif import WhatIfApp

    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    s = parse_scenario(raw)
    return WhatIfApp(s, path, knobs(s, raw, vary or ()), reports or path.parent / "reports")


@pytest.fixture(scope="module")
def short_full_car(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped full car on a 2 s record (the suite's full-car topology, fewer steps)."""
    data = tomllib.loads((SCENARIOS / "realistic-full-ice.toml").read_text(encoding="utf-8"))
    data["solver"]["duration"] = "2 s"
    data["analysis"]["nperseg"] = 512
    p = tmp_path_factory.mktemp("serve") / "car.toml"
    p.write_text(tomli_w.dumps(data), encoding="utf-8")
    return p


@pytest.mark.slow
def test_a_slider_change_gives_the_numbers_of_ridetherm_run_modes(
    short_full_car, tmp_path, monkeypatch, capsys
):
    """Acceptance: without a browser, the rear damper's rebound forces scaled by 1.3; every
    number the page then shows of design B is the one `ridetherm run` (and `ridetherm modes`)
    gives for the scenario with that damper, within 0.1 %."""
    field = "vehicle.rear.suspension.damper.rebound_scale"
    app = _app(short_full_car)
    evaluate(app.scenario)  # compile or load the kernels before the page's first design
    server = InProcessServer(app)
    try:
        page = server.open_page()
        server.wait(page, _settled(page, 0))
        _move(server, page, field, 1.3)
        shown = server.on_page(page, page.displayed)
        state = server.on_page(page, lambda: _state(page))
        text = server.on_page(page, lambda: page.texts[field].value)
    finally:
        server.stop()
    assert text == "1.3" and "rebound_scale = 1.3" in state["text"], (text, state)
    print(f"\npage status: {state['text']}")

    data = tomllib.loads(short_full_car.read_text(encoding="utf-8"))
    data["vehicle"]["rear"]["suspension"]["damper"]["rebound_scale"] = 1.3
    same = tmp_path / "same.toml"
    same.write_text(tomli_w.dumps(data), encoding="utf-8")
    code, _, err = run_cli(
        ["run", same, "--out", tmp_path / "run", "--no-plots"], monkeypatch, capsys
    )
    assert code == 0, err
    code, _, err = run_cli(
        ["modes", same, "--out", tmp_path / "modes", "--no-plots"], monkeypatch, capsys
    )
    assert code == 0, err
    rows = {r["element"]: r for r in _csv(tmp_path / "run" / "summary.csv")}
    modes = {
        int(r["mode"]): r
        for r in _csv(tmp_path / "modes" / "modes.csv")
        if r["state"] == "operating point"
    }
    b = {k.split("|")[0]: v for k, v in shown.items() if k.endswith("|B")}
    checked = set()

    def expect(key: str, value: float) -> None:
        _close(b[key], value, key)
        checked.add(key)

    column = {"mean": "mean_W", "rms": "rms_W", "energy": "energy_J", "force_std": "force_std_N"}
    travel = {"deflection_rms": "deflection_rms_m", "deflection_peak": "deflection_peak_m"}
    for el, r in rows.items():
        for metric, col in column.items():
            expect(f"{metric}:{el}", float(r[col]))
        for metric, col in travel.items():
            expect(f"{metric}:{el}", 1e3 * float(r[col]))  # shown in mm
        if r["dlc"]:
            expect(f"dlc:{el}", float(r["dlc"]))
    first = next(iter(rows.values()))
    expect("a_w", float(first["a_w_m_s2"]))
    expect("vdv", float(first["vdv_m_s175"]))
    expect("crest_factor", float(first["crest_factor"]))
    expect("peak_a_w", float(first["crest_factor"]) * float(first["a_w_m_s2"]))
    assert b["comfort_band"] == first["comfort_band"]
    checked.add("comfort_band")
    from ridetherm.studies.build import build_vehicle

    vehicle = build_vehicle(load_scenario(same).vehicle)
    kind_of = dict(zip(vehicle.element_names, vehicle.element_kinds, strict=True))
    for kind in dict.fromkeys(kind_of.values()):
        expect(
            f"heat_{kind}", sum(float(r["mean_W"]) for e, r in rows.items() if kind_of[e] == kind)
        )
    expect("heat_total", sum(float(r["mean_W"]) for r in rows.values()))
    expect("dlc", max(float(r["dlc"]) for r in rows.values() if r["dlc"]))
    sus = [r for e, r in rows.items() if kind_of[e] == "suspension"]
    expect("deflection_rms", 1e3 * max(float(r["deflection_rms_m"]) for r in sus))
    expect("deflection_peak", 1e3 * max(float(r["deflection_peak_m"]) for r in sus))
    for n, r in modes.items():
        expect(f"f_n:{n}", float(r["f_n_Hz"]))
        expect(f"zeta:{n}", float(r["zeta"]))
        assert b[f"dominant:{n}"] == r["dominant_dof"]
        checked.add(f"dominant:{n}")
    # every number shown of design B was checked against the commands
    assert set(b) == checked, set(b) ^ checked
    # and design A, not pinned, shows none
    assert all(v == "—" or v == "" for k, v in shown.items() if not k.endswith("|B"))


@pytest.mark.slow
def test_the_temperatures_on_the_page_are_those_of_ridetherm_drive(tmp_path, monkeypatch, capsys):
    """A design with a drive: the temperatures over the cycle equal `ridetherm drive`'s; a
    knob the map does not read (road.speed) reuses the cached map, a vehicle knob rebuilds
    it, and the scenario's values (a preset) find theirs in the cache."""
    path = tmp_path / "drive.toml"
    path.write_text(tomli_w.dumps(DRIVE_CAR), encoding="utf-8")
    app = _app(path, ["road.speed=10:30", "vehicle.x9=1000:4000"])
    server = InProcessServer(app)

    def temps_shown() -> bool:
        return page.b_temps is not None and page.b_temps is not None and not page.runner.busy

    try:
        page = server.open_page()
        server.wait(page, temps_shown)
        assert app.cache.built == 1
        _move(server, page, "road.speed", 25.0)
        server.wait(page, temps_shown)
        assert app.cache.built == 1  # the map does not read the scenario's own speed
        _move(server, page, "vehicle.x9", 3000.0)
        server.wait(page, temps_shown)
        assert app.cache.built == 2  # a vehicle field: a new map
        shown = server.on_page(page, page.displayed)
        status = server.on_page(page, lambda: page.temp_status)
        server.on_page(page, lambda: page._apply({"road.speed": 20.0, "vehicle.x9": 2000.0}))
        server.wait(page, lambda: page.b is not None and page.b.scenario.vehicle.x9 == 2000.0)
        server.wait(page, temps_shown)
        assert app.cache.built == 2  # the scenario's own design: its map was kept
    finally:
        server.stop()
    assert "built" in status
    data = dict(DRIVE_CAR)
    data["road"] = {**DRIVE_CAR["road"], "speed": 25.0}
    data["vehicle"] = {**DRIVE_CAR["vehicle"], "x9": 3000.0}
    same = tmp_path / "same.toml"
    same.write_text(tomli_w.dumps(data), encoding="utf-8")
    code, _, err = run_cli(
        ["drive", same, "--out", tmp_path / "drive", "--no-plots"], monkeypatch, capsys
    )
    assert code == 0, err
    rows = [r for r in _csv(tmp_path / "drive" / "summary.csv") if r["method"] == "quasi-steady"]
    assert rows
    for r in rows:
        el = r["element"]
        for col in ("start_C", "peak_C", "final_C"):
            _close(shown[f"{col}:{el}|B"], float(r[col]), f"{col}:{el}")


@pytest.mark.slow
def test_errors_show_in_the_page_as_the_one_line_ridetherm_prints(short_full_car):
    field = "vehicle.rear.suspension.damper.rebound_scale"
    app = _app(short_full_car)
    server = InProcessServer(app)
    try:
        page = server.open_page()
        server.wait(page, _settled(page, 0))
        good = server.on_page(page, page.displayed)
        for typed, words in [
            ("-5", f"ridetherm: error: {field} = -5.0 is not allowed"),  # the schema's line
            ("3 kg", f"ridetherm: error: {field} = '3 kg' is not allowed"),  # not N s/m
        ]:
            before = server.on_page(page, lambda: page.runner.latest)
            server.on_page(page, lambda t=typed: setattr(page.texts[field], "value", t))
            server.wait(
                page,
                lambda b=before: _state(page)["cls"] == "error" and not page.runner.busy,
            )
            st = server.on_page(page, lambda: _state(page))
            assert st["text"].startswith(words), st
            assert "\n" not in st["text"] and "Traceback" not in st["text"]
        # the numbers shown are still those of the last design that computed
        assert server.on_page(page, page.displayed) == good
    finally:
        server.stop()


@pytest.mark.slow
def test_save_then_its_full_report_linked_from_the_page(short_full_car, tmp_path):
    """Save writes design B as a scenario file (and refuses to write over it unasked); the
    report button runs `ridetherm run` and `ridetherm report` on it into a new folder and
    links its report.html, served by the page's server."""
    field = "vehicle.rear.suspension.damper.rebound_scale"
    app = _app(short_full_car, reports=tmp_path / "reports")
    server = InProcessServer(app)
    saved = tmp_path / "mine.toml"
    try:
        page = server.open_page()
        server.wait(page, _settled(page, 0))
        _move(server, page, field, 1.2)
        server.on_page(page, lambda: setattr(page.save_path, "value", str(saved)))
        server.on_page(page, page._on_save)  # the Save button's handler
        first = server.on_page(page, lambda: page.saved_div.text)
        server.on_page(page, page._on_save)
        again = server.on_page(page, lambda: page.saved_div.text)
        server.on_page(page, lambda: setattr(page.replace, "active", True))
        server.on_page(page, page._on_report)
        server.wait(
            page, lambda: "report.html</a>" in page.saved_div.text or "error" in page.saved_div.text
        )
        linked = server.on_page(page, lambda: page.saved_div.text)
        href = re.search(r"href='([^']+)'", linked)
        assert href, linked
        with urllib.request.urlopen(
            urllib.parse.urljoin(server.url, href.group(1)), timeout=HANG
        ) as r:
            report = r.read().decode("utf-8")
    finally:
        server.stop()
    assert "saved design B (vehicle.rear.suspension.damper.rebound_scale = 1.2)" in first, first
    assert "error" in again and "does not exist yet" in again, again
    assert load_scenario(saved).vehicle.rear.suspension.damper.rebound_scale == 1.2
    assert "<html" in report and "car" in report  # the scenario's report
    folders = list((tmp_path / "reports").iterdir())
    assert len(folders) == 1 and (folders[0] / "report.html").exists()
    assert (folders[0] / "summary.csv").exists()


# --- the command: HTTP, refusals, Ctrl-C ---------------------------------------------------------


def _sigint_default() -> None:
    """In the child, before it runs: SIGINT at its default disposition."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Child:
    """``ridetherm serve …`` as a child process, its printed URL read once it listens."""

    def __init__(self, args: list[Any], cwd: Path, env: dict[str, str] | None = None) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ridetherm", "serve", *map(str, args)],
            cwd=cwd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, **(env or {})},
            # Ctrl-C as a terminal delivers it: a suite started in the background of a
            # non-interactive shell (or under nohup) ignores SIGINT, its children inherit
            # that, and a server that ignores SIGINT rightly goes on serving
            preexec_fn=_sigint_default if os.name == "posix" else None,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.out: list[str] = []
        self.err: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()
        # standard error read as it comes too: a server whose warnings filled the pipe would
        # block in its next write, and the page would wait for numbers that never come
        self._err_reader = threading.Thread(target=self._read_err, daemon=True)
        self._err_reader.start()
        self.url = ""
        t0 = time.monotonic()
        while not self.url:
            line = self.lines.get(timeout=HANG)
            assert line is not None, self.finish()[2]
            if m := re.search(r"http://127\.0\.0\.1:\d+/", line):
                self.url = m.group(0)
            assert time.monotonic() - t0 < HANG

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.out.append(line)
            self.lines.put(line)
        self.lines.put(None)

    def _read_err(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.err.append(line)

    def finish(self) -> tuple[int, str, str]:
        """Wait for the end; (exit code, stdout, stderr). A server that does not end within
        :data:`HANG` is killed (no server left behind) and the wait's error raised."""
        try:
            code = self.proc.wait(HANG)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise
        assert self.proc.stderr is not None and self.proc.stdout is not None
        self._err_reader.join(HANG)
        assert not self._err_reader.is_alive()
        err = "".join(self.err)
        self.proc.stderr.close()
        t0 = time.monotonic()
        while self.lines.get(timeout=HANG) is not None:  # the reader has all of stdout
            assert time.monotonic() - t0 < HANG
        self.proc.stdout.close()
        return code, "".join(self.out), err


class _Assets(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if k in ("src", "href") and v:
                self.urls.append(v)


@pytest.mark.slow
def test_the_page_and_all_its_assets_load_from_the_loopback_server(short_full_car, tmp_path):
    """Acceptance: over HTTP, the page and every asset it names come from 127.0.0.1 — with
    BOKEH_RESOURCES=cdn in the environment, which would make Bokeh name its CDN."""
    child = Child([short_full_car, "--port", "0"], tmp_path, {"BOKEH_RESOURCES": "cdn"})
    try:
        with urllib.request.urlopen(child.url, timeout=HANG) as r:
            html = r.read().decode("utf-8")
        parser = _Assets()
        parser.feed(html)
        assert len(parser.urls) >= 3, parser.urls  # BokehJS and its widget bundles
        assert not re.search(r"https?://(?!127\.0\.0\.1[:/])", html), "an absolute URL elsewhere"
        print()
        for u in parser.urls:
            full = urllib.parse.urljoin(child.url, u)
            assert full.startswith(child.url), full
            with urllib.request.urlopen(full, timeout=HANG) as r:
                body = r.read()
            assert r.status == 200 and len(body) > 1000, full
            print(f"  {r.status} {len(body):>9,} B  {full}")
        # the reports' files only to a request naming this server (no DNS rebinding)
        req = urllib.request.Request(child.url + "reports/x", headers={"Host": "evil.example"})
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(req, timeout=HANG)
        assert e.value.code == 403
        e.value.close()
    finally:
        child.proc.send_signal(signal.SIGINT)
        child.finish()


@pytest.mark.slow
def test_the_server_listens_on_loopback_only_unless_host_says_otherwise(short_full_car, tmp_path):
    import psutil

    child = Child([short_full_car, "--port", "0"], tmp_path)
    try:
        port = int(child.url.rsplit(":", 1)[1].strip("/"))
        proc = psutil.Process(child.proc.pid)
        conns = getattr(proc, "net_connections", None) or proc.connections  # psutil < 6
        listening = [c.laddr for c in conns(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and all(a.ip == "127.0.0.1" and a.port == port for a in listening)
    finally:
        child.proc.send_signal(signal.SIGINT)
        child.finish()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--port", "0.0.0.0:8080"], ["--port = '0.0.0.0:8080'", "--host 0.0.0.0 --port 8080"]),
        (["--port", ":8080"], ["--port = ':8080'", "explicit --host"]),
        (["--port", "70000"], ["--port = '70000'", "from 0 to 65535"]),
        (["--host", ""], ["--host = ''", "every interface"]),
        (["--vary", "road.speed=1:2:3"], ["--vary road.speed", "a range LO:HI"]),
        (["--vary", "vehicle.nope=1:2"], ["--vary = 'vehicle.nope'"]),
    ],
)
def test_refused_options_are_one_line_and_nothing_listens(
    args, words, short_full_car, monkeypatch, capsys
):
    """Acceptance: a non-loopback bind without --host is refused (the address written into
    --port, an empty --host that would listen everywhere), as every bad option: one line,
    exit code 2, before anything listens."""
    code, out, err = run_cli(["serve", short_full_car, *args], monkeypatch, capsys)
    assert code == 2, (out, err)
    line = " ".join(err.split())
    assert err.count("\n") == 1 and line.startswith("ridetherm: error:"), err
    for w in words:
        assert w in line, line
    assert "Serving" not in out


@pytest.mark.slow
def test_ctrl_c_ends_the_server_cleanly(short_full_car, tmp_path):
    child = Child([short_full_car, "--port", "0"], tmp_path)
    try:
        with urllib.request.urlopen(child.url, timeout=HANG) as r:  # a page, computing
            assert r.status == 200
    finally:  # stopped whatever happened above: no server left behind
        child.proc.send_signal(signal.SIGINT)
    code, out, err = child.finish()
    assert code == 0, err
    assert "ridetherm: server stopped" in out
    assert "Traceback" not in err and "Error" not in err, err
    with pytest.raises(OSError):
        urllib.request.urlopen(child.url, timeout=5)
