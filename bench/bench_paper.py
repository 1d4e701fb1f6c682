"""Benchmark of one paper run and of `ridetherm paper` (issue 2).

Prints absolute times and ratios against baselines measured in the same run:

* one paper run (ICE, 20 000 steps, 83 road harmonics, excitation synthesis included,
  compiled kernel cached) against the plain NumPy reference integrator on the same case;
* the wall time of `ridetherm paper` on its second invocation (first one warms the cache).

Run: ``python bench/bench_paper.py``
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time

import numpy as np

from ridetherm.integrate import rk4_numpy
from ridetherm.scenario import build, paper_scenario
from ridetherm.simulate import pack_cases, simulate


def best_of(f, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def numpy_reference(case, sv):
    masses, spring, damper, forced, _, index = pack_cases([case])
    m = 2 * sv.steps * sv.substeps + 1
    exc = np.empty((3, 1, m))
    exc[0, 0], exc[1, 0] = case.road.sample(0.0, 0.5 * sv.h, m)
    exc[2, 0] = case.force.sample(0.0, 0.5 * sv.h, m)[0]
    return rk4_numpy(masses, spring, damper, forced, tuple(exc), index, sv.h, sv.steps, 1)


def main() -> None:
    scen = paper_scenario("ice")
    case, sv = build(scen)
    simulate(case, sv)  # compile / load the cache

    def one_run():
        c, s = build(scen)  # excitation synthesis is inside simulate; build makes the series
        return simulate(c, s)

    t_run = best_of(one_run, 30)
    t_np = best_of(lambda: numpy_reference(case, sv), 1)
    print(f"one paper run (20000 steps, 83 harmonics, synthesis included): {1e3 * t_run:8.2f} ms"
          f"   target <= 20 ms")  # fmt: skip
    print(f"NumPy reference integrator, same run:                          {1e3 * t_np:8.1f} ms")
    print(f"speed-up compiled / NumPy:                                     {t_np / t_run:8.0f} x")

    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "ridetherm", "paper", "--out", d, "--overwrite"]
        subprocess.run(cmd, check=True, capture_output=True)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        t_cli = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import ridetherm.cli"], check=True)
        t_imp = time.perf_counter() - t0
    print(f"`ridetherm paper`, second invocation:                          {t_cli:8.2f} s"
          f"    target < 5 s")  # fmt: skip
    print(f"   of which interpreter start + imports (baseline):            {t_imp:8.2f} s"
          f"    ratio {t_cli / t_imp:.1f} x")  # fmt: skip


if __name__ == "__main__":
    main()
