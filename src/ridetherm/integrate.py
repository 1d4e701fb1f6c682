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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.integrate import solve_ivp

from .chain import damper_force, element_energy, spring_force

__all__ = [
    "STATUS_BOUND",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "KernelState",
    "rk4_kernel",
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
                    yt, exc_q0[e, j + 1], exc_q0d[e, j + 1], exc_fin[e, j + 1], m, k, c, fo,
                    k2, a2, F,
                )
                for r in range(ns):
                    yt[r] = y[r] + hh * k2[r]
                _deriv(
                    yt, exc_q0[e, j + 1], exc_q0d[e, j + 1], exc_fin[e, j + 1], m, k, c, fo,
                    k3, a3, F,
                )
                for r in range(ns):
                    yt[r] = y[r] + h * k3[r]
                _deriv(
                    yt, exc_q0[e, j + 2], exc_q0d[e, j + 2], exc_fin[e, j + 2], m, k, c, fo,
                    k4, a4, F,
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
    m2, k2, c2 = masses[None], spring[None], damper[None]
    fo = np.array([forced])

    def rhs(t, yy):
        q0, q0d = road(t)
        dy, dacc = _deriv_numpy(yy[None, : 2 * n], np.array([q0]), np.array([q0d]),
                                np.array([force(t)]), m2, k2, c2, fo)  # fmt: skip
        return np.concatenate([dy[0], dacc[0]])

    sol = solve_ivp(rhs, (float(t_eval[0]), float(t_eval[-1])), np.zeros(3 * n + 1),
                    method=method, t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step)  # fmt: skip
    Y = sol.y.T
    if Y.shape[0] != len(t_eval):
        Y = np.full((len(t_eval), 3 * n + 1), np.nan)
    return Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n :], bool(sol.success), str(sol.message)


def mechanical_energy(q, v, q0, masses, spring):
    """``Σ ½ m q̇² + Σ V_i(D_i)`` [J] for samples ``q, v`` of shape (..., n)."""
    lower = np.concatenate([np.asarray(q0)[..., None], q[..., :-1]], axis=-1)
    return 0.5 * np.sum(masses * v**2, axis=-1) + np.sum(element_energy(q - lower, spring), -1)
