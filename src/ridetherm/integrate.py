"""Time integration of the chain: compiled fixed-step RK4 over a batch, NumPy reference, adaptive.

The paper integrates eq. 3 with classic fourth-order Runge–Kutta, ``dt = 1 ms``, 20 000 steps,
zero initial state (paper §2). Here the state of every run is extended by ``1 + n`` integrals::

    W_in   = ∫ (−F_0 q̇0 + F_in q̇_forced) dt        work done by road and powertrain [J]
    E_i    = ∫ F_damp,i Ḋ_i dt                        energy dissipated in element i    [J]

integrated inside the same RK4 step, so the energy-balance residual (SPEC §5) shrinks with the
method's order. The excitations are known functions of time and are sampled once per time
chunk on the half-step grid ``t0 + j h/2`` before the loop; the loop sees only arrays.

Sub-steps: with ``substeps = k`` the internal step is ``h = dt/k`` and one sample is kept every
``dt`` (SPEC §4).

Three integrators share one set of equations (the NumPy functions of :mod:`ridetherm.chain`;
the kernel below is tested equal to them):

* :func:`rk4_kernel` — compiled with numba, parallel over runs, ``cache=True``;
* :func:`rk4_numpy` — plain NumPy, vectorised over runs, the tests' reference;
* :func:`solve_adaptive` — ``scipy.integrate.solve_ivp`` (DOP853), the cross-check.

For large batches of chains of up to three masses (cubic springs, linear plus quadratic-sign
dampers — the paper's model and the quarter car) :func:`rk4_lanes` runs the same RK4 with the
runs laid side by side: each group of :data:`LANES` runs keeps its state, parameters and
excitation samples in one flat local buffer at fixed offsets, so the compiler vectorises the
arithmetic across runs; the RK4 stages run as short loops over the lanes, and the paper's
layout (force on the top mass) is compiled as its own case. :func:`pack_lanes` packs a batch
for it (or says it does not fit).
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np
from scipy.integrate import solve_ivp

from ._blas import one_blas_thread
from .chain import damper_force, element_energy, spring_force

__all__ = [
    "LANES",
    "STATUS_BOUND",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "KernelState",
    "lane_groups",
    "lane_layout",
    "lane_topology",
    "pack_lanes",
    "rk4_kernel",
    "rk4_lanes",
    "rk4_numpy",
    "solve_adaptive",
]

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_BOUND = 2


@dataclass
class KernelState:
    """Mutable carry-over between time chunks of one batch (internal to a run).

    Attributes
    ----------
    y : ndarray, shape (B, 2n)
        Positions ``q`` [m] then velocities ``q̇`` [m/s].
    acc : ndarray, shape (B, 1 + n)
        ``W_in`` [J] then ``E_i`` [J].
    sum_p, sum_p2 : ndarray, shape (B, n)
        Sums of the sampled power [W] and its square [W²] over output samples.
    status : ndarray, shape (B,)
        0 ok, 1 non-finite state, 2 beyond the physical bound.
    fail_step : ndarray, shape (B,)
        Output-step index at which the run failed (−1 if it did not).
    fail_element : ndarray, shape (B,)
        Element index that left the range first (−1 if none).
    """

    y: np.ndarray
    acc: np.ndarray
    sum_p: np.ndarray
    sum_p2: np.ndarray
    status: np.ndarray
    fail_step: np.ndarray
    fail_element: np.ndarray

    @classmethod
    def zeros(cls, batch: int, n: int) -> KernelState:
        return cls(
            y=np.zeros((batch, 2 * n)),
            acc=np.zeros((batch, 1 + n)),
            sum_p=np.zeros((batch, n)),
            sum_p2=np.zeros((batch, n)),
            status=np.zeros(batch, dtype=np.int64),
            fail_step=np.full(batch, -1, dtype=np.int64),
            fail_element=np.full(batch, -1, dtype=np.int64),
        )


# --- compiled kernel --------------------------------------------------------------------------


@nb.njit(cache=True, inline="always")
def _poly_spring(D, k, i):  # pragma: no cover - compiled
    ns = k.shape[1]
    out = 0.0
    for p in range(ns - 1, -1, -1):
        out = (out + k[i, p]) * D
    return out


@nb.njit(cache=True, inline="always")
def _poly_damper(V, c, i):  # pragma: no cover - compiled
    nd = c.shape[1]
    a = abs(V)
    out = 0.0
    for p in range(nd - 1, -1, -1):
        out = out * a + c[i, p]
    return out * V


@nb.njit(cache=True)
def _deriv(y, q0, q0d, fin, m, k, c, forced, dy, dacc, F):  # pragma: no cover - compiled
    """dy/dt and d(acc)/dt of the extended state (eqs. 1–3 and 9)."""
    n = m.shape[0]
    for i in range(n):
        if i == 0:
            D = y[0] - q0
            V = y[n] - q0d
        else:
            D = y[i] - y[i - 1]
            V = y[n + i] - y[n + i - 1]
        fd = _poly_damper(V, c, i)
        F[i] = _poly_spring(D, k, i) + fd
        dacc[1 + i] = fd * V
    for j in range(n):
        up = F[j + 1] if j + 1 < n else 0.0
        f = up - F[j]
        if j == forced:
            f += fin
        dy[j] = y[n + j]
        dy[n + j] = f / m[j]
    dacc[0] = -F[0] * q0d + fin * y[n + forced]


@nb.njit(cache=True, parallel=True)
def _rk4_chunk(
    masses,
    spring,
    damper,
    forced,
    exc_q0,
    exc_q0d,
    exc_fin,
    exc_index,
    h,
    n_out,
    substeps,
    step0,
    bound_d,
    bound_v,
    y_all,
    acc_all,
    sum_p,
    sum_p2,
    status,
    fail_step,
    fail_element,
    store_q,
    store_v,
    store_p,
):  # pragma: no cover - compiled
    B = masses.shape[0]
    n = masses.shape[1]
    store = store_q.shape[0] > 0
    for b in nb.prange(B):
        if status[b] != 0:
            continue
        e = exc_index[b]
        m = masses[b]
        k = spring[b]
        c = damper[b]
        fo = forced[b]
        y = y_all[b].copy()
        acc = acc_all[b].copy()
        ns = 2 * n
        na = 1 + n
        yt = np.empty(ns)
        k1 = np.empty(ns)
        k2 = np.empty(ns)
        k3 = np.empty(ns)
        k4 = np.empty(ns)
        a1 = np.empty(na)
        a2 = np.empty(na)
        a3 = np.empty(na)
        a4 = np.empty(na)
        F = np.empty(n)
        hh = 0.5 * h
        h6 = h / 6.0
        for s in range(n_out):
            for sub in range(substeps):
                j = 2 * (s * substeps + sub)
                _deriv(y, exc_q0[e, j], exc_q0d[e, j], exc_fin[e, j], m, k, c, fo, k1, a1, F)
                for r in range(ns):
                    yt[r] = y[r] + hh * k1[r]
                _deriv(
                    yt,
                    exc_q0[e, j + 1],
                    exc_q0d[e, j + 1],
                    exc_fin[e, j + 1],
                    m,
                    k,
                    c,
                    fo,
                    k2,
                    a2,
                    F,
                )
                for r in range(ns):
                    yt[r] = y[r] + hh * k2[r]
                _deriv(
                    yt,
                    exc_q0[e, j + 1],
                    exc_q0d[e, j + 1],
                    exc_fin[e, j + 1],
                    m,
                    k,
                    c,
                    fo,
                    k3,
                    a3,
                    F,
                )
                for r in range(ns):
                    yt[r] = y[r] + h * k3[r]
                _deriv(
                    yt,
                    exc_q0[e, j + 2],
                    exc_q0d[e, j + 2],
                    exc_fin[e, j + 2],
                    m,
                    k,
                    c,
                    fo,
                    k4,
                    a4,
                    F,
                )
                for r in range(ns):
                    y[r] += h6 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])
                for r in range(na):
                    acc[r] += h6 * (a1[r] + 2.0 * a2[r] + 2.0 * a3[r] + a4[r])
            # output sample at the end of output step s
            jo = 2 * (s + 1) * substeps
            bad = -1
            kind = 0
            for i in range(n):
                if i == 0:
                    D = y[0] - exc_q0[e, jo]
                    V = y[n] - exc_q0d[e, jo]
                else:
                    D = y[i] - y[i - 1]
                    V = y[n + i] - y[n + i - 1]
                if not (np.isfinite(D) and np.isfinite(V)):
                    bad = i
                    kind = 1
                    break
                if abs(D) > bound_d or abs(V) > bound_v:
                    bad = i
                    kind = 2
                    break
                P = _poly_damper(V, c, i) * V
                sum_p[b, i] += P
                sum_p2[b, i] += P * P
                if store:
                    store_p[b, s, i] = P
            if bad >= 0:
                status[b] = kind
                fail_step[b] = step0 + s + 1
                fail_element[b] = bad
                break
            if store:
                for i in range(n):
                    store_q[b, s, i] = y[i]
                    store_v[b, s, i] = y[n + i]
        y_all[b] = y
        acc_all[b] = acc


def rk4_kernel(
    masses: np.ndarray,
    spring: np.ndarray,
    damper: np.ndarray,
    forced: np.ndarray,
    exc: tuple[np.ndarray, np.ndarray, np.ndarray],
    exc_index: np.ndarray,
    h: float,
    n_out: int,
    substeps: int,
    step0: int,
    bounds: tuple[float, float],
    state: KernelState,
    store: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> None:
    """Advance every run of a batch by ``n_out`` output steps (compiled RK4, in place).

    Parameters
    ----------
    masses : ndarray, shape (B, n)
        [kg].
    spring, damper : ndarray, shape (B, n, n_spring), (B, n, n_damper)
        Element-law coefficients (see :class:`ridetherm.chain.PackedChain`).
    forced : ndarray of int, shape (B,)
        Mass index carrying ``F_in``.
    exc : tuple of ndarray, each shape (E, 2 n_out substeps + 1)
        ``q0`` [m], ``q̇0`` [m/s], ``F_in`` [N] on the half-step grid of this chunk.
    exc_index : ndarray of int, shape (B,)
        Row of ``exc`` each run uses (sweeps share one excitation row).
    h : float
        Internal step [s] (``dt/substeps``).
    n_out, substeps, step0 : int
        Output steps in this chunk, internal steps per output step, index of the chunk's
        first output step (for failure reports).
    bounds : (float, float)
        Largest physical ``|D|`` [m] and ``|Ḋ|`` [m/s]; beyond them a run is stopped.
    state : KernelState
        Carried over between chunks; updated in place.
    store : tuple of ndarray, optional
        ``(q, q̇, P)`` arrays of shape (B, n_out, n) receiving output samples 1 … n_out.
    """
    if store is None:
        z = np.zeros((0, 0, 0))
        store = (z, z, z)
    _rk4_chunk(
        masses, spring, damper, forced, exc[0], exc[1], exc[2], exc_index, float(h),
        int(n_out), int(substeps), int(step0), float(bounds[0]), float(bounds[1]),
        state.y, state.acc, state.sum_p, state.sum_p2, state.status, state.fail_step,
        state.fail_element, store[0], store[1], store[2],
    )  # fmt: skip


# --- run-vectorised kernel (chains of up to 3 masses) ----------------------------------------

#: Runs integrated side by side in one local buffer (one SIMD-friendly group).
LANES = 64
_C = LANES
#: Packed per-run parameters: 1/m (3), spring k_{i,1..3} (9), damper c_{i,1..2} (6),
#: forced-mass weights (3), element-check weights (3).
_NPAR = 24
# offsets (in rows of LANES) into the flat local buffer
_Y = 0  # q1 q2 q3 v1 v2 v3
_A = 6  # W E1 E2 E3
_P = 10  # parameters (_NPAR)
_X = _P + _NPAR  # excitation at j, j+1, j+2: (q0, q̇0, F_in) × 3
_SP = _X + 9  # Σ P_i, Σ P_i²
_BAD = _SP + 6
_T = _BAD + 1  # trial state of the next stage (6)
_S = _T + 6  # running stage sum k1 + 2 k2 + 2 k3 (10)
_Q = _S + 10  # a second copy of 1/m and the element laws (parameters 0-17), see _lane_f
_NV = _Q + 18
#: Chain layouts the lane kernel is specialised for (compile-time constants).
#: ``_TOPO_PAPER``: three masses, the force on the top one, a linear tyre damper (eqs. 1–3),
#: every element real;
#: ``_TOPO_ANY``: any chain of up to three masses, through the weights of :func:`pack_lanes`.
_TOPO_ANY = 0
_TOPO_PAPER = 1
#: Output steps per block of a road synthesised inside the kernel (:class:`LaneRoad`): the
#: block's samples (at one internal step per output step 2 · 128 + 1 rows of 2 · LANES
#: values, 263 kB) and basis rows (≈340 kB at 83 harmonics) stay in the core's L2 cache;
#: 64 and 256 measured within ±2 % (bench/README.md).
_SUB_STEPS = 128
# contraction to FMA only: NaN and inf keep their meaning (divergence detection needs them)
_FM = {"contract"}


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_f(w, r, src, X, topo, prow):  # pragma: no cover - compiled
    """Derivative of the extended state of lane ``r`` (eqs. 1–3 and 9), as :func:`_deriv`,
    at the state in buffer rows ``src`` and the excitation at offset ``X``, and the
    deflections and rates it is built from; 1/m and the element laws from rows ``prow``.

    The two stages of a loop read their parameters from two copies (``_P`` and ``_Q``): from
    one, the compiler kept them in registers across both stages and spilled about 20 other
    values to the stack an iteration (1.05× slower, bench/README.md).

    With ``topo == _TOPO_PAPER`` the force acts on the top mass (``fw = 0, 0, 1``) and the
    tyre damper is linear (``c12 = 0``); neither is read.
    """
    C = _C
    P = prow * C
    q1 = w[(src + 0) * C + r]
    q2 = w[(src + 1) * C + r]
    q3 = w[(src + 2) * C + r]
    v1 = w[(src + 3) * C + r]
    v2 = w[(src + 4) * C + r]
    v3 = w[(src + 5) * C + r]
    q0 = w[X + 0 * C + r]
    q0d = w[X + 1 * C + r]
    fin = w[X + 2 * C + r]
    im1 = w[P + 0 * C + r]
    im2 = w[P + 1 * C + r]
    im3 = w[P + 2 * C + r]
    k11 = w[P + 3 * C + r]
    k12 = w[P + 4 * C + r]
    k13 = w[P + 5 * C + r]
    k21 = w[P + 6 * C + r]
    k22 = w[P + 7 * C + r]
    k23 = w[P + 8 * C + r]
    k31 = w[P + 9 * C + r]
    k32 = w[P + 10 * C + r]
    k33 = w[P + 11 * C + r]
    c11 = w[P + 12 * C + r]
    c21 = w[P + 14 * C + r]
    c22 = w[P + 15 * C + r]
    c31 = w[P + 16 * C + r]
    c32 = w[P + 17 * C + r]
    D1 = q1 - q0
    V1 = v1 - q0d
    D2 = q2 - q1
    V2 = v2 - v1
    D3 = q3 - q2
    V3 = v3 - v2
    # damper (c2 |Ḋ| + c1) Ḋ: the quadratic-sign law branch-free as Ḋ |Ḋ|
    if topo == _TOPO_PAPER:  # eq. 1: the tyre damper is linear (c12 = 0, not read)
        fd1 = c11 * V1
    else:
        c12 = w[P + 13 * C + r]
        fd1 = (c12 * abs(V1) + c11) * V1
    fd2 = (c22 * abs(V2) + c21) * V2
    fd3 = (c32 * abs(V3) + c31) * V3
    # spring, Horner: ((k3 D + k2) D + k1) D
    F1 = ((k13 * D1 + k12) * D1 + k11) * D1 + fd1
    F2 = ((k23 * D2 + k22) * D2 + k21) * D2 + fd2
    F3 = ((k33 * D3 + k32) * D3 + k31) * D3 + fd3
    if topo == _TOPO_PAPER:
        a1 = (F2 - F1) * im1
        a2 = (F3 - F2) * im2
        a3 = (fin - F3) * im3
        dW = fin * v3 - F1 * q0d
    else:
        fw1 = w[(_P + 18) * C + r]
        fw2 = w[(_P + 19) * C + r]
        fw3 = w[(_P + 20) * C + r]
        a1 = (F2 - F1 + fw1 * fin) * im1
        a2 = (F3 - F2 + fw2 * fin) * im2
        a3 = (-F3 + fw3 * fin) * im3
        dW = -F1 * q0d + fin * (fw1 * v1 + fw2 * v2 + fw3 * v3)
    return (v1, v2, v3, a1, a2, a3, dW, fd1 * V1, fd2 * V2, fd3 * V3,
            D1, V1, D2, V2, D3, V3)  # fmt: skip


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_sample(w, r, P1, P2, P3, D1, V1, D2, V2, D3, V3, bd, bv, topo):  # pragma: no cover
    """Add one output sample's power (eq. 9) to the sums of lane ``r``; True if it is within
    the conservative bounds ``Σ D_i² <= bd`` and ``Σ Ḋ_i² <= bv`` (``bd``, ``bv``: the squared
    bounds, finite), which imply ``|D_i|`` and ``|Ḋ_i|`` within theirs. NaN compares false
    and inf exceeds them, so a non-finite lane is flagged too. A flagged lane is checked
    element by element by :func:`_lane_classify`, which tells a failure from a false alarm;
    the sums cost 9 operations against 15 for the six element checks (1.03×,
    bench/README.md)."""
    C = _C
    w[(_SP + 0) * C + r] += P1
    w[(_SP + 1) * C + r] += P2
    w[(_SP + 2) * C + r] += P3
    w[(_SP + 3) * C + r] += P1 * P1
    w[(_SP + 4) * C + r] += P2 * P2
    w[(_SP + 5) * C + r] += P3 * P3
    if topo != _TOPO_PAPER:  # elements of dummy masses are not checked
        e2 = w[(_P + 22) * C + r]
        e3 = w[(_P + 23) * C + r]
        D2 *= e2
        V2 *= e2
        D3 *= e3
        V3 *= e3
    return (D1 * D1 + D2 * D2 + D3 * D3 <= bd) & (V1 * V1 + V2 * V2 + V3 * V3 <= bv)


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_body(w, r, ht, stage, src, X, topo, output, bd2, bv2, prow):  # pragma: no cover
    """One RK4 stage of lane ``r``: the derivative at the state in rows ``src`` and the
    excitation at offset ``X``, added to the running stage sum; stages 0–2 write the next
    trial state ``y + ht k``, stage 3 the new state. Arithmetic as :func:`_rk4_chunk`;
    parameters from rows ``prow`` (see :func:`_lane_f`).

    With ``output`` (stage 0 only) the state is an output sample: its power — the stage's
    own ``Ḋ F_d`` — goes to the sums and the lane is flagged if beyond the squared bounds
    ``bd2``, ``bv2`` (see :func:`_lane_sample`); returns 1 if flagged.
    """
    C = _C
    h6 = ht / 6.0  # used by the last stage, where ht = h
    a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, D1, V1, D2, V2, D3, V3 = _lane_f(
        w, r, src, X, topo, prow
    )
    bad = 0
    if output:
        ok = _lane_sample(w, r, a7, a8, a9, D1, V1, D2, V2, D3, V3, bd2, bv2, topo)
        w[_BAD * C + r] = 0.0 if ok else 1.0
        # an integer count: a floating-point reduction would keep the loop from vectorising
        bad = 0 if ok else 1
    if stage == 0:
        s0, s1, s2, s3, s4, s5, s6, s7, s8, s9 = a0, a1, a2, a3, a4, a5, a6, a7, a8, a9
    else:
        # k1 + 2 k2 + 2 k3 + k4, summed in this order
        g = 2.0 if stage < 3 else 1.0
        s0 = w[(_S + 0) * C + r] + g * a0
        s1 = w[(_S + 1) * C + r] + g * a1
        s2 = w[(_S + 2) * C + r] + g * a2
        s3 = w[(_S + 3) * C + r] + g * a3
        s4 = w[(_S + 4) * C + r] + g * a4
        s5 = w[(_S + 5) * C + r] + g * a5
        s6 = w[(_S + 6) * C + r] + g * a6
        s7 = w[(_S + 7) * C + r] + g * a7
        s8 = w[(_S + 8) * C + r] + g * a8
        s9 = w[(_S + 9) * C + r] + g * a9
    if stage < 3:
        w[(_S + 0) * C + r] = s0
        w[(_S + 1) * C + r] = s1
        w[(_S + 2) * C + r] = s2
        w[(_S + 3) * C + r] = s3
        w[(_S + 4) * C + r] = s4
        w[(_S + 5) * C + r] = s5
        w[(_S + 6) * C + r] = s6
        w[(_S + 7) * C + r] = s7
        w[(_S + 8) * C + r] = s8
        w[(_S + 9) * C + r] = s9
        w[(_T + 0) * C + r] = w[(_Y + 0) * C + r] + ht * a0
        w[(_T + 1) * C + r] = w[(_Y + 1) * C + r] + ht * a1
        w[(_T + 2) * C + r] = w[(_Y + 2) * C + r] + ht * a2
        w[(_T + 3) * C + r] = w[(_Y + 3) * C + r] + ht * a3
        w[(_T + 4) * C + r] = w[(_Y + 4) * C + r] + ht * a4
        w[(_T + 5) * C + r] = w[(_Y + 5) * C + r] + ht * a5
    else:
        w[(_Y + 0) * C + r] += h6 * s0
        w[(_Y + 1) * C + r] += h6 * s1
        w[(_Y + 2) * C + r] += h6 * s2
        w[(_Y + 3) * C + r] += h6 * s3
        w[(_Y + 4) * C + r] += h6 * s4
        w[(_Y + 5) * C + r] += h6 * s5
        w[(_A + 0) * C + r] += h6 * s6
        w[(_A + 1) * C + r] += h6 * s7
        w[(_A + 2) * C + r] += h6 * s8
        w[(_A + 3) * C + r] += h6 * s9
    return bad


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_start(w, nl, h, topo):  # pragma: no cover - compiled
    """Stage 0 of the first step of a chunk (state rows ``_Y``, excitation row 0)."""
    X = _X * _C
    for r in range(nl):
        _lane_body(w, r, 0.5 * h, 0, _Y, X, topo, False, 0.0, 0.0, _Q)


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_close(w, nl, h, topo, output, bd2, bv2):  # pragma: no cover - compiled
    """Stage 3 of a step and, in the same loop, stage 0 of the next one at the new state
    (the excitation at the step's end, row 6, is the next step's start), so the new state,
    the parameters and the excitation are reused from registers. With ``output`` the new
    state is an output sample (see :func:`_lane_body`); returns the number of flagged lanes.
    """
    X = (_X + 6) * _C
    nbad = 0
    for r in range(nl):
        _lane_body(w, r, h, 3, _T, X, topo, False, 0.0, 0.0, _P)
        nbad += _lane_body(w, r, 0.5 * h, 0, _Y, X, topo, output, bd2, bv2, _Q)
    return nbad


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lane_step(w, nl, h, topo, output, bd2, bv2):  # pragma: no cover - compiled
    """One RK4 step for lanes 0 … nl-1 whose stage 0 is done (by :func:`_lane_start` or the
    previous step); it ends with stage 0 of the next step. ``output``: the step ends on an
    output sample; returns the number of lanes flagged there.

    The stages run as loops over the lanes (the loops the compiler vectorises), two stages a
    loop: a loop body then fits the registers and the out-of-order window, so neighbouring
    lanes overlap instead of waiting on the chain of dependent stages (all four in one body
    spilled ≈137 registers an iteration and ran 1.2× slower, bench/README.md)."""
    X = (_X + 3) * _C
    for r in range(nl):
        _lane_body(w, r, 0.5 * h, 1, _T, X, topo, False, 0.0, 0.0, _P)
        _lane_body(w, r, h, 2, _T, X, topo, False, 0.0, 0.0, _Q)
    if output:
        return _lane_close(w, nl, h, topo, True, bd2, bv2)
    return _lane_close(w, nl, h, topo, False, bd2, bv2)


@nb.njit(cache=True)
def _lane_classify(w, r, n_el, bound_d, bound_v, xo):  # pragma: no cover - compiled
    """First failing element of lane ``r`` (state rows ``_Y``, excitation rows ``_X + xo``)
    and the kind of failure (as :func:`_rk4_chunk`); ``(-1, STATUS_OK)`` if every element is
    within its bounds (a false alarm of the conservative check of :func:`_lane_sample`)."""
    C = _C
    for i in range(n_el):
        if i == 0:
            D = w[(_Y + 0) * C + r] - w[(_X + xo) * C + r]
            V = w[(_Y + 3) * C + r] - w[(_X + xo + 1) * C + r]
        else:
            D = w[(_Y + i) * C + r] - w[(_Y + i - 1) * C + r]
            V = w[(_Y + 3 + i) * C + r] - w[(_Y + 2 + i) * C + r]
        if not (np.isfinite(D) and np.isfinite(V)):
            return i, STATUS_NONFINITE
        if abs(D) > bound_d or abs(V) > bound_v:
            return i, STATUS_BOUND
    return -1, STATUS_OK


@nb.njit(cache=True)
def _lane_retire(w, r):  # pragma: no cover - compiled
    """Park a failed lane: state, integrals, stage values, element laws and 1/m zeroed, so
    it stays exactly at rest (whatever the force) and is not flagged again; its power sums
    are kept as they were."""
    C = _C
    for v in range(_NV):
        if v < _X or v >= _BAD:  # not the excitation rows or the sums
            w[v * C + r] = 0.0


@nb.njit(cache=True, inline="always")
def _lanes_fill(w, exc, g, j, row, nl, part, parts):  # pragma: no cover - compiled
    """Excitation sample ``j`` into buffer row ``row``: quantity ``part`` of the ``parts``
    side by side in each row of ``exc`` (the road: value, rate), shared or per lane."""
    C = _C
    W = exc.shape[2] // parts
    if exc.shape[0] == 1 and W == 1:
        x = exc[0, j, part]
        for r in range(nl):
            w[row * C + r] = x
    else:
        e = exc[(g * C) // W, j]  # a contiguous row holding the group's lanes
        o = part * W + (g * C) % W
        for r in range(nl):
            w[row * C + r] = e[o + r]


@nb.njit(cache=True, inline="always")
def _lanes_fail(
    w, nl, b0, n_el, bound_d, bound_v, xo, step, status, fail_step, fail_element
):  # pragma: no cover
    """Record and park the lanes flagged at output step ``step`` that fail; clear the flag of
    the others."""
    for r in range(nl):
        b = b0 + r
        if w[_BAD * _C + r] != 0.0 and status[b] == 0:
            el, kind = _lane_classify(w, r, n_el, bound_d, bound_v, xo)
            if kind == STATUS_OK:
                w[_BAD * _C + r] = 0.0
                continue
            status[b] = kind
            fail_step[b] = step
            fail_element[b] = el
            _lane_retire(w, r)


@nb.njit(cache=True, inline="always")
def _aligned_zeros(n):  # pragma: no cover - compiled
    """``n`` zeros starting on a cache-line boundary: numba aligns arrays to 32 bytes only,
    and a 64-byte vector load that straddles two lines costs two."""
    buf = np.zeros(n + 8)
    a = (8 - (buf.ctypes.data // 8) % 8) % 8
    return buf[a : a + n]


@nb.njit(cache=True, inline="always", fastmath=_FM)
def _lanes_group(
    g,
    params,
    exc_road,
    exc_fin,
    basis,
    coef,
    topo,
    h,
    n_out,
    substeps,
    step0,
    bound_d,
    bound_v,
    n_el,
    y_all,
    acc_all,
    sum_p,
    sum_p2,
    status,
    fail_step,
    fail_element,
):  # pragma: no cover - compiled
    """One lane group ``g`` over the chunk (inlined into the kernels below).

    With ``coef`` not empty the group's road is synthesised here, every :data:`_SUB_STEPS`
    steps, into a small buffer that stays in this core's cache: ``basis[j] @ coef[g]`` (one
    BLAS product) gives the values then the rates of the group's runs at sample ``j``;
    ``exc_road`` is not read.
    """
    B = params.shape[0]
    C = _C
    b0 = g * C
    nl = min(C, B - b0)
    w = _aligned_zeros(_NV * C)
    for r in range(nl):
        b = b0 + r
        for v in range(6):
            w[(_Y + v) * C + r] = y_all[b, v]
        for v in range(4):
            w[(_A + v) * C + r] = acc_all[b, v]
        for p in range(_NPAR):
            w[(_P + p) * C + r] = params[b, p]
        for p in range(18):
            w[(_Q + p) * C + r] = params[b, p]
        for v in range(3):
            w[(_SP + v) * C + r] = sum_p[b, v]
            w[(_SP + 3 + v) * C + r] = sum_p2[b, v]
        if status[b] != 0:
            _lane_retire(w, r)
    synth = coef.shape[0] > 0
    L = _SUB_STEPS * substeps  # steps per synthesised block
    rows = min(2 * L + 1, basis.shape[0]) if synth else 1
    local = _aligned_zeros(rows * 2 * C).reshape((1, rows, 2 * C))
    road = local if synth else exc_road
    gr = g - g if synth else g  # the road's lane group: 0 of g's integer type, or g
    m = basis.shape[0]
    big = np.finfo(np.float64).max
    bd2 = min(bound_d * bound_d, big)  # squared bounds of the conservative check
    bv2 = min(bound_v * bound_v, big)
    for s in range(n_out):
        for sub in range(substeps):
            i = s * substeps + sub
            j = 2 * i
            jr = j
            if synth:
                c0 = 2 * L * (i // L)  # first sample of this block
                if j == c0:
                    cnt = min(rows, m - c0)
                    np.dot(basis[c0 : c0 + cnt], coef[g], local[0, :cnt])
                jr = j - c0
            # samples j, j+1, j+2 of the step; j is the previous step's j+2 (its stage 0 is
            # done), so it is needed only for the chunk's first step
            for jj in range(0 if i == 0 else 1, 3):
                _lanes_fill(w, road, gr, jr + jj, _X + 3 * jj, nl, 0, 2)
                _lanes_fill(w, road, gr, jr + jj, _X + 3 * jj + 1, nl, 1, 2)
                _lanes_fill(w, exc_fin, g, j + jj, _X + 3 * jj + 2, nl, 0, 1)
            if i == 0:  # stage 0 of the chunk's first step
                _lane_start(w, nl, h, topo)
            out = sub == substeps - 1
            nbad = _lane_step(w, nl, h, topo, out, bd2, bv2)
            if nbad > 0:
                _lanes_fail(w, nl, b0, n_el, bound_d, bound_v, 6, step0 + s + 1, status,
                            fail_step, fail_element)  # fmt: skip
    for r in range(nl):
        b = b0 + r
        for v in range(6):
            y_all[b, v] = w[(_Y + v) * C + r]
        for v in range(4):
            acc_all[b, v] = w[(_A + v) * C + r]
        for v in range(3):
            sum_p[b, v] = w[(_SP + v) * C + r]
            sum_p2[b, v] = w[(_SP + 3 + v) * C + r]


# One compiled kernel per chain layout (``topo`` a compile-time constant), each compiled and
# cached on first use only: a study of the paper's vehicles never waits for the general one.
@nb.njit(cache=True, parallel=True, fastmath=_FM)
def _lanes_chunk_paper(
    params,
    exc_road,
    exc_fin,
    basis,
    coef,
    h,
    n_out,
    substeps,
    step0,
    bound_d,
    bound_v,
    n_el,
    y_all,
    acc_all,
    sum_p,
    sum_p2,
    status,
    fail_step,
    fail_element,
):  # pragma: no cover - compiled
    for g in nb.prange((params.shape[0] + _C - 1) // _C):
        _lanes_group(
            g,
            params,
            exc_road,
            exc_fin,
            basis,
            coef,
            _TOPO_PAPER,
            h,
            n_out,
            substeps,
            step0,
            bound_d,
            bound_v,
            n_el,
            y_all,
            acc_all,
            sum_p,
            sum_p2,
            status,
            fail_step,
            fail_element,
        )


@nb.njit(cache=True, parallel=True, fastmath=_FM)
def _lanes_chunk_any(
    params,
    exc_road,
    exc_fin,
    basis,
    coef,
    h,
    n_out,
    substeps,
    step0,
    bound_d,
    bound_v,
    n_el,
    y_all,
    acc_all,
    sum_p,
    sum_p2,
    status,
    fail_step,
    fail_element,
):  # pragma: no cover - compiled
    for g in nb.prange((params.shape[0] + _C - 1) // _C):
        _lanes_group(
            g,
            params,
            exc_road,
            exc_fin,
            basis,
            coef,
            _TOPO_ANY,
            h,
            n_out,
            substeps,
            step0,
            bound_d,
            bound_v,
            n_el,
            y_all,
            acc_all,
            sum_p,
            sum_p2,
            status,
            fail_step,
            fail_element,
        )


def pack_lanes(
    masses: np.ndarray, spring: np.ndarray, damper: np.ndarray, forced: np.ndarray
) -> np.ndarray | None:
    """Per-run parameters for :func:`rk4_lanes`, or ``None`` if the chains do not fit it.

    Fits: at most 3 masses, springs up to cubic, dampers linear plus quadratic-sign. Shorter
    chains get dummy masses above them (1 kg, zero element law, never forced,
    never checked), which stay exactly at rest.

    Parameters
    ----------
    masses, spring, damper, forced : ndarray
        As for :func:`rk4_kernel`: shapes (B, n), (B, n, n_spring), (B, n, n_damper), (B,).

    Returns
    -------
    ndarray, shape (B, 24) or None
    """
    B, n = masses.shape
    if n > 3 or np.any(spring[:, :, 3:]) or np.any(damper[:, :, 2:]):
        return None
    par = np.zeros((B, _NPAR))
    par[:, 0:3] = 1.0
    par[:, 0:n] = 1.0 / masses
    ns, nd = min(spring.shape[2], 3), min(damper.shape[2], 2)
    for i in range(n):
        par[:, 3 + 3 * i : 3 + 3 * i + ns] = spring[:, i, :ns]
        par[:, 12 + 2 * i : 12 + 2 * i + nd] = damper[:, i, :nd]
    par[np.arange(B), 18 + np.asarray(forced)] = 1.0
    par[:, 21 : 21 + n] = 1.0
    return par


class LaneRoad(NamedTuple):
    """A per-run road that :func:`rk4_lanes` synthesises itself, block by block, so it is
    never stored whole: at sample ``j`` of the chunk, ``basis[j] @ coef[g]`` holds the
    values [m] of the :data:`LANES` runs of lane group ``g``, then their rates [m/s].

    Attributes
    ----------
    basis : ndarray, shape (m, P)
        Shared functions of time at the chunk's ``m`` half-step samples (for a harmonic
        road: ``sin ω_k t``, then ``cos ω_k t``).
    coef : ndarray, shape (G, P, 2 LANES)
        Each lane group's weights: values in the first :data:`LANES` columns, rates in the
        rest; padding lanes zero.
    """

    basis: np.ndarray
    coef: np.ndarray


def rk4_lanes(
    params: np.ndarray,
    exc: tuple[np.ndarray, np.ndarray, np.ndarray] | tuple[np.ndarray | LaneRoad, np.ndarray],
    h: float,
    n_out: int,
    substeps: int,
    step0: int,
    bounds: tuple[float, float],
    n_elements: int,
    state: KernelState,
) -> None:
    """Advance a batch by ``n_out`` output steps with the run-vectorised RK4 (in place).

    The same scheme and equations as :func:`rk4_kernel`, summaries only, for chains packed by
    :func:`pack_lanes`; runs are processed :data:`LANES` at a time, groups in parallel.

    Parameters
    ----------
    params : ndarray, shape (B, 24)
        From :func:`pack_lanes`.
    exc : tuple of ndarray
        ``(q0, q̇0, F_in)`` — road [m], its rate [m/s] and force [N] on the half-step grid of
        this chunk (``m = 2 n_out substeps + 1`` samples) — or ``(road, F_in)`` with the
        road as the kernel reads it, shape (1, m, 2) shared or (G, m, 2 W): each row holds
        the ``q0`` of its W runs, then their ``q̇0`` (no copy). Each is either shared by
        every run — shape (m,), (m, 1) or (1, m, 1) — or per run: shape (m, B), or the
        kernel's own layout (ceil(B / W), m, W) of :func:`lane_layout` (run ``b`` at
        ``[b // W, :, b % W]``, ``W`` a multiple of :data:`LANES`), which it reads without
        a copy. A design sweep shares all of them; a Monte Carlo over the road shares the
        force. ``q0`` and ``q̇0`` go together. The road may also be a :class:`LaneRoad`,
        which the kernel evaluates itself.
    h : float
        Internal step [s].
    n_out, substeps, step0 : int
        As for :func:`rk4_kernel`.
    bounds : (float, float)
        Largest ``|D|`` [m] and ``|Ḋ|`` [m/s]; ``inf`` means no bound (non-finite still stops).
    n_elements : int
        Elements of the real chain (1 … 3), for failure reports.
    state : KernelState
        Built with ``KernelState.zeros(B, 3)``; updated in place.
    """
    big = np.finfo(float).max
    B = params.shape[0]
    m = 2 * n_out * substeps + 1
    basis, coef = np.zeros((1, 1)), np.zeros((0, 1, 1))  # no synthesis in the kernel
    if isinstance(exc[0], LaneRoad):
        basis = np.ascontiguousarray(exc[0].basis, dtype=float)
        coef = np.ascontiguousarray(exc[0].coef, dtype=float)
        G = lane_groups(B)
        if basis.shape[0] != m or coef.shape != (G, basis.shape[1], 2 * LANES):
            raise ValueError(f"LaneRoad of basis {basis.shape} and coef {coef.shape}: need "
                             f"({m}, P) and ({G}, P, {2 * LANES})")  # fmt: skip
        road = np.zeros((1, 1, 2))  # not read
    elif len(exc) == 3:  # q0, q̇0, F_in
        q0, q0d = (_as_lanes(a, n, B, m) for a, n in ((exc[0], "q0"), (exc[1], "q0_dot")))
        if q0.shape != q0d.shape:
            raise ValueError("q0 and q0_dot must both be shared or both per run")
        road = np.concatenate([q0, q0d], axis=2)
    else:  # the road side by side already: each row holds the q0 lanes, then the q̇0 lanes
        road = _as_lanes(exc[0], "road", B, m, parts=2)
    fin = _as_lanes(exc[-1], "f_in", B, m)
    kernel = _lanes_chunk_paper if lane_topology(params) == _TOPO_PAPER else _lanes_chunk_any
    bd, bv = min(float(bounds[0]), big), min(float(bounds[1]), big)
    # each of the kernel's threads calls BLAS for its own road: single-threaded BLAS. Lane
    # groups are handed out one at a time, not split up front: a thread slowed by other work
    # on the machine then takes fewer groups instead of holding up the whole batch.
    with one_blas_thread() if coef.shape[0] else nullcontext(), nb.parallel_chunksize(1):
        kernel(
            params, road, fin, basis, coef, float(h), int(n_out), int(substeps), int(step0),
            bd, bv, int(n_elements), state.y, state.acc, state.sum_p, state.sum_p2,
            state.status, state.fail_step, state.fail_element,
        )  # fmt: skip


def lane_groups(B: int) -> int:
    """Number of lane groups of a batch of ``B`` runs (:data:`LANES` runs each)."""
    return -(-B // LANES)


def lane_layout(a: np.ndarray, width: int = LANES) -> np.ndarray:
    """Per-run samples of shape (m, B) in the kernel's layout (ceil(B / width), m, width):
    run ``b`` at ``[b // width, :, b % width]``, zero-padded; ``width`` a multiple of
    :data:`LANES`."""
    m, B = a.shape
    G = -(-B // width)
    out = np.zeros((G, width, m))
    out.reshape(-1, m)[:B] = a.T
    return np.ascontiguousarray(out.transpose(0, 2, 1))


def _as_lanes(a: np.ndarray, name: str, B: int, m: int, parts: int = 1) -> np.ndarray:
    """``a`` in a layout the kernel reads: (1, m, parts) shared, or (G, m, parts W)."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 3 and a.shape[1] == m and a.shape[2] % parts == 0:
        W = a.shape[2] // parts
        if (a.shape[0], W) == (1, 1) or (W % LANES == 0 and a.shape[0] == -(-B // W)):
            return np.ascontiguousarray(a)
    elif parts == 1 and a.ndim == 1 and a.shape[0] == m:
        return np.ascontiguousarray(a.reshape(1, m, 1))
    elif parts == 1 and a.ndim == 2 and a.shape[0] == m and a.shape[1] == 1:
        return np.ascontiguousarray(a.reshape(1, m, 1))
    elif parts == 1 and a.ndim == 2 and a.shape == (m, B):
        if B % LANES == 0:  # already the layout with W = B
            return np.ascontiguousarray(a).reshape(1, m, B)
        return lane_layout(a)
    raise ValueError(f"excitation {name} has shape {a.shape}: need ({m},), ({m}, 1), "
                     f"({m}, {B}) or (ceil({B} / W), {m}, {parts} W) with W 1 or a multiple "
                     f"of {LANES}")  # fmt: skip


def lane_topology(params: np.ndarray) -> int:
    """The specialisation of the lane kernel these packed chains take: the paper's layout
    (three real masses, force on the top one, linear tyre damper as in eq. 1) or the general
    weighted form."""
    paper = (
        np.all(params[:, 18:21] == (0.0, 0.0, 1.0))
        and np.all(params[:, 21:24] == 1.0)
        and np.all(params[:, 13] == 0.0)
    )
    return _TOPO_PAPER if paper else _TOPO_ANY


# --- NumPy reference --------------------------------------------------------------------------


def _deriv_numpy(y, q0, q0d, fin, m, k, c, forced):
    """Vectorised eqs. 1–3 and 9 over a batch: y (B, 2n) → (dy, dacc)."""
    n = m.shape[1]
    q, v = y[:, :n], y[:, n:]
    lower_q = np.concatenate([q0[:, None], q[:, :-1]], axis=1)
    lower_v = np.concatenate([q0d[:, None], v[:, :-1]], axis=1)
    D, V = q - lower_q, v - lower_v
    Fd = damper_force(V, c)
    F = spring_force(D, k) + Fd
    up = np.concatenate([F[:, 1:], np.zeros((F.shape[0], 1))], axis=1)
    f = up - F
    rows = np.arange(y.shape[0])
    f[rows, forced] += fin
    dy = np.concatenate([v, f / m], axis=1)
    dacc = np.concatenate([(-F[:, 0] * q0d + fin * v[rows, forced])[:, None], Fd * V], axis=1)
    return dy, dacc


def rk4_numpy(
    masses: np.ndarray,
    spring: np.ndarray,
    damper: np.ndarray,
    forced: np.ndarray,
    exc: tuple[np.ndarray, np.ndarray, np.ndarray],
    exc_index: np.ndarray,
    h: float,
    n_out: int,
    substeps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same RK4 as :func:`rk4_kernel`, in plain NumPy, from zero state (reference path).

    Returns
    -------
    q, v : ndarray, shape (B, n_out + 1, n)
        Output samples including ``t = 0``.
    acc : ndarray, shape (B, 1 + n)
        ``W_in`` and ``E_i`` [J] at the end.
    """
    B, n = masses.shape
    q0s, q0ds, fins = (a[exc_index] for a in exc)
    y = np.zeros((B, 2 * n))
    acc = np.zeros((B, 1 + n))
    ys = np.zeros((B, n_out + 1, 2 * n))
    for s in range(n_out):
        for sub in range(substeps):
            j = 2 * (s * substeps + sub)

            def f(yy, jj):
                return _deriv_numpy(yy, q0s[:, jj], q0ds[:, jj], fins[:, jj], masses, spring,
                                    damper, forced)  # fmt: skip

            k1, a1 = f(y, j)
            k2, a2 = f(y + 0.5 * h * k1, j + 1)
            k3, a3 = f(y + 0.5 * h * k2, j + 1)
            k4, a4 = f(y + h * k3, j + 2)
            y = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            acc = acc + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        ys[:, s + 1] = y
    return ys[:, :, :n], ys[:, :, n:], acc


# --- adaptive cross-check ---------------------------------------------------------------------


def solve_adaptive(
    masses: np.ndarray,
    spring: np.ndarray,
    damper: np.ndarray,
    forced: int,
    road: Callable[[float], tuple[float, float]],
    force: Callable[[float], float],
    t_eval: np.ndarray,
    *,
    method: str = "DOP853",
    rtol: float = 1e-9,
    atol: float = 1e-12,
    max_step: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool, str]:
    """One run with ``scipy.integrate.solve_ivp`` on the same equations (cross-check).

    Parameters
    ----------
    masses, spring, damper : ndarray
        One run's packed chain: shapes (n,), (n, n_spring), (n, n_damper).
    road : callable
        ``t -> (q0, q̇0)`` evaluated exactly (no interpolation).
    force : callable
        ``t -> F_in``.
    t_eval : ndarray
        Output times [s], starting at 0.

    Returns
    -------
    q, v : ndarray, shape (len(t_eval), n)
    acc : ndarray, shape (len(t_eval), 1 + n)
        ``W_in`` and ``E_i`` [J] at each output time.
    success : bool
    message : str
    """
    n = masses.shape[0]
    m, k, c = (np.ascontiguousarray(a, dtype=float) for a in (masses, spring, damper))
    F = np.empty(n)

    def rhs(t, yy):
        # the kernel's compiled right-hand side (tested equal to the NumPy definition)
        q0, q0d = road(t)
        out = np.empty(3 * n + 1)
        _deriv(yy[: 2 * n], q0, q0d, force(t), m, k, c, int(forced), out[: 2 * n],
               out[2 * n :], F)  # fmt: skip
        return out

    sol = solve_ivp(rhs, (float(t_eval[0]), float(t_eval[-1])), np.zeros(3 * n + 1),
                    method=method, t_eval=t_eval, rtol=rtol, atol=atol,
                    max_step=max_step)  # fmt: skip
    Y = sol.y.T
    if Y.shape[0] != len(t_eval):
        Y = np.full((len(t_eval), 3 * n + 1), np.nan)
    return Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n :], bool(sol.success), str(sol.message)


def mechanical_energy(q, v, q0, masses, spring):
    """``Σ ½ m q̇² + Σ V_i(D_i)`` [J] for samples ``q, v`` of shape (..., n)."""
    lower = np.concatenate([np.asarray(q0)[..., None], q[..., :-1]], axis=-1)
    return 0.5 * np.sum(masses * v**2, axis=-1) + np.sum(element_energy(q - lower, spring), -1)
