"""Many full-length runs at once: the batched engine, Monte Carlo over road phases, sweeps.

The paper shows one random road realisation (eq. 8) and one design. Two questions follow for a
conceptual design: how much does that one realisation tell (:func:`monte_carlo`), and how does
the heat move as the design moves (:func:`sweep`). Both are many runs of the same equations
on one time grid; :func:`simulate_summaries` runs them with the run-vectorised RK4 of
:func:`ridetherm.integrate.rk4_lanes` and keeps only the summaries (RMS, mean power, energy),
so memory does not grow with the number of runs or the record length.

Excitation of each run is synthesised in time chunks as one matrix product per group of runs
against a shared sine/cosine basis (angle addition)::

    q0_r(t)  = Σ_k [a_rk cos φ_rk] sin ω_k t + [a_rk sin φ_rk] cos ω_k t
    q̇0_r(t) = Σ_k [a_rk cos φ_rk] ω_k cos ω_k t − [a_rk sin φ_rk] ω_k sin ω_k t

so runs that share their frequencies (a Monte Carlo over phases, a sweep over speed) share
the basis; a sweep that does not touch the excitation shares the samples themselves. When
every run's road has the same frequencies, the kernel does the product itself, a lane group
and 128 steps at a time, so the road of many runs is never stored
(:class:`ridetherm.integrate.LaneRoad`).

>>> from ridetherm.scenario import paper_scenario
>>> s = paper_scenario("ice")
>>> s = s.model_copy(update={"solver": s.solver.model_copy(update={"steps": 200})})
>>> r = sweep(s, [("vehicle.x9", [5e3, 7e3])])
>>> r.rms.shape
(2, 3)
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np
from pydantic import BaseModel

from ._blas import one_blas_thread
from .chain import damper_force
from .errors import InputError
from .excitation.harmonic import HarmonicSeries
from .excitation.road import random_phases
from .integrate import (
    LANES,
    STATUS_OK,
    KernelState,
    LaneRoad,
    lane_groups,
    pack_lanes,
    rk4_lanes,
)
from .presets import TABLE3
from .scenario import Scenario, build, parse_scenario
from .simulate import (
    BatchResult,
    Case,
    Solver,
    checked_cases,
    pack_cases,
    simulate,
    summarise,
)
from .stability import precheck

__all__ = [
    "MONTECARLO_COLUMNS",
    "MonteCarloResult",
    "SweepResult",
    "monte_carlo",
    "parse_vary",
    "road_realisation",
    "simulate_summaries",
    "sweep",
    "sweep_dataset",
]

#: Runs per group when every run has its own excitation (bounds the synthesis buffers).
GROUP_OWN = 1024
#: Runs per group when all runs share one excitation.
GROUP_SHARED = 4096
#: Bytes allowed for one group's sampled excitation (sets the time chunk).
_EXC_BYTES = 48 * 2**20
#: Internal steps per time chunk of the per-family sine/cosine basis.
_BASIS_STEPS = 2048
#: Runs per block of the synthesised per-run excitation (a multiple of LANES).
_SYNTH_WIDTH = 256

#: Bytes of chunk bases (sin ω_k t, cos ω_k t) one call keeps for its later groups of runs:
#: a 20 s record at 83 harmonics needs 54 MB; beyond this the later groups recompute theirs.
_BASES_BYTES = 96 * 2**20

#: Samples per block of the angle-addition synthesis.
_BLOCK = 256
#: In-block bases per frequency set and step (a few, reused across chunks and groups).
_TAU_BASIS: dict[tuple[Any, ...], np.ndarray] = {}

Progress = Callable[[int, int], None]


# --- the engine -------------------------------------------------------------------------------


_POOL: list[ThreadPoolExecutor] = []


def _matmul_groups(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out[g] = a @ b[g]`` for every block ``g`` of runs, the blocks split over the cores
    (single-threaded BLAS in each)."""
    G = b.shape[0]
    nt = max(1, min(nb.get_num_threads(), G))
    if nt == 1:
        np.matmul(a, b, out=out)
        return
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(max_workers=nt, thread_name_prefix="ridetherm-synth"))
    edges = np.linspace(0, G, nt + 1).astype(int)
    futures = [
        _POOL[0].submit(np.matmul, a, b[lo:hi], out=out[lo:hi])
        for lo, hi in itertools.pairwise(edges.tolist())
        if hi > lo
    ]
    for f in futures:
        f.result()


