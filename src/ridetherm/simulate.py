"""One or many runs of the chain: excitation on the grid → compiled RK4 → results.

A single run is a batch of one. Time is split into chunks: for each chunk the excitations are
sampled on its half-step grid, the kernel advances every run and carries its state over, so
memory is bounded by what is stored plus one chunk, whatever the length of the record.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .chain import Chain, damper_force
from .errors import InputError, SimulationError
from .excitation.harmonic import HarmonicSeries
from .integrate import (
    STATUS_NONFINITE,
    STATUS_OK,
    KernelState,
    mechanical_energy,
    rk4_kernel,
)

__all__ = ["BatchResult", "Case", "Solver", "ratio", "simulate", "summarise"]


@dataclass(frozen=True)
class Solver:
    """Fixed-step RK4 settings.

    Parameters
    ----------
    dt : float
        Output step [s]; paper §2: 0.001 s.
    steps : int
        Number of output steps; paper §2: 20 000 (20 s).
    substeps : int
        Internal RK4 steps per output step (internal step ``dt/substeps``); paper: 1.
    max_deflection : float
        Largest physically meaningful element deformation ``|D|`` [m]; a run beyond it is
        stopped as diverged. Default 1 m (assumption: no car tyre, damper or mount deforms
        by a metre).
    max_rate : float
        Largest deformation rate ``|Ḋ|`` [m/s] before a run is stopped. Default 1000 m/s
        (assumption; the paper preset's tyre reaches tens of m/s).
    chunk : int
        Output steps per time chunk (memory bound, progress granularity).
    """

    dt: float = 1e-3
    steps: int = 20_000
    substeps: int = 1
    max_deflection: float = 1.0
    max_rate: float = 1e3
    chunk: int = 16_384

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InputError("solver.dt", self.dt, "a finite step > 0 s", "the paper uses 0.001")
        for name, lo in (("steps", 1), ("substeps", 1), ("chunk", 1)):
            v = getattr(self, name)
            if not (isinstance(v, int | np.integer) and v >= lo):
                raise InputError(f"solver.{name}", v, f"an integer >= {lo}")
        for name in ("max_deflection", "max_rate"):
            v = getattr(self, name)
            if not (v > 0):  # inf allowed: no bound
                raise InputError(f"solver.{name}", v, "> 0")

    @property
    def duration(self) -> float:
        """Record length ``steps · dt`` [s]."""
        return self.steps * self.dt

    @property
    def h(self) -> float:
        """Internal step [s]."""
        return self.dt / self.substeps

    def time(self) -> np.ndarray:
        """Output times ``t_k = k·dt``, ``k = 0 … steps`` [s] (no accumulated drift)."""
        return np.arange(self.steps + 1) * self.dt


@dataclass(frozen=True)
class Case:
    """The physics of one run: the chain and its two excitations.

    Parameters
    ----------
    chain : Chain
    road : HarmonicSeries
        Road profile ``q0(t)`` [m].
    force : HarmonicSeries
        Powertrain force ``F_in(t)`` [N] on ``chain.forced``.
    """

    chain: Chain
    road: HarmonicSeries
    force: HarmonicSeries

    def check_grid(self, solver: Solver) -> None:
        """Refuse excitation above the Nyquist frequency ``1/(2 dt)`` of the output grid."""
        nyq = 0.5 / solver.dt
        where = f"<= the Nyquist frequency 1/(2 dt) = {nyq:g} Hz of solver.dt = {solver.dt:g} s"
        if self.road.f_max > nyq * (1 + 1e-12):
            raise InputError("road.f_max", round(self.road.f_max, 6), where,
                             f"set solver.dt <= {0.5 / self.road.f_max:.3g} s or lower "
                             "road.f_max")  # fmt: skip
        if self.force.f_max > nyq * (1 + 1e-12):
            raise InputError("powertrain.rpm", f"highest harmonic {self.force.f_max:.6g} Hz",
                             where, f"set solver.dt <= {0.5 / self.force.f_max:.3g} s or lower "
                             "powertrain.rpm (or the order basis)")  # fmt: skip


@dataclass(frozen=True)
class BatchResult:
    """Results of a batch of runs on one time grid.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Output times [s].
    element_names, mass_names : tuple of str
    q, v : ndarray, shape (B, T, n) or None
        Mass displacements [m] and velocities [m/s] (stored runs only). A run that failed
        keeps zeros from its failure on: read ``success`` and ``fail_time`` first.
    power : ndarray, shape (B, T, n) or None
        Dissipated power ``P_i = F_damp,i Ḋ_i`` [W] at the output samples (eq. 9).
    q0, q0_dot, f_in : ndarray, shape (B, T) or None
        Excitations at the output samples: road [m], road rate [m/s], powertrain force [N].
    rms : ndarray, shape (B, n)
        RMS of the sampled power [W] (paper Table 3), over the ``steps + 1`` output samples
        ``t_k = k dt``, ``k = 0 … steps`` (``t = 0`` included: the zero initial state against
        the road's rate there).
    mean : ndarray, shape (B, n)
        Mean of the same samples [W]: the heat rate that warms the part, from the same
        estimator as ``rms``.
    energy : ndarray, shape (B, n)
        Dissipated energy ``∫ P_i dt`` [J], integrated inside the RK4 step (the integral that
        closes the energy balance). At a converged step ``energy ≈ mean · duration``; where the
        step is not converged (the paper's suspension at 1 ms) the two part, and the step
        check shows by how much.
    work_in : ndarray, shape (B,)
        Work done by road and powertrain ``∫(−F_1 q̇0 + F_in q̇_forced) dt`` [J].
    mech_start, mech_end : ndarray, shape (B,)
        Kinetic plus spring energy at ``t = 0`` and at the end [J].
    residual : ndarray, shape (B,)
        Energy-balance residual ``work_in − Σ energy − (mech_end − mech_start)`` [J] (SPEC §5).
    success : ndarray of bool, shape (B,)
    messages : tuple of str
        ``"ok"`` or why and when a run stopped. Statistics of failed runs are NaN internally;
        writers never emit them as data (check ``success``).
    fail_time : ndarray, shape (B,)
        Time of failure [s] (NaN for successful runs).
    fail_element : ndarray of int, shape (B,)
    """

    t: np.ndarray
    element_names: tuple[str, ...]
    mass_names: tuple[str, ...]
    rms: np.ndarray
    energy: np.ndarray
    mean: np.ndarray
    work_in: np.ndarray
    mech_start: np.ndarray
    mech_end: np.ndarray
    residual: np.ndarray
    success: np.ndarray
    messages: tuple[str, ...]
    fail_time: np.ndarray
    fail_element: np.ndarray
    q: np.ndarray | None = None
    v: np.ndarray | None = None
    power: np.ndarray | None = None
    q0: np.ndarray | None = None
    q0_dot: np.ndarray | None = None
    f_in: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def relative_residual(self) -> np.ndarray:
        """``|residual| / Σ energy`` [-] (NaN where nothing is dissipated or the run failed)."""
        return ratio(np.abs(self.residual), np.sum(self.energy, axis=-1))

    def raise_on_failure(self) -> None:
        """Raise :class:`SimulationError` with the first failed run's message."""
        if not np.all(self.success):
            b = int(np.flatnonzero(~self.success)[0])
            raise SimulationError(self.messages[b])


def ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` elementwise, NaN where ``den`` is zero or either is NaN (no warning).

    Printed and reported as "—"; never written as data.
    """
    num, den = np.broadcast_arrays(np.asarray(num, dtype=float), np.asarray(den, dtype=float))
    out = np.full(num.shape, np.nan)
    np.divide(num, den, out=out, where=(den != 0) & np.isfinite(den) & np.isfinite(num))
    return out


def _messages(state: KernelState, names: tuple[str, ...], solver: Solver, offset: int = 0):
    """Why and when each run stopped (``"ok"`` for successful runs) and the failure times.

    ``offset`` is added to the run numbers in the messages (runs of a larger batch).
    """
    B = state.status.shape[0]
    messages: list[str] = []
    fail_time = np.full(B, np.nan)
    dt, k = solver.dt, solver.substeps
    for b in range(B):
        if state.status[b] == STATUS_OK:
            messages.append("ok")
            continue
        ft = state.fail_step[b] * dt
        fail_time[b] = ft
        el = names[state.fail_element[b]]
        what = (
            "its state became non-finite"
            if state.status[b] == STATUS_NONFINITE
            else f"|D| > {solver.max_deflection:g} m or |Ḋ| > {solver.max_rate:g} m/s"
        )
        messages.append(
            f"run {offset + b} diverged at t = {ft:.6g} s in element '{el}': {what}; "
            f"reduce solver.dt (now {dt:g} s) or raise solver.substeps (now {k})"
        )
    return messages, fail_time


def checked_cases(cases: Case | Sequence[Case], solver: Solver) -> list[Case]:
    """A batch as a non-empty list of cases, each checked against the solver's grid."""
    cases = [cases] if isinstance(cases, Case) else list(cases)
    if not cases:
        raise InputError("cases", 0, "at least one case")
    seen = set()
    for c in cases:
        key = (id(c.road), id(c.force))  # a sweep's runs share their excitation objects
        if key not in seen:
            seen.add(key)
            c.check_grid(solver)
    return cases


def pack_cases(cases: Sequence[Case]):
    """Parameters of a batch as arrays, and which runs share an excitation.

    Returns
    -------
    masses : ndarray, shape (B, n)
    spring, damper : ndarray, shape (B, n, n_spring), (B, n, n_damper)
        Zero-padded to the longest law in the batch.
    forced : ndarray of int, shape (B,)
    unique : list of Case
        One case per distinct (road, force) pair of objects.
    index : ndarray of int, shape (B,)
        Row of ``unique`` each run uses.
    """
    n = cases[0].chain.n
    for i, c in enumerate(cases):
        if c.chain.n != n:
            raise InputError(f"cases[{i}].chain", c.chain.n, f"{n} masses like cases[0]")
    packs = [c.chain.pack() for c in cases]
    ns = max(p.spring.shape[1] for p in packs)
    nd = max(p.damper.shape[1] for p in packs)
    B = len(cases)
    masses = np.stack([p.masses for p in packs]).astype(float, copy=False)
    forced = np.fromiter((p.forced for p in packs), dtype=np.int64, count=B)
    if all(p.spring.shape[1] == ns and p.damper.shape[1] == nd for p in packs):
        spring = np.stack([p.spring for p in packs]).astype(float, copy=False)
        damper = np.stack([p.damper for p in packs]).astype(float, copy=False)
    else:  # laws of different lengths: zero-padded
        spring = np.zeros((B, n, ns))
        damper = np.zeros((B, n, nd))
        for b, p in enumerate(packs):
            spring[b, :, : p.spring.shape[1]] = p.spring
            damper[b, :, : p.damper.shape[1]] = p.damper
    # runs that share their excitation objects share one row of the sampled excitation
    rows: dict[tuple[int, int], int] = {}
    uniq: list[Case] = []
    index = np.empty(B, dtype=np.int64)
    for b, c in enumerate(cases):
        key = (id(c.road), id(c.force))
        if key not in rows:
            rows[key] = len(uniq)
            uniq.append(c)
        index[b] = rows[key]
    return masses, spring, damper, forced, uniq, index


def simulate(
    cases: Case | Sequence[Case],
    solver: Solver = Solver(),
    *,
    store: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> BatchResult:
    """Integrate a batch of runs with the compiled RK4 kernel.

    Parameters
    ----------
    cases : Case or sequence of Case
        All chains must have the same number of masses.
    solver : Solver
        Step, length, sub-steps and divergence bounds.
    store : bool
        Keep the time histories (``q``, ``v``, ``power``, excitations). Without it only the
        summaries are kept and memory does not grow with the record length.
    progress : callable, optional
        ``progress(done_steps, total_steps)`` after each time chunk.

    Returns
    -------
    BatchResult
    """
    cases = checked_cases(cases, solver)
    masses, spring, damper, forced, uniq, index = pack_cases(cases)
    B, n = masses.shape
    E = len(uniq)
    N, k, dt, h = solver.steps, solver.substeps, solver.dt, solver.h
    state = KernelState.zeros(B, n)

    # excitation at t = 0 and the power of the (zero) initial state
    start = np.array([[x[0] for x in u.road.sample(0.0, h, 1)] for u in uniq])[index]
    q0_start, q0d_start = start[:, 0], start[:, 1]
    v_start = np.zeros((B, n))
    v_start[:, 0] = -q0d_start  # Ḋ_0 = q̇_0 − q̇0 with q̇ = 0
    p_start = damper_force(v_start, damper) * v_start
    state.sum_p[:] = p_start
    state.sum_p2[:] = p_start**2

    if store:
        q_s = np.zeros((B, N + 1, n))
        v_s = np.zeros((B, N + 1, n))
        p_s = np.zeros((B, N + 1, n))
        p_s[:, 0] = p_start
        ex_s = np.zeros((3, E, N + 1))
    for s0 in range(0, N, solver.chunk):
        nc = min(solver.chunk, N - s0)
        m = 2 * nc * k + 1
        exc = np.empty((3, E, m))
        for e, u in enumerate(uniq):
            exc[0, e], exc[1, e] = u.road.sample(s0 * dt, 0.5 * h, m)
            exc[2, e] = u.force.sample(s0 * dt, 0.5 * h, m)[0]
        chunk_store = None
        if store:
            chunk_store = tuple(np.zeros((B, nc, n)) for _ in range(3))
            ex_s[:, :, s0 : s0 + nc + 1] = exc[:, :, :: 2 * k]
        rk4_kernel(masses, spring, damper, forced, (exc[0], exc[1], exc[2]), index, h, nc, k,
                   s0, (solver.max_deflection, solver.max_rate), state, chunk_store)  # fmt: skip
        if store:
            q_s[:, s0 + 1 : s0 + nc + 1] = chunk_store[0]
            v_s[:, s0 + 1 : s0 + nc + 1] = chunk_store[1]
            p_s[:, s0 + 1 : s0 + nc + 1] = chunk_store[2]
        if progress is not None:
            progress(s0 + nc, N)
        if np.all(state.status != STATUS_OK):
            break

    ex_end = np.array([u.road.sample(N * dt, h, 1)[0][0] for u in uniq])[index]
    hist = {}
    if store:
        hist = dict(
            q=q_s, v=v_s, power=p_s, q0=ex_s[0][index], q0_dot=ex_s[1][index],
            f_in=ex_s[2][index],
        )  # fmt: skip
    return summarise(cases, solver, state, masses, spring, q0_start, ex_end, hist=hist)


def summarise(
    cases: Sequence[Case],
    solver: Solver,
    state: KernelState,
    masses: np.ndarray,
    spring: np.ndarray,
    q0_start: np.ndarray,
    q0_end: np.ndarray,
    *,
    offset: int = 0,
    hist: dict | None = None,
) -> BatchResult:
    """The results of a finished batch from the kernel's carry-over state.

    Shared by :func:`simulate` and the batch engine (:mod:`ridetherm.batch`). ``state.y`` holds
    positions then velocities (its first ``n`` columns of each half are used), ``q0_start`` and
    ``q0_end`` [m] are the road under each run at the start and the end (for the spring
    energy of the tyre), ``offset`` numbers the runs in failure messages.
    """
    B, n = masses.shape
    ny = state.y.shape[1] // 2
    ok = state.status == STATUS_OK
    # failed runs may hold huge or non-finite states: their statistics become NaN (masked by
    # `success`), so overflow there is expected and silenced; successful runs stay within
    # the solver's bounds and cannot overflow
    with np.errstate(over="ignore", invalid="ignore"):
        nan = np.where(ok, 1.0, np.nan)
        n_samples = solver.steps + 1
        rms = np.sqrt(state.sum_p2[:, :n] / n_samples) * nan[:, None]
        mean = state.sum_p[:, :n] / n_samples * nan[:, None]
        energy = state.acc[:, 1 : 1 + n] * nan[:, None]
        work_in = state.acc[:, 0] * nan
        zeros = np.zeros((B, n))
        mech_start = mechanical_energy(zeros, zeros, q0_start, masses, spring)
        mech_end = nan * mechanical_energy(
            state.y[:, :n], state.y[:, ny : ny + n], q0_end, masses, spring
        )
        residual = work_in - energy.sum(axis=1) - (mech_end - mech_start)
    messages, fail_time = _messages(state, cases[0].chain.element_names, solver, offset)
    return BatchResult(
        t=solver.time(),
        element_names=cases[0].chain.element_names,
        mass_names=cases[0].chain.mass_names,
        rms=rms,
        energy=energy,
        mean=mean,
        work_in=work_in,
        mech_start=mech_start,
        mech_end=mech_end,
        residual=residual,
        success=ok,
        messages=tuple(messages),
        fail_time=fail_time,
        fail_element=state.fail_element.copy(),
        **(hist or {}),
    )
