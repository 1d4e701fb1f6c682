"""Independent reference integrator of the vertical vehicle equations, in plain NumPy.

It checks the compiled kernels of :mod:`ridetherm.solve` and therefore shares no code with
them: the element laws, the right-hand side, the excitation sums and the RK4 step are written
here again from the equations (Demić, eqs. 1–3 and 9, in the incidence form of
``ridetherm.model.vehicle``)::

    M q̈ = −Bᵀ F(D, Ḋ) + Gᵀ F_in(t)       D = B q − u(t)      Ḋ = B q̇ − u̇(t)
    F_e = F_spring,e(D_e) + F_damper,e(Ḋ_e, D_e)              P_e = F_damper,e Ḋ_e
    Ẇ   = −Σ_tyres F_e u̇_e + Σ_j F_j (g_j · q̇)      Ė_e = P_e

with every element law written again from its definition (:func:`spring_law`,
:func:`damper_law`): the paper's polynomials with their powers written out, a table by the
segment each value falls in (not the kernel's sum of hinges), a knee by its two lines, a stop
by its engagement. From a vehicle it reads only the declared data (masses and inertias, the
``connects`` and ``acts_on`` lists, the laws' own fields as a user gives them — a table's
points, a knee's slopes —, the road contacts); from an excitation only its
frequencies, amplitudes and phases, which are summed directly,
``x(t) = Σ a sin(2π f t + φ)``, at every RK4 stage time. Classic RK4 (Kutta 1901; Hairer,
Nørsett and Wanner, Solving Ordinary Differential Equations I, Springer 1993, §II.1) with
``substeps`` internal steps of ``h = dt / substeps`` per output step, vectorised over runs
and over the elements whose laws are of one kind (:func:`law_groups`: one NumPy call per law
kind and RK4 stage, not one per element). It is slow (a few microseconds per NumPy call) and
meant for short records.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "ElementLaws",
    "Reference",
    "direct_sum",
    "integrate",
    "integrate_cases",
    "law_groups",
]


class _Table:
    """Piecewise-linear tables ``(X, F)`` of shape (R, k, N), rows increasing, one per run and
    element: each segment's start and slope, and the integral from the origin at every point."""

    def __init__(self, X: np.ndarray, F: np.ndarray, origin: int | None = None) -> None:
        X, F = np.ascontiguousarray(X), np.ascontiguousarray(F)
        self.X, self.F = X, F
        self.inner = X[..., 1:-1]
        self.slope = (F[..., 1:] - F[..., :-1]) / (X[..., 1:] - X[..., :-1])
        # A[r, e, j[r, e]] is A.flat[base[r, e] + j[r, e]] of a table A of shape (R, k, N)
        self.base = (np.arange(X.shape[0] * X.shape[1]) * X.shape[2]).reshape(X.shape[:2])
        self.base_slope = self.base // X.shape[2] * (X.shape[2] - 1)
        if origin is not None:  # ∫₀^X[i] by the trapezoid of each segment (exact: F is linear)
            area = np.concatenate(
                [
                    np.zeros((*X.shape[:-1], 1)),
                    np.cumsum(0.5 * (F[..., 1:] + F[..., :-1]) * np.diff(X), axis=-1),
                ],
                axis=-1,
            )
            self.area = area - area[..., origin : origin + 1]  # from the origin (X = 0)

    def _segment(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """The segment each ``x`` (R, k) falls in — the first or last one beyond the table —
        its start and its slope."""
        j = (x[..., None] >= self.inner).sum(axis=-1)  # 0 … N − 2
        at = self.base + j
        return at, self.X.take(at), self.F.take(at), self.slope.take(self.base_slope + j)

    def value(self, x: np.ndarray) -> np.ndarray:
        """Linear interpolation in the table, extrapolated with its end segments."""
        _, x0, f0, slope = self._segment(x)
        return f0 + slope * (x - x0)

    def integral(self, x: np.ndarray) -> np.ndarray:
        """``∫₀^x`` of the interpolated table, segment by segment."""
        at, x0, f0, slope = self._segment(x)
        return self.area.take(at) + f0 * (x - x0) + 0.5 * slope * (x - x0) ** 2


def _signed_table(
    up_x: tuple[float, ...], up_f: tuple[float, ...], down_x: tuple[float, ...], down_f
) -> tuple[list[float], list[float]]:
    """One increasing table through the origin from the magnitudes of both directions."""
    xs = [-v for v in reversed(down_x)] + [0.0] + list(up_x)
    fs = [-f for f in reversed(down_f)] + [0.0] + list(up_f)
    return xs, fs


def _kind(laws: Sequence[Any]) -> str:
    """The one kind of a run's laws of an element."""
    kind = type(laws[0]).__name__
    if any(type(x).__name__ != kind for x in laws):
        raise ValueError("laws of different kinds for one element")
    return kind


def _coefficients(laws: Sequence[Sequence[Any]]) -> np.ndarray:
    """Polynomial coefficients ``c[r, e, p]`` (power ``p + 1``), zero-padded to the longest
    law: a zero coefficient adds an exact ``+0`` to a finite sum."""
    P = max(len(x.coefficients) for row in laws for x in row)
    c = np.zeros((len(laws[0]), len(laws), P))
    for e, row in enumerate(laws):
        for r, x in enumerate(row):
            c[r, e, : len(x.coefficients)] = x.coefficients
    return c


def _powers(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``Σ_p c[..., p−1] x^p``, powers written out."""
    out = np.zeros_like(x)
    for p in range(c.shape[-1]):
        out = out + c[..., p] * x ** (p + 1)
    return out


class ElementLaws:
    """The spring and the damper laws of a set of elements in every run of a batch, from the
    laws' own fields, evaluated over the runs and those elements at once: the elements of one
    group have laws of one kind (and tables of one length), in :func:`law_groups`.

    Parameters
    ----------
    elements : sequence of int
        The elements' indices in the vehicle (``k`` of them).
    laws : sequence of sequence
        Per element, one law per run (the element's ``spring`` or its ``damper``).
    """

    def __init__(self, elements: Sequence[int], laws: Sequence[Sequence[Any]]) -> None:
        idx = np.asarray(elements, dtype=int)
        run = np.arange(idx[0], idx[-1] + 1)
        # the elements' columns of an (R, m) array: a slice where they follow one another
        self.idx = slice(run[0], run[-1] + 1) if np.array_equal(idx, run) else idx
        self.kind = _kind([x for row in laws for x in row])
        kind = self.kind
        if kind in ("PolynomialSpring", "PolynomialDamper"):
            self.c = _coefficients(laws)
        elif kind == "TableSpring":
            X, F = [], []
            for row in laws:
                X.append([]), F.append([])
                for x in row:
                    pairs = list(zip(x.deflections, x.forces, strict=True))
                    below = [(a, x.scale * f) for a, f in pairs if a < 0]
                    above = [(a, x.scale * f) for a, f in pairs if a > 0]
                    pts = [*below, (0.0, 0.0), *above]
                    X[-1].append([a for a, _ in pts]), F[-1].append([f for _, f in pts])
            origin = sum(1 for a in laws[0][0].deflections if a < 0)
            self.table = _Table(*(np.array(a).transpose(1, 0, 2) for a in (X, F)), origin)
        elif kind == "TableDamper":
            tabs = [
                [
                    _signed_table(
                        x.rebound_velocity,
                        [x.rebound_scale * f for f in x.rebound_force],
                        x.compression_velocity,
                        [x.compression_scale * f for f in x.compression_force],
                    )
                    for x in row
                ]
                for row in laws
            ]
            X = np.array([[t[0] for t in row] for row in tabs]).transpose(1, 0, 2)
            F = np.array([[t[1] for t in row] for row in tabs]).transpose(1, 0, 2)
            self.table = _Table(X, F)
        elif kind == "KneeDamper":  # low slope, knee, high slope, each of shape (R, k)
            self.up = np.array([[x.rebound for x in row] for row in laws]).transpose(2, 1, 0)
            self.down = np.array([[x.compression for x in row] for row in laws]).transpose(2, 1, 0)
        elif kind in ("Stop", "ContactDamping"):
            self.c = _coefficients(laws)
            self.gap = np.array([[x.gap for x in row] for row in laws]).T
            sides = [{x.side for x in row} for row in laws]
            if any(len(s) != 1 for s in sides):
                raise ValueError("stops of different sides for one element")
            self.sign = np.array([{"bump": -1.0, "rebound": 1.0}[s.pop()] for s in sides])
        elif kind != "NoDamping":
            raise ValueError(f"the oracle has no law {kind}")

    def spring(self, D: np.ndarray) -> np.ndarray:
        """``F_spring(D)`` [N], ``D`` of shape (R, k)."""
        kind = self.kind
        if kind == "PolynomialSpring":
            return _powers(D, self.c)
        if kind == "TableSpring":
            return self.table.value(D)
        if kind == "Stop":
            engaged = np.maximum(self.sign * D - self.gap, 0.0)
            return self.sign * _powers(engaged, self.c)
        raise AssertionError(kind)

    def potential(self, D: np.ndarray) -> np.ndarray:
        """``∫₀^D F_spring`` [J]."""
        kind = self.kind
        if kind == "TableSpring":
            return self.table.integral(D)
        if kind == "PolynomialSpring":
            x = D
        elif kind == "Stop":
            x = np.maximum(self.sign * D - self.gap, 0.0)
        else:
            raise AssertionError(kind)
        out = np.zeros_like(D)
        for p in range(self.c.shape[-1]):
            out = out + self.c[..., p] * x ** (p + 2) / (p + 2)
        return out

    def damper(self, V: np.ndarray, D: np.ndarray) -> np.ndarray:
        """``F_damper(Ḋ, D)`` [N]."""
        kind = self.kind
        if kind == "PolynomialDamper":
            out = np.zeros_like(V)
            a = np.abs(V)
            for p in range(self.c.shape[-1]):
                out = out + self.c[..., p] * V * a**p
            return out
        if kind == "TableDamper":
            return self.table.value(V)
        if kind == "KneeDamper":
            (lo_u, kn_u, hi_u), (lo_d, kn_d, hi_d) = self.up, self.down
            up = np.where(V <= kn_u, lo_u * V, lo_u * kn_u + hi_u * (V - kn_u))
            s = -V  # compression speed
            down = -np.where(s <= kn_d, lo_d * s, lo_d * kn_d + hi_d * (s - kn_d))
            return np.where(V >= 0, up, down)
        if kind == "ContactDamping":
            engaged = np.maximum(self.sign * D - self.gap, 0.0)
            return V * _powers(engaged, self.c)
        if kind == "NoDamping":
            return np.zeros_like(V)
        raise AssertionError(kind)


def law_groups(laws: Sequence[Sequence[Any]]) -> list[ElementLaws]:
    """The elements' laws (per element, one per run) in groups of one kind — and one table
    length and origin — each evaluated at once (:class:`ElementLaws`)."""

    def key(row: Sequence[Any]) -> tuple:
        kind = _kind(row)
        if kind == "TableSpring":
            return kind, len(row[0].deflections), sum(1 for a in row[0].deflections if a < 0)
        if kind == "TableDamper":
            return kind, len(row[0].rebound_velocity), len(row[0].compression_velocity)
        return (kind,)

    groups: dict[tuple, list[int]] = {}
    for e, row in enumerate(laws):
        groups.setdefault(key(row), []).append(e)
    return [ElementLaws(idx, [laws[e] for e in idx]) for idx in groups.values()]


def direct_sum(series: Any, t: np.ndarray, delay: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``x(t − τ)`` and ``ẋ(t − τ)`` of ``x = Σ a sin(2π f t + φ)`` by the direct sum.

    Parameters
    ----------
    series : HarmonicSeries
        Only its ``frequencies`` [Hz], ``amplitudes`` and ``phases`` [rad] are read.
    t : ndarray
        Times [s].
    delay : float
        ``τ`` [s].
    """
    f = np.asarray(series.frequencies, dtype=float)
    a = np.asarray(series.amplitudes, dtype=float)
    ph = np.asarray(series.phases, dtype=float)
    w = 2.0 * np.pi * f
    arg = np.multiply.outer(np.asarray(t, dtype=float) - delay, w) + ph
    return np.sin(arg) @ a, np.cos(arg) @ (a * w)


def _arrays(vehicle: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """Inertias, incidence ``B``, force weights ``G`` and road elements of a vehicle, built
    from its DOFs, elements and forces (not from its cached matrices)."""
    index = {d.name: i for i, d in enumerate(vehicle.dofs)}
    n, m = len(vehicle.dofs), len(vehicle.elements)
    B = np.zeros((m, n))
    for e, el in enumerate(vehicle.elements):
        for name, c in el.connects:
            B[e, index[name]] += c
    G = np.zeros((len(vehicle.forces), n))
    for j, f in enumerate(vehicle.forces):
        for name, c in f.acts_on:
            G[j, index[name]] += c
    roads = tuple(e for e, el in enumerate(vehicle.elements) if el.road is not None)
    return np.array([d.inertia for d in vehicle.dofs]), B, G, roads


@dataclass(frozen=True)
class Reference:
    """Reference solution of a batch of runs.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Output times ``k dt`` [s], ``k = 0 … steps``.
    q, v : ndarray, shape (R, T, n)
        DOF displacements and velocities at the output times.
    power : ndarray, shape (R, T, m)
        ``P_e`` [W] at the output times.
    road, road_rate : ndarray, shape (R, T, n_road)
        Road under each contact [m] and its rate [m/s] at the output times.
    rms, mean : ndarray, shape (R, m)
        RMS and mean of ``power`` over the ``T`` output samples [W].
    energy : ndarray, shape (R, m)
        ``E_e = ∫ P_e dt`` [J] integrated as RK4 states.
    work_in : ndarray, shape (R,)
        ``W`` [J], integrated as an RK4 state.
    mech_start, mech_end : ndarray, shape (R,)
        ``Σ ½ M q̇² + Σ V_e(D_e)`` at ``t = 0`` and at the end [J].
    residual : ndarray, shape (R,)
        ``W − Σ E_e − (mech_end − mech_start)`` [J].
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    power: np.ndarray
    road: np.ndarray
    road_rate: np.ndarray
    rms: np.ndarray
    mean: np.ndarray
    energy: np.ndarray
    work_in: np.ndarray
    mech_start: np.ndarray
    mech_end: np.ndarray
    residual: np.ndarray


def _signals(items: Sequence[Sequence[Any]], t: np.ndarray, width: int) -> tuple[np.ndarray, ...]:
    """Values and rates of every run's signals at times ``t``: shape (R, len(t), width)."""
    x = np.zeros((len(items), len(t), width))
    xd = np.zeros_like(x)
    memo: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
    for r, row in enumerate(items):
        if len(row) != width:
            raise ValueError(f"run {r}: {len(row)} signals, expected {width}")
        for c, item in enumerate(row):
            s, tau = item if isinstance(item, tuple) else (item, 0.0)
            key = (id(s), float(tau))
            if key not in memo:
                memo[key] = direct_sum(s, t, tau)
            x[r, :, c], xd[r, :, c] = memo[key]
    return x, xd


def integrate(
    vehicles: Sequence[Any],
    roads: Sequence[Sequence[Any]],
    forces: Sequence[Sequence[Any]],
    dt: float,
    steps: int,
    substeps: int = 1,
) -> Reference:
    """Classic RK4 of a batch of runs from rest.

    Parameters
    ----------
    vehicles : sequence of Vehicle
        One per run; all with the same DOFs, elements and forces (numbers may differ).
    roads : sequence of sequence
        Per run, per road contact (in element order) a HarmonicSeries or a
        ``(HarmonicSeries, delay [s])`` pair: the road under the contact is ``x(t − delay)``.
    forces : sequence of sequence of HarmonicSeries
        Per run, per force input, ``F_j(t)`` [N].
    dt : float
        Output step [s].
    steps : int
        Output steps; the record has ``steps + 1`` samples including ``t = 0``.
    substeps : int
        RK4 steps per output step.
    """
    arrays = [_arrays(v) for v in vehicles]
    M = np.stack([a[0] for a in arrays])  # (R, n)
    Bm = np.stack([a[1] for a in arrays])  # (R, m, n)
    G = np.stack([a[2] for a in arrays])  # (R, nf, n)
    R, m, n = Bm.shape
    springs = law_groups([[v.elements[e].spring for v in vehicles] for e in range(m)])
    dampers = law_groups([[v.elements[e].damper for v in vehicles] for e in range(m)])
    roads0 = arrays[0][3]
    nr, nf = len(roads0), G.shape[1]
    road_idx = np.array(roads0, dtype=int)

    def each(groups, method, *args):
        """A law of every element, its group at a time: an (R, m) array."""
        if len(groups) == 1:  # one group of every element in order
            return getattr(groups[0], method)(*args)
        out = np.empty_like(args[0])
        for g in groups:
            out[:, g.idx] = getattr(g, method)(*(a[:, g.idx] for a in args))
        return out

    def spring_force(D):
        return each(springs, "spring", D)

    def damper_force(V, D):
        return each(dampers, "damper", V, D)

    def spring_potential(D):
        return each(springs, "potential", D)

    h = dt / substeps
    n_int = steps * substeps
    t_half = np.arange(2 * n_int + 1) * (0.5 * h)  # t_n, t_n + h/2, t_n + h
    U, Ud = _signals(roads, t_half, nr)  # (R, 2 n_int + 1, nr)
    Fin, _ = _signals(forces, t_half, nf)

    Bt = Bm.transpose(0, 2, 1)  # (R, n, m)
    Gt = G.transpose(0, 2, 1)  # (R, n, nf)

    def deformation(q, v, j):
        D = (Bm @ q[:, :, None])[:, :, 0]
        V = (Bm @ v[:, :, None])[:, :, 0]
        D[:, road_idx] -= U[:, j]
        V[:, road_idx] -= Ud[:, j]
        return D, V

    def rhs(y, j):
        q, v = y[:, :n], y[:, n : 2 * n]
        D, V = deformation(q, v, j)
        fd = damper_force(V, D)
        F = spring_force(D) + fd
        f_in = Fin[:, j]
        gen = -(Bt @ F[:, :, None])[:, :, 0] + (Gt @ f_in[:, :, None])[:, :, 0]
        acc = gen / M
        w_road = -(F[:, road_idx] * Ud[:, j]).sum(axis=1)
        w_force = (f_in * (G @ v[:, :, None])[:, :, 0]).sum(axis=1)
        return np.concatenate([v, acc, (w_road + w_force)[:, None], fd * V], axis=1)

    def power(y, j):
        D, V = deformation(y[:, :n], y[:, n : 2 * n], j)
        return damper_force(V, D) * V

    def mechanical(y, j):
        D, _ = deformation(y[:, :n], y[:, n : 2 * n], j)
        kinetic = 0.5 * np.sum(M * y[:, n : 2 * n] ** 2, axis=1)
        return kinetic + spring_potential(D).sum(axis=1)

    y = np.zeros((R, 2 * n + 1 + m))
    T = steps + 1
    q_out = np.zeros((R, T, n))
    v_out = np.zeros((R, T, n))
    p_out = np.zeros((R, T, m))
    p_out[:, 0] = power(y, 0)
    mech_start = mechanical(y, 0)
    for i in range(n_int):
        j = 2 * i
        k1 = rhs(y, j)
        k2 = rhs(y + 0.5 * h * k1, j + 1)
        k3 = rhs(y + 0.5 * h * k2, j + 1)
        k4 = rhs(y + h * k3, j + 2)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if (i + 1) % substeps == 0:
            s = (i + 1) // substeps
            q_out[:, s], v_out[:, s] = y[:, :n], y[:, n : 2 * n]
            p_out[:, s] = power(y, j + 2)
    mech_end = mechanical(y, 2 * n_int)
    work_in, energy = y[:, 2 * n], y[:, 2 * n + 1 :]
    out = slice(0, 2 * n_int + 1, 2 * substeps)
    return Reference(
        t=np.arange(T) * dt,
        q=q_out,
        v=v_out,
        power=p_out,
        road=U[:, out],
        road_rate=Ud[:, out],
        rms=np.sqrt(np.mean(p_out**2, axis=1)),
        mean=np.mean(p_out, axis=1),
        energy=energy,
        work_in=work_in,
        mech_start=mech_start,
        mech_end=mech_end,
        residual=work_in - energy.sum(axis=1) - (mech_end - mech_start),
    )


def integrate_cases(cases: Sequence[Any], dt: float, steps: int, substeps: int = 1) -> Reference:
    """:func:`integrate` of ``ridetherm.solve.engine.Case`` objects (their vehicle, roads and
    forces; nothing else of them is used)."""
    return integrate(
        [c.vehicle for c in cases],
        [list(c.roads) for c in cases],
        [list(c.forces) for c in cases],
        dt,
        steps,
        substeps,
    )