def _phasors(w: np.ndarray, t0: float, hh: float, m: int) -> np.ndarray:
    """``exp(i ω_k t_j)`` at ``t_j = t0 + j hh``, shape (m, K): block starts times in-block
    offsets (angle addition), so only ``(m/L + L) K`` complex exponentials are evaluated."""
    L = min(_BLOCK, m)
    nbk = -(-m // L)
    key = (w.tobytes(), float(hh), L, "phasor")
    et = _TAU_BASIS.get(key)
    if et is None:
        et = np.exp(1j * np.multiply.outer(np.arange(L) * hh, w))
        if len(_TAU_BASIS) > 16:
            _TAU_BASIS.clear()
        _TAU_BASIS[key] = et
    eb = np.exp(1j * np.multiply.outer(t0 + np.arange(nbk) * (L * hh), w))
    return (eb[:, None, :] * et[None, :, :]).reshape(nbk * L, -1)[:m]


class _Synth:
    """Excitation of a group of runs, sampled by one matrix product per frequency family, in
    the lane layout of :func:`ridetherm.integrate.rk4_lanes` (each lane group's samples
    contiguous, so the kernel streams them)."""

    def __init__(
        self, series: Sequence[HarmonicSeries], bases: dict[Any, np.ndarray] | None = None
    ) -> None:
        #: chunk bases of :meth:`lane_road`, shared with the other groups of runs of a call
        self.bases = {} if bases is None else bases
        self.n = len(series)
        self.width = min(_SYNTH_WIDTH, lane_groups(self.n) * LANES)
        self.groups = -(-self.n // self.width)
        fams: dict[bytes, list[int]] = {}
        for b, s in enumerate(series):
            if s.frequencies.size and np.any(s.amplitudes):
                fams.setdefault(s.frequencies.tobytes(), []).append(b)
        self.families = []
        for cols in fams.values():
            s0 = series[cols[0]]
            a = np.array([series[b].amplitudes for b in cols])
            ph = np.array([series[b].phases for b in cols])
            w = 2.0 * np.pi * s0.frequencies
            # x = Σ a sin(ωt + φ) = [sin ωt, cos ωt] · [a cos φ, a sin φ], and with the same
            # basis ẋ = [sin ωt, cos ωt] · [−aω sin φ, aω cos φ]
            cv = np.concatenate([a * np.cos(ph), a * np.sin(ph)], 1)  # (runs, 2K)
            cr = np.concatenate([-a * w * np.sin(ph), a * w * np.cos(ph)], 1)
            whole = len(cols) == self.n
            coef = []
            for c in (cv, cr):
                if whole:  # (G, 2K, W): one C-ordered operand per block of W runs, zero-padded
                    c3 = np.zeros((self.groups * self.width, c.shape[1]))
                    c3[: self.n] = c
                    c3 = c3.reshape(self.groups, self.width, -1).transpose(0, 2, 1)
                else:
                    c3 = c.T  # (2K, runs of the family)
                coef.append(c3)
            both = np.ascontiguousarray(np.concatenate(coef, axis=-1))  # value, rate columns
            self.families.append((w, np.asarray(cols), np.ascontiguousarray(coef[0]), both, whole))
            if whole:  # per lane group, as LaneRoad wants it
                G = lane_groups(self.n)
                pad = [np.zeros((G * LANES, cv.shape[1])) for _ in range(2)]
                pad[0][: self.n], pad[1][: self.n] = cv, cr
                self.lane_coef = np.ascontiguousarray(
                    np.concatenate([p.reshape(G, LANES, -1).transpose(0, 2, 1) for p in pad], 2)
                )

    #: The coefficients of :meth:`lane_road` (one frequency family covering every run).
    lane_coef: np.ndarray | None = None

    def lane_road(self, t0: float, hh: float, m: int) -> LaneRoad | None:
        """The excitation at ``t0 + j hh`` for the kernel to synthesise itself (values and
        rates), or ``None`` if the runs do not all share one frequency set."""
        if self.lane_coef is None or len(self.families) != 1:
            return None
        w = self.families[0][0]
        key = (w.tobytes(), float(t0), float(hh), int(m))
        basis = self.bases.get(key)
        if basis is None:
            e = _phasors(w, t0, hh, m)
            basis = np.concatenate([e.imag, e.real], axis=1)
            if sum(b.nbytes for b in self.bases.values()) + basis.nbytes <= _BASES_BYTES:
                self.bases[key] = basis
        return LaneRoad(basis, self.lane_coef)

    def sample(self, t0: float, hh: float, m: int, rate: bool = True) -> np.ndarray:
        """Value (and with ``rate`` its time derivative) at ``t0 + j hh``, ``j = 0 … m-1``:
        shape (G, m, W), or (G, m, 2 W) with the rates beside the values in each row; run
        ``b`` at ``[b // W, :, b % W]`` (rate ``b % W + W``), padding lanes zero."""
        W = self.width
        shape = (self.groups, m, 2 * W if rate else W)
        whole = len(self.families) == 1 and self.families[0][4]
        out = np.empty(shape) if whole else np.zeros(shape)
        for w, cols, cv, both, whole in self.families:
            e = _phasors(w, t0, hh, m)  # exp(iωt), the sines and cosines by angle addition
            basis = np.concatenate([e.imag, e.real], axis=1)  # (m, 2K)
            coef = both if rate else cv
            if whole:
                _matmul_groups(basis, coef, out)
            else:
                prod = basis @ coef  # (m, runs) or (m, 2 runs): values, then rates
                n = cols.size
                out[cols // W, :, cols % W] = prod[:, :n].T
                if rate:
                    out[cols // W, :, W + cols % W] = prod[:, n:].T
        return out


def _blocked_sample(series: HarmonicSeries, t0: float, hh: float, m: int):
    """One series at ``t0 + j hh``, ``j = 0 … m-1``: value and rate, shape (m,) each.

    The blocked angle addition of :meth:`HarmonicSeries.sample` with two savings that
    matter for a single run: the in-block basis ``cos ωτ, sin ωτ`` is cached per frequency
    set and step, and the block phasors ``exp(i(ω T_b + φ))`` are one exact phasor at the
    chunk start times powers of ``exp(iωL hh)`` (relative error ≈ b ulp, below the rounding
    of ``sin(ωt)`` at ``ωt ≈ 10⁴`` rad) instead of ``2 K`` sines per block.
    """
    if series.frequencies.size == 0 or not np.any(series.amplitudes):
        return np.zeros(m), np.zeros(m)
    w = 2.0 * np.pi * series.frequencies
    K, L = w.shape[0], min(_BLOCK, m)
    key = (series.frequencies.tobytes(), float(hh), L)
    basis = _TAU_BASIS.get(key)
    if basis is None:
        wt = np.multiply.outer(w, np.arange(L) * hh)
        basis = np.concatenate([np.cos(wt), np.sin(wt)])  # (2K, L)
        if len(_TAU_BASIS) > 16:
            _TAU_BASIS.clear()
        _TAU_BASIS[key] = basis
    nb = -(-m // L)
    z = np.empty((nb, K), dtype=complex)
    z[0] = np.exp(1j * (w * t0 + series.phases))
    z[1:] = np.exp(1j * w * (L * hh))
    z = np.cumprod(z, axis=0)
    a, aw = series.amplitudes, series.amplitudes * w
    coef = np.empty((2 * nb, 2 * K))
    # x = Σ a [sin θ_b cos ωτ + cos θ_b sin ωτ],  ẋ = Σ aω [cos θ_b cos ωτ − sin θ_b sin ωτ]
    coef[:nb, :K], coef[:nb, K:] = a * z.imag, a * z.real
    coef[nb:, :K], coef[nb:, K:] = aw * z.real, -aw * z.imag
    out = coef @ basis
    return out[:nb].reshape(-1)[:m], out[nb:].reshape(-1)[:m]


def _shared(series: Sequence[HarmonicSeries]) -> bool:
    first = series[0]
    return all(s is first for s in series)


def _group(
    cases: Sequence[Case],
    solver: Solver,
    offset: int,
    bases: dict[Any, np.ndarray] | None = None,
) -> BatchResult:
    """Summaries of one group of runs with the run-vectorised kernel (or the general one);
    ``bases``: chunk bases shared by the groups of one call (see :class:`_Synth`)."""
    masses, spring, damper, forced, _, _ = pack_cases(cases)
    B, n = masses.shape
    params = pack_lanes(masses, spring, damper, forced)
    if params is None:  # beyond 3 masses / cubic springs / quadratic dampers: general kernel
        return simulate(list(cases), solver, store=False)

    N, k, dt, h = solver.steps, solver.substeps, solver.dt, solver.h
    roads = [c.road for c in cases]
    forces = [c.force for c in cases]
    one_road, one_force = _shared(roads), _shared(forces)
    road0, force0 = roads[0], forces[0]
    road_s = None if one_road else _Synth(roads, bases)
    force_s = None if one_force else _Synth(forces)
    state = KernelState.zeros(B, 3)
    if one_road:
        q0_start, q0d_start = (np.full(B, x[0]) for x in road0.sample(0.0, h, 1))
        q0_end = np.full(B, road0.sample(N * dt, h, 1)[0][0])
    else:
        first = road_s.sample(0.0, h, 1)[:, 0, :]  # (G, 2 W)
        W = road_s.width
        q0_start = first[:, :W].reshape(-1)[:B]
        q0d_start = first[:, W:].reshape(-1)[:B]
        q0_end = road_s.sample(N * dt, h, 1, rate=False).reshape(-1)[:B]
    # t = 0: zero state, so only the tyre moves relative to the road (as in simulate)
    v_start = np.zeros((B, n))
    v_start[:, 0] = -q0d_start
    p_start = damper_force(v_start, damper) * v_start
    state.sum_p[:, :n] = p_start
    state.sum_p2[:, :n] = p_start**2

    # time chunk: sampled excitation of the group within _EXC_BYTES, synthesis basis small
    cols = (1 if one_road else 2 * B) + (1 if one_force else B)
    chunk = min(solver.chunk, _EXC_BYTES // (8 * cols * 2 * k))
    if not (one_road and one_force):
        chunk = min(chunk, _BASIS_STEPS // k)
    chunk = max(1, chunk)
    for s0 in range(0, N, chunk):
        nc = min(chunk, N - s0)
        m = 2 * nc * k + 1
        t0, hh = s0 * dt, 0.5 * h
        with one_blas_thread():  # synthesis and kernel take turns on the cores
            if one_road:
                road = np.stack(_blocked_sample(road0, t0, hh, m), axis=1)[None]  # (1, m, 2)
            else:  # synthesised in the kernel if it can be, else here
                road = road_s.lane_road(t0, hh, m) or road_s.sample(t0, hh, m)
            if one_force:
                fin = _blocked_sample(force0, t0, hh, m)[0]
            else:
                fin = force_s.sample(t0, hh, m, rate=False)
        rk4_lanes(params, (road, fin), h, nc, k, s0, (solver.max_deflection, solver.max_rate),
                  n, state)  # fmt: skip
        if np.all(state.status != STATUS_OK):
            break

    return summarise(cases, solver, state, masses, spring, q0_start, q0_end, offset=offset)


def _iter_groups(
    cases: Sequence[Case], solver: Solver, group: int | None
) -> Iterator[tuple[int, BatchResult]]:
    B = len(cases)
    if group is None:
        shared = _shared([c.road for c in cases]) and _shared([c.force for c in cases])
        group = GROUP_SHARED if shared else GROUP_OWN
    bases: dict[Any, np.ndarray] = {}  # the groups' shared chunk bases, for this call only
    for g0 in range(0, B, group):
        yield g0, _group(cases[g0 : g0 + group], solver, g0, bases)


def _concat(parts: Sequence[BatchResult]) -> BatchResult:
    p0 = parts[0]
    cat = {
        name: np.concatenate([getattr(p, name) for p in parts])
        for name in ("rms", "energy", "mean", "work_in", "mech_start", "mech_end", "residual",
                     "success", "fail_time", "fail_element")
    }  # fmt: skip
    return BatchResult(
        t=p0.t,
        element_names=p0.element_names,
        mass_names=p0.mass_names,
        messages=tuple(m for p in parts for m in p.messages),
        **cat,
    )


def simulate_summaries(
    cases: Case | Sequence[Case],
    solver: Solver = Solver(),  # noqa: B008 - frozen, as in simulate()
    *,
    group: int | None = None,
    progress: Progress | None = None,
) -> BatchResult:
    """Summaries of a batch of runs: the same numbers as ``simulate(..., store=False)``, fast.

    Runs go through the run-vectorised RK4 (:func:`ridetherm.integrate.rk4_lanes`) in groups;
    each run has its own parameters and excitation, and runs whose excitation objects are all
    the same one (a design sweep) share the sampled excitation. Chains the vectorised kernel
    does not cover (more than three masses, springs above cubic, dampers beyond the
    quadratic-sign law) go through :func:`ridetherm.simulate.simulate`.

    Parameters
    ----------
    cases : Case or sequence of Case
        All with the same number of masses.
    solver : Solver
    group : int, optional
        Runs per group (memory and progress granularity). Default: 4096 with a shared
        excitation, 1024 otherwise.
    progress : callable, optional
        ``progress(done_runs, total_runs)`` after each group.

    Returns
    -------
    BatchResult
        Without time histories. A diverged run is marked (``success``, ``messages``) and the
        others are kept.
    """
    cases = checked_cases(cases, solver)
    parts = []
    for g0, part in _iter_groups(cases, solver, group):
        parts.append(part)
        if progress is not None:
            progress(g0 + len(part.success), len(cases))
    return parts[0] if len(parts) == 1 else _concat(parts)


# --- Monte Carlo over the road phases -----------------------------------------------------------


@dataclass(frozen=True)
class MonteCarloResult:
    """Summaries of ``runs`` road realisations of one scenario (phases eq. 8 redrawn per run).

    Attributes
    ----------
    scenario : Scenario
        The scenario; its own road seed gives the single (paper-style) realisation.
    seed : int
        Entropy of the root ``numpy.random.SeedSequence``; run ``i`` uses its child ``i``
        (``SeedSequence(seed).spawn(runs)[i]``), so the first runs of a larger study are the
        runs of a smaller one.
    element_names : tuple of str
    rms, mean, energy : ndarray, shape (runs, n)
        RMS power [W], mean power [W], dissipated energy [J] of each run (NaN if it failed).
    success : ndarray of bool, shape (runs,)
    messages : tuple of str
    reference : dict of str to ndarray
        ``"rms"``, ``"mean"``, ``"energy"`` of the single realisation with the scenario's own
        seed, shape (n,) each.
    """

    scenario: Scenario
    seed: int
    element_names: tuple[str, ...]
    rms: np.ndarray
    mean: np.ndarray
    energy: np.ndarray
    success: np.ndarray
    messages: tuple[str, ...]
    reference: dict[str, np.ndarray]
    warnings: tuple[str, ...] = ()

    @property
    def runs(self) -> int:
        return int(self.success.shape[0])

    def statistics(self, quantity: str = "rms") -> dict[str, np.ndarray]:
        """Distribution of ``quantity`` (``"rms"``, ``"mean"``, ``"energy"``) per element.

        Returns
        -------
        dict
            ``mean``, ``std`` (ddof = 1), ``p2.5`` and ``p97.5`` (the 95 % interval in which
            one realisation falls), ``mean_ci_low``/``mean_ci_high`` (95 % confidence interval
            of the mean, normal approximation), ``reference`` (the scenario's own realisation)
            and ``reference_percentile`` [%] (where it falls among the runs), each shape (n,).
            Over successful runs only.
        """
        if quantity not in ("rms", "mean", "energy"):
            raise InputError("quantity", quantity, "'rms', 'mean' or 'energy'")
        x = getattr(self, quantity)[self.success]
        ref = self.reference[quantity]
        nr = x.shape[0]
        mean = x.mean(axis=0) if nr else np.full(len(self.element_names), np.nan)
        std = x.std(axis=0, ddof=1) if nr > 1 else np.full_like(mean, np.nan)
        half = 1.959963984540054 * std / math.sqrt(max(nr, 1))
        lo, hi = (np.percentile(x, q, axis=0) if nr else mean for q in (2.5, 97.5))
        pct = 100.0 * np.mean(x <= ref, axis=0) if nr else np.full_like(mean, np.nan)
        return {"mean": mean, "std": std, "p2.5": lo, "p97.5": hi,
                "mean_ci_low": mean - half, "mean_ci_high": mean + half,
                "reference": ref, "reference_percentile": pct}  # fmt: skip

    def paper_values(self) -> dict[str, float]:
        """The paper's Table 3 RMS [W] per element, for a paper vehicle (else empty)."""
        if self.scenario.vehicle.kind != "paper":
            return {}
        return dict(TABLE3.get(self.scenario.label, {}))

    def rows(self) -> list[dict[str, object]]:
        """One row per quantity and element (``montecarlo.csv``)."""
        rows: list[dict[str, object]] = []
        paper = self.paper_values()
        for quantity, unit in (("rms", "W"), ("mean", "W"), ("energy", "J")):
            st = self.statistics(quantity)
            x = getattr(self, quantity)[self.success]
            for i, el in enumerate(self.element_names):
                row: dict[str, object] = {"quantity": quantity, "unit": unit, "element": el,
                                          "runs": int(self.success.sum())}  # fmt: skip
                row.update({k: float(v[i]) for k, v in st.items()})
                pv = paper.get(el) if quantity == "rms" else None
                row["paper_table3"] = float(pv) if pv is not None else ""
                row["paper_table3_percentile"] = (
                    float(100.0 * np.mean(x[:, i] <= pv)) if pv is not None and x.size else ""
                )
                rows.append(row)
        return rows


MONTECARLO_COLUMNS = (
    "quantity", "unit", "element", "runs", "mean", "std", "p2.5", "p97.5", "mean_ci_low",
    "mean_ci_high", "reference", "reference_percentile", "paper_table3",
    "paper_table3_percentile",
)  # fmt: skip


_ROAD_BASE: dict[str, Any] = {}


def road_realisation(s: Scenario, seed: np.random.SeedSequence | int) -> HarmonicSeries:
    """The scenario's road with its phases drawn from ``seed`` (eq. 8), all else unchanged.

    Equal to ``s.road`` rebuilt with ``seed`` (``paper_road(..., seed=seed)`` and likewise for
    ISO 8608), without recomputing frequencies and amplitudes.
    """
    if s.road.kind not in ("paper", "iso8608"):
        raise InputError("road.kind", s.road.kind, "'paper' or 'iso8608' (a road with random "
                         "phases) for a Monte Carlo study", "use a random road law")  # fmt: skip
    key = s.road.model_dump_json()
    if _ROAD_BASE.get("key") != key:
        _ROAD_BASE.update(key=key, series=s.road.series())
    base = _ROAD_BASE["series"]
    return HarmonicSeries(base.frequencies, base.amplitudes, random_phases(s.road.harmonics, seed))


def monte_carlo(
    s: Scenario,
    runs: int,
    *,
    seed: int | None = None,
    progress: Progress | None = None,
    unsafe: bool = False,
) -> MonteCarloResult:
    """Summaries of ``runs`` road realisations: independent, reproducible phase streams.

    Parameters
    ----------
    s : Scenario
        With a random road (``paper`` or ``iso8608``).
    runs : int
        Number of realisations (≥ 2).
    seed : int, optional
        Root seed; default the scenario's ``road.seed``. Run ``i`` draws its phases from
        ``numpy.random.SeedSequence(seed).spawn(runs)[i]``.
    progress : callable, optional
        ``progress(done_runs, total_runs)``.
    unsafe : bool
        Run even if the stability pre-check refuses the step. One pre-check covers every
        realisation: the phases change neither the linearisation nor the response bound.
    """
    if not (isinstance(runs, int | np.integer) and runs >= 2):
        raise InputError("--runs", runs, "an integer >= 2")
    case, solver = build(s)
    check = precheck(case, solver, unsafe=unsafe)
    root = int(s.road.seed if seed is None else seed)
    if root < 0:
        raise InputError("--seed", root, "an integer >= 0")
    ref = simulate_summaries(case, solver)
    ref.raise_on_failure()  # the scenario's own road must run, or there is nothing to place
    # child i of SeedSequence(root).spawn(runs), made group by group so that memory does not
    # grow with the number of runs
    parts = []
    bases: dict[Any, np.ndarray] = {}  # chunk bases, the same for every group
    for g0 in range(0, int(runs), GROUP_OWN):
        kids = [np.random.SeedSequence(root, spawn_key=(i,))
                for i in range(g0, min(int(runs), g0 + GROUP_OWN))]  # fmt: skip
        cases = [Case(case.chain, road_realisation(s, c), case.force) for c in kids]
        parts.append(_group(cases, solver, g0, bases))
        if progress is not None:
            progress(g0 + len(cases), int(runs))
    res = parts[0] if len(parts) == 1 else _concat(parts)
    return MonteCarloResult(
        scenario=s,
        seed=root,
        element_names=res.element_names,
        rms=res.rms,
        mean=res.mean,
        energy=res.energy,
        success=res.success,
        messages=res.messages,
        reference={"rms": ref.rms[0], "mean": ref.mean[0], "energy": ref.energy[0]},
        warnings=tuple(check.warnings),
    )


# --- sweeps -------------------------------------------------------------------------------------


#: Values per swept field (each is validated through the schema; 10⁵ take ≈10 s to check).
MAX_VALUES = 100_000


def parse_vary(text: str) -> tuple[str, np.ndarray]:
    """``"powertrain.rpm=800:6000:53"`` → ``("powertrain.rpm", linspace(800, 6000, 53))``.

    Also ``"field=v1,v2,v3"`` (explicit values) and ``"field=v"``.
    """
    if "=" not in text:
        raise InputError("--vary", text, "FIELD=START:STOP:COUNT or FIELD=V1,V2,…",
                         "e.g. --vary powertrain.rpm=800:6000:53")  # fmt: skip
    name, spec = (x.strip() for x in text.split("=", 1))
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            vals = np.linspace(a, b, n)
        else:
            vals = np.array([float(v) for v in spec.split(",") if v.strip()])
    except ValueError:
        raise InputError(f"--vary {name}", spec, "START:STOP:COUNT (COUNT an integer >= 1) or "
                         "a comma-separated list of numbers") from None  # fmt: skip
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise InputError(f"--vary {name}", spec, "finite numbers")
    if vals.size > MAX_VALUES:
        raise InputError(f"--vary {name}", spec, f"at most {MAX_VALUES} values per field",
                         "use a coarser grid, or split the sweep")  # fmt: skip
    return name, vals


def _get(s: Any, path: str) -> Any:
    obj = s
    for part in path.split("."):
        if not isinstance(obj, BaseModel) or part not in type(obj).model_fields:
            return _MISSING
        obj = getattr(obj, part)
    return obj


_MISSING = object()


def _set(data: dict, path: str, value: Any) -> None:
    parts = path.split(".")
    d = data
    for p in parts[:-1]:
        d = d[p]
    d[parts[-1]] = value


def _check_field(s: Scenario, name: str, vals: np.ndarray) -> np.ndarray:
    cur = _get(s, name)
    if cur is _MISSING:
        raise InputError("--vary", name, "a field of the scenario (dotted path, e.g. "
                         "powertrain.rpm, vehicle.x9, road.speed)",
                         "check the spelling against docs/scenario-format.md")  # fmt: skip
    if name.split(".")[0] in ("solver", "analysis", "name", "description"):
        raise InputError("--vary", name, "a field outside solver and analysis (the runs of one "
                         "sweep share one time grid)")  # fmt: skip
    if isinstance(cur, bool) or not isinstance(cur, int | float):
        raise InputError("--vary", name, f"a numeric field (it holds {type(cur).__name__})")
    if isinstance(cur, int):
        if not np.all(vals == np.round(vals)):
            raise InputError(f"--vary {name}", vals.tolist(), "whole numbers (an integer field)")
        return vals.astype(np.int64)
    return vals.astype(float)


@dataclass(frozen=True)
class SweepResult:
    """Summaries over a grid of one or two scenario fields.

    Attributes
    ----------
    scenario : Scenario
        The base scenario.
    fields : tuple of str
        Dotted field paths varied, e.g. ``("powertrain.rpm", "road.speed")``.
    values : tuple of ndarray
        Grid of each field, in the field's SI unit.
    units : tuple of str
    element_names : tuple of str
    rms, mean, energy : ndarray, shape (*grid, n)
        RMS power [W], mean power [W], energy [J]; NaN where a run failed or did not run.
    success : ndarray of bool, shape grid
        Run finished and did not diverge.
    done : ndarray of bool, shape grid
        Run was carried out (False only after an interruption).
    messages : ndarray of str, shape grid
    complete : bool
        Every run was carried out.
    """

    scenario: Scenario
    fields: tuple[str, ...]
    values: tuple[np.ndarray, ...]
    units: tuple[str, ...]
    element_names: tuple[str, ...]
    rms: np.ndarray
    mean: np.ndarray
    energy: np.ndarray
    success: np.ndarray
    done: np.ndarray
    messages: np.ndarray
    complete: bool
    warnings: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)


def _unit(s: Scenario, path: str) -> str:
    parts = path.split(".")
    obj: Any = s
    for p in parts[:-1]:
        obj = getattr(obj, p)
    info = type(obj).model_fields[parts[-1]]
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    return str(extra.get("unit", ""))


def _varied(s: Scenario, name: str, vals: np.ndarray) -> list[Any]:
    """Each value validated by the schema (in the field's SI unit after validation)."""
    out = []
    data = s.model_dump(mode="python")
    for v in vals:
        _set(data, name, v.item())
        try:
            out.append(_get(parse_scenario(data), name))
        except InputError as e:
            raise InputError(
                f"--vary {name}", v.item(), e.allowed, e.fix or "narrow the range"
            ) from None
    return out


def _with(s: Scenario, updates: dict[str, Any]) -> Scenario:
    """``s`` with validated field values replaced by dotted path (nested ``model_copy``)."""

    def rec(model: Any, items: dict[tuple[str, ...], Any]) -> Any:
        upd: dict[str, Any] = {}
        groups: dict[str, dict[tuple[str, ...], Any]] = {}
        for path, v in items.items():
            if len(path) == 1:
                upd[path[0]] = v
            else:
                groups.setdefault(path[0], {})[path[1:]] = v
        for head, sub in groups.items():
            upd[head] = rec(getattr(model, head), sub)
        return model.model_copy(update=upd)

    return rec(s, {tuple(k.split(".")): v for k, v in updates.items()})


def _precheck_corners(cases, shape, names, grids, solver, unsafe) -> tuple[str, ...]:
    """Stability pre-check at the corners and the centre of the grid (not at every point).

    A pre-check costs milliseconds, a grid may hold 10⁴ points: the corners hold the extreme
    combinations of the varied values, where the fastest modes and the largest responses
    are expected (an assumption, not a guarantee — the kernel's divergence detection still
    marks any run that fails).
    """
    corners = {tuple(c) for c in np.ndindex(*(2,) * len(shape))}
    points = {tuple(0 if c == 0 else n - 1 for c, n in zip(cor, shape, strict=True))
              for cor in corners} | {tuple(n // 2 for n in shape)}  # fmt: skip
    seen: dict[str, list[str]] = {}
    for idx in sorted(points):
        where = ", ".join(f"{n} = {g[i]:g}" for n, g, i in zip(names, grids, idx, strict=True))
        try:
            rep = precheck(cases[int(np.ravel_multi_index(idx, shape))], solver, unsafe=unsafe)
        except InputError as e:
            raise InputError(f"solver.dt (at {where})", e.value, e.allowed, e.fix) from None
        for w in rep.warnings:
            seen.setdefault(w, []).append(where)
    warnings = [
        w if len(at) == len(points) else f"{w} (at {'; '.join(at)})" for w, at in seen.items()
    ]
    return tuple(warnings)


def sweep(
    s: Scenario,
    vary: Sequence[tuple[str, Sequence[float] | np.ndarray]],
    *,
    progress: Progress | None = None,
    group: int | None = None,
    unsafe: bool = False,
) -> SweepResult:
    """Run a scenario over a grid of one or two numeric fields (summaries only).

    Parameters
    ----------
    s : Scenario
    vary : sequence of (str, array)
        One or two ``(dotted field, values)``; e.g. ``[("powertrain.rpm", np.linspace(800,
        6000, 53)), ("road.speed", np.linspace(10, 40, 7))]``. Each value is validated by the
        scenario schema. Fields of ``solver`` and ``analysis`` cannot be varied.
    progress : callable, optional
        ``progress(done_runs, total_runs)``.
    unsafe : bool
        Run even if the stability pre-check refuses the step at a corner of the grid.

    Returns
    -------
    SweepResult
        If interrupted (``KeyboardInterrupt``), the exception carries the partial result as
        ``exc.partial`` (``complete=False``, unfinished runs NaN with ``done=False``).
    """
    if not 1 <= len(vary) <= 2:
        raise InputError("--vary", len(vary), "one or two fields")
    names = [str(n) for n, _ in vary]
    if len(set(names)) != len(names):
        raise InputError("--vary", names, "distinct fields")
    grids = [_check_field(s, n, np.asarray(v, dtype=float).reshape(-1)) for n, v in vary]
    validated = [_varied(s, n, g) for n, g in zip(names, grids, strict=True)]
    shape = tuple(len(g) for g in grids)
    base_case, solver = build(s)
    # physics objects built once per distinct value of the fields varied in each part, so the
    # parts a sweep does not touch are shared objects (and the excitation is sampled once)
    parts: dict[str, tuple[str, Callable[[Any], Any], Any]] = {
        "vehicle": ("chain", lambda m: m.chain(), base_case.chain),
        "road": ("road", lambda m: m.series(), base_case.road),
        "powertrain": ("force", lambda m: m.series(), base_case.force),
    }
    cache: dict[tuple[str, tuple[Any, ...]], Any] = {}
    cases = []
    for idx in np.ndindex(*shape):
        upd = {n: validated[a][i] for a, (n, i) in enumerate(zip(names, idx, strict=True))}
        built = {}
        for head, (key, make, base) in parts.items():
            mine = {n: v for n, v in upd.items() if n.split(".")[0] == head}
            if not mine:
                built[key] = base
                continue
            ck = (head, tuple(mine.values()))
            if ck not in cache:
                cache[ck] = make(getattr(_with(s, mine), head))
            built[key] = cache[ck]
        case = Case(built["chain"], built["road"], built["force"])
        case.check_grid(solver)
        cases.append(case)
    warnings = _precheck_corners(cases, shape, names, grids, solver, unsafe)

    B = len(cases)
    n = base_case.chain.n
    rms = np.full((B, n), np.nan)
    mean = np.full((B, n), np.nan)
    energy = np.full((B, n), np.nan)
    success = np.zeros(B, dtype=bool)
    done = np.zeros(B, dtype=bool)
    messages = np.full(B, "not run", dtype=object)

    def result(complete: bool) -> SweepResult:
        return SweepResult(
            scenario=s,
            fields=tuple(names),
            values=tuple(np.asarray(g) for g in grids),
            units=tuple(_unit(s, nm) for nm in names),
            element_names=base_case.chain.element_names,
            rms=rms.reshape(*shape, n),
            mean=mean.reshape(*shape, n),
            energy=energy.reshape(*shape, n),
            success=success.reshape(shape),
            done=done.reshape(shape),
            messages=messages.reshape(shape).astype(str),
            complete=complete,
            warnings=warnings,
        )

    try:
        for g0, r in _iter_groups(cases, solver, group):
            sl = slice(g0, g0 + len(r.success))
            rms[sl], mean[sl], energy[sl] = r.rms, r.mean, r.energy
            success[sl], done[sl] = r.success, True
            messages[sl] = r.messages
            if progress is not None:
                progress(sl.stop, B)
    except KeyboardInterrupt as e:
        e.partial = result(False)  # type: ignore[attr-defined]
        raise
    return result(True)


def sweep_dataset(r: SweepResult) -> Any:
    """The sweep as an ``xarray.Dataset``: one coordinate per field plus ``element``.

    Variables ``rms_W``, ``mean_W``, ``energy_J`` (NaN where a run failed or did not run),
    ``success`` and ``done`` (0/1) and ``message``; attributes name the scenario, the units and
    ``complete`` (1, or 0 for an interrupted sweep).
    """
    import xarray as xr

    dims = (*r.fields, "element")
    coords: dict[str, Any] = {
        f: xr.Variable(f, v, attrs={"units": u})
        for f, v, u in zip(r.fields, r.values, r.units, strict=True)
    }
    coords["element"] = list(r.element_names)
    ds = xr.Dataset(
        {
            "rms_W": (dims, r.rms, {"units": "W", "long_name": "RMS dissipated power (eq. 9)"}),
            "mean_W": (dims, r.mean, {"units": "W", "long_name": "mean dissipated power"}),
            "energy_J": (dims, r.energy, {"units": "J", "long_name": "dissipated energy"}),
            "success": (
                r.fields,
                r.success.astype(np.int8),
                {"long_name": "1 if the run succeeded"},
            ),
            "done": (
                r.fields,
                r.done.astype(np.int8),
                {"long_name": "1 if the run was carried out"},
            ),
            "message": (r.fields, r.messages.astype(str)),
        },
        coords=coords,
        attrs={
            "title": f"ridetherm sweep of {r.scenario.name}",
            "scenario": r.scenario.name,
            "varied": ", ".join(r.fields),
            "complete": int(r.complete),
            "solver_dt_s": r.scenario.solver.dt,
            "solver_steps": r.scenario.solver.steps,
        },
    )
    return ds
