"""Batch engine benchmark (issue 5): runs per second against NumPy and solve_ivp, ns per RK4
step per run, the FLOP bound of this CPU, single-run latency and peak memory.

Run apart from the tests::

    python bench/bench_batch.py            # full (≈2 min)
    python bench/bench_batch.py --quick    # B up to 1000

Paper-length runs: dt = 1 ms, 20 000 steps, 83 road harmonics (the paper ICE preset). The
slow baselines are timed on a shorter record and scaled by the step count (their cost is
linear in it); the table says so.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time

# isort: off
# ridetherm first: it chooses the compiled kernels' vector width before numba loads
import ridetherm
from ridetherm._vector import VECTOR_WIDTH

import numba as nb
import numpy as np

# isort: on

from ridetherm.batch import road_realisation, simulate_summaries
from ridetherm.integrate import rk4_numpy, solve_adaptive
from ridetherm.presets import MASSES, paper_chain
from ridetherm.scenario import build, paper_scenario
from ridetherm.simulate import Case, pack_cases, simulate

#: Floating-point operations of one RK4 step of one run in the vectorised kernel, paper
#: layout (FMA = 2): four derivatives of 45 (deflections and rates 6, dampers 9, springs 18,
#: accelerations 6, input power 3, dissipated power 3), three trial states of 6 FMA (36),
#: the stage sums and update of 10 states (70), and the output sample's power sums (9).
FLOP_PER_STEP = 4 * 45 + 3 * 12 + 70 + 9


@nb.njit(fastmath={"contract"}, parallel=True)
def _fma_peak(n, b, c):  # pragma: no cover - compiled
    total = 0.0
    for t in nb.prange(nb.get_num_threads()):
        buf = np.arange(64.0) * 1e-3 + t
        for _ in range(n):
            for r in range(64):
                x = buf[r]
                x = x * b + c
                x = x * b + c
                x = x * b + c
                x = x * b + c
                x = x * b + c
                x = x * b + c
                x = x * b + c
                x = x * b + c
                buf[r] = x
        total += buf.sum()
    return total


def fma_peak(threads: int, n: int = 400_000) -> float:
    """Measured FMA throughput [GFLOP/s] with ``threads`` threads (vectorised, in L1)."""
    old = nb.get_num_threads()
    nb.set_num_threads(threads)
    try:
        _fma_peak(10, 0.999, 1e-3)
        t = time.perf_counter()
        _fma_peak(n, 0.999, 1e-3)
        d = time.perf_counter() - t
    finally:
        nb.set_num_threads(old)
    return threads * 64 * 8 * 2 * n / d / 1e9


def best(f, repeat: int = 3) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts)


def _memory_child(runs: int) -> None:
    from ridetherm.batch import sweep

    s = paper_scenario("ice")
    r = sweep(s, [("vehicle.x9", np.linspace(1e3, 2e4, runs))])
    assert r.success.all()
    # peak RSS of this process image (VmHWM resets at exec; ru_maxrss would include the
    # parent's memory at fork)
    with open("/proc/self/status", encoding="ascii") as f:
        hwm = next(line for line in f if line.startswith("VmHWM:"))
    print(float(hwm.split()[1]) / 1024)


def peak_memory_mb(runs: int) -> float:
    out = subprocess.run([sys.executable, __file__, "--memory-child", str(runs)],
                         capture_output=True, text=True, check=True)  # fmt: skip
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="B up to 1000, shorter baselines")
    ap.add_argument("--memory-child", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        _memory_child(args.memory_child)
        return

    sizes = (1, 100, 1000) if args.quick else (1, 100, 1000, 10000)
    s = paper_scenario("ice")
    case, solver = build(s)
    N = solver.steps
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"# ridetherm {ridetherm.__version__} batch engine — "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, numba "
          f"{nb.__version__} ({nb.get_num_threads()} threads, {VECTOR_WIDTH}), load average "
          f"{load:.2f} at start")  # fmt: skip
    print(
        f"# paper ICE preset: {N} RK4 steps of {solver.dt:g} s, "
        f"{case.road.frequencies.size} road harmonics\n"
    )

    # --- FLOP bound ---------------------------------------------------------------------------
    p1 = fma_peak(1)
    pa = fma_peak(nb.get_num_threads())
    bound1 = FLOP_PER_STEP / p1
    bounda = FLOP_PER_STEP / pa
    print("## FLOP bound (measured FMA throughput, the vector width the kernel compiles to)")
    print(f"  1 thread : {p1:6.1f} GFLOP/s  → {bound1:5.2f} ns per RK4 step per run")
    print(f"  {nb.get_num_threads()} threads: {pa:6.1f} GFLOP/s  → {bounda:5.2f} ns per RK4 step "
          f"per run  ({FLOP_PER_STEP} flop per step, FMA = 2)\n")  # fmt: skip

    # --- the runs ---------------------------------------------------------------------------------
    Bmax = max(sizes)
    x9 = np.linspace(1e3, 2e4, Bmax)
    shared = [Case(paper_chain(MASSES["ice"], {"x9": v}), case.road, case.force) for v in x9]
    kids = np.random.SeedSequence(2026).spawn(Bmax)
    own = [Case(case.chain, road_realisation(s, k), case.force) for k in kids]
    simulate_summaries(shared[:70], solver)  # compile / load the kernels
    simulate_summaries(own[:70], solver)

    # baselines on a shorter record, scaled to N steps
    nb_steps = 200 if args.quick else 500
    scale_np = N / nb_steps
    h = solver.h
    m = 2 * nb_steps + 1
    exc = np.empty((3, 1, m))
    exc[0, 0], exc[1, 0] = case.road.sample(0.0, 0.5 * h, m)
    exc[2, 0] = case.force.sample(0.0, 0.5 * h, m)[0]

    def numpy_batch(B):
        masses, spring, damper, forced, _, _ = pack_cases(shared[:B])
        idx = np.zeros(B, dtype=np.int64)
        return best(lambda: rk4_numpy(masses, spring, damper, forced, tuple(exc), idx, h,
                                      nb_steps, 1), 1) * scale_np  # fmt: skip

    ivp_T = 0.1 if args.quick else 0.25
    p = case.chain.pack()

    def road(t):
        x, v = case.road(np.array([t]))
        return float(x[0]), float(v[0])

    def force(t):
        return float(case.force(np.array([t]))[0][0])

    t_eval = np.arange(round(ivp_T / solver.dt) + 1) * solver.dt
    t_ivp = best(lambda: solve_adaptive(p.masses, p.spring, p.damper, p.forced, road, force,
                                        t_eval, max_step=0.25 / case.road.f_max), 1)  # fmt: skip
    t_ivp *= solver.duration / ivp_T  # one run, full length
    print(
        f"## Runs per second, full-length runs (NumPy timed on {nb_steps} steps and "
        f"solve_ivp DOP853 on {ivp_T:g} s, both scaled to {N} steps)"
    )
    hdr = (f"{'B':>6} | {'sweep (shared exc.)':>20} {'ns/step':>8} | {'Monte Carlo (own)':>18} "
           f"{'ns/step':>8} | {'NumPy batch':>12} | {'solve_ivp':>9} | {'sweep/NumPy':>11} "
           f"{'sweep/ivp':>10} {'MC/NumPy':>9} {'MC/ivp':>8}")  # fmt: skip
    print(hdr)
    print("-" * len(hdr))
    rows = {}
    for B in sizes:
        rep = 3
        ts = best(lambda B=B: simulate_summaries(shared[:B], solver), rep)
        to = best(lambda B=B: simulate_summaries(own[:B], solver), rep)
        tn = numpy_batch(B)
        rs, ro, rn, ri = B / ts, B / to, B / tn, 1.0 / t_ivp
        rows[B] = (rs, ro)
        print(f"{B:6d} | {rs:20.1f} {ts / B / N * 1e9:8.2f} | {ro:18.1f} {to / B / N * 1e9:8.2f} "
              f"| {rn:12.2f} | {ri:9.4f} | {rs / rn:11.0f} {rs / ri:10.0f} {ro / rn:9.0f} "
              f"{ro / ri:8.0f}")  # fmt: skip

    # --- one run --------------------------------------------------------------------------------
    one = best(lambda: simulate_summaries(case, solver), 20)
    gen = best(lambda: simulate(case, solver, store=False), 5)
    print(
        f"\n## One run (incl. excitation synthesis): {one * 1e3:.2f} ms "
        f"(general kernel via simulate: {gen * 1e3:.2f} ms, ratio {gen / one:.1f})"
    )

    # --- agreement ------------------------------------------------------------------------------
    fast = simulate_summaries(own[:4], solver)
    ref = simulate(own[:4], solver, store=False)
    rel = max(np.max(np.abs(fast.rms / ref.rms - 1)), np.max(np.abs(fast.energy / ref.energy - 1)))
    fs = simulate_summaries(shared[:4], solver)
    rs_ = simulate(shared[:4], solver, store=False)
    rel_s = max(np.max(np.abs(fs.rms / rs_.rms - 1)), np.max(np.abs(fs.energy / rs_.energy - 1)))
    print(
        f"## Batch vs single run, largest relative difference of RMS and energy: "
        f"{rel_s:.1e} (shared excitation), {rel:.1e} (own excitation, 20 s records)"
    )

    # --- memory ---------------------------------------------------------------------------------
    if not args.quick:
        m0, m1, m2 = peak_memory_mb(1), peak_memory_mb(1000), peak_memory_mb(10000)
        print(
            f"## Peak memory (VmHWM) of a summary sweep in a fresh process: 1 run {m0:.0f} MB "
            f"(interpreter, NumPy, numba …), 1 000 runs {m1:.0f} MB, 10 000 runs {m2:.0f} MB"
        )

    try:
        load_end = os.getloadavg()[0]
    except OSError:
        load_end = float("nan")
    Bt = max(sizes)
    rs, ro = rows[Bt]
    ideal = FLOP_PER_STEP / (nb.get_num_threads() * p1)  # every core as fast as one alone
    ns = 1e9 / rs / N
    print(f"\n## Against the targets (B = {Bt}): sweep {rs:.0f} runs/s = {ns:.2f} ns/step, "
          f"{ns / bounda:.1f}× the bound measured with all threads ({bounda:.2f} ns) and "
          f"{ns / ideal:.1f}× the bound of {nb.get_num_threads()} free cores ({ideal:.2f} ns); "
          f"Monte Carlo {ro:.0f} runs/s; one run {one * 1e3:.2f} ms; "
          f"load average {load_end:.2f} at end (other work on the machine slows every "
          f"figure)")  # fmt: skip


if __name__ == "__main__":
    main()
