"""The quasi-steady drive against the co-simulation over the WLTC, for the realistic ICE and EV
full cars: every element's vibration energy and final temperature (in % of its rise over
the start, and of its rise over the drive without vibration heat), for the heat map alone
(1 pass) and with the path map (2 passes), and the cost of each (and of the split by
source, the source map's runs).

Run: ``RIDETHERM_THREADS=2 python tests/drive_acceptance.py [SCENARIO.toml ...]`` (minutes:
the co-simulation of a WLTC takes about a minute on 2 cores). Exits 1 if an element is
outside 1 % (energy) or 0.5 % of its rise (temperature) with the path map.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ridetherm.io.scenario import load_scenario
from ridetherm.studies.drive import (
    build_heat_map,
    build_source_map,
    drive_cosim,
    drive_quasi_steady,
    setup_drive,
)

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    paths = [Path(p) for p in sys.argv[1:]] or [
        ROOT / "scenarios" / f"realistic-full-{k}.toml" for k in ("ice", "ev")
    ]
    ok = True
    for path in paths:
        m = setup_drive(load_scenario(path))
        t0 = time.perf_counter()
        hm = build_heat_map(m)
        t_map = time.perf_counter() - t0
        res = {}
        for passes in (1, 2):
            t0 = time.perf_counter()
            res[passes] = drive_quasi_steady(m, hm, passes=passes, by_source=False)
            res[passes, "s"] = time.perf_counter() - t0 + t_map
        t0 = time.perf_counter()
        build_source_map(m, hm)
        t_src = time.perf_counter() - t0
        t0 = time.perf_counter()
        c = drive_cosim(m)
        t_cs = time.perf_counter() - t0
        E_c = c.vibration_heat[-1]
        T_c = c.history.final
        start = T_c - c.history.temperature[0]
        vib = c.vibration_rise[-1]
        pm = res[2].path_map
        print(
            f"\n{m.scenario.name}, {m.cycle.name}: heat map {hm.runs} runs, path map "
            f"{pm.runs if pm else 0} runs; quasi-steady {res[1, 's']:.1f} s (1 pass), "
            f"{res[2, 's']:.1f} s (2 passes), + {t_src:.1f} s for the split by source, "
            f"co-simulation {t_cs:.1f} s"
        )
        print(
            f"{'element':15s} {'E cosim [kJ]':>12s} | {'energy [%]':>17s} | "
            f"{'T [% rise/start]':>17s} | {'T [% vib. rise]':>17s}"
        )
        print(
            f"{'':15s} {'':>12s} | {'1 pass':>8s} {'2':>8s} | {'1':>8s} {'2':>8s} | "
            f"{'1':>8s} {'2':>8s}"
        )
        for j, name in enumerate(m.names):
            e = [100 * (res[p].vibration_heat[-1, j] / E_c[j] - 1) for p in (1, 2)]
            d = [res[p].history.final[j] - T_c[j] for p in (1, 2)]
            a = [100 * x / start[j] for x in d]
            b = [100 * x / vib[j] for x in d]
            ok &= abs(e[1]) <= 1.0 and abs(a[1]) <= 0.5 and abs(b[1]) <= 0.5
            print(
                f"{name:15s} {E_c[j] / 1e3:12.2f} | {e[0]:8.2f} {e[1]:8.2f} | "
                f"{a[0]:8.2f} {a[1]:8.2f} | {b[0]:8.2f} {b[1]:8.2f}"
            )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
