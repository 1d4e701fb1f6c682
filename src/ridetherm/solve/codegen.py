"""Kernel source generated from a topology: one right-hand side, one RK4 lane kernel.

For each :class:`~ridetherm.solve.topology.Topology` this module writes a small Python module
that numba compiles and caches on disk. Its arithmetic is the right-hand side of the extended
state, straight-line code over the topology's elements and DOFs::

    D_e = b_e·q − u_e     Ḋ_e = b_e·q̇ − u̇_e     F_e = F_spring(D_e) + F_damper(Ḋ_e)
    q̈_i = (−Σ_e b_ei F_e + Σ_j g_ji F_j) / M_i
    Ẇ   = −Σ_tyres F_e u̇_e + Σ_j F_j (g_j·q̇)          work of road and powertrain [W]
    Ė_e = F_damper,e Ḋ_e                                 power dissipated in e [W] (eq. 9)

The element laws are not written here: :func:`_rhs_body` evaluates the functions of
:mod:`ridetherm.model.laws` on symbols (:class:`_Sym`), which turns the one definition of each
law into the kernel's expressions. One emitter writes this right-hand side everywhere it is
needed — as the function ``rhs`` (the adaptive cross-check calls it through ``rhs_array``) and
inline in the stage loops of ``run_groups`` —, so every integrator evaluates the same
arithmetic in the same order.

``run_groups`` integrates lane groups of runs (:func:`lanes` of them) with classic RK4. A group
keeps its state, parameters and stage values in one flat local buffer, a row of lane values per
quantity, so the arithmetic vectorises across the runs; the stages run as loops over the
lanes, two stages a loop (1–2, then 3 with the next step's stage 0), each of which fits the
registers. Its excitation comes in blocks of :data:`SUB_STEPS` steps from a group-local buffer
in the same lane layout, filled from samples shared by every run, samples per run, or a
per-run harmonic synthesis done here (one BLAS product per block). With the ride observer
(a linear comfort filter driven by the vehicle), the stages keep only the filter's input and
the filter takes its RK4 step once per step, multiplied out (:func:`filter_step`): the numbers
of integrating its states in every stage, with a quarter fewer operations (paper chain).

The text depends only on the topology and on the sources of this module and of the laws,
whose hash is part of the module's name, so a stale compiled kernel is never used.
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .topology import Topology

__all__ = [
    "LANES",
    "RIDE_SUMS",
    "SUB_STEPS",
    "Filter",
    "flops_per_step",
    "kernel_source",
    "lanes",
    "source_version",
]

#: Runs integrated side by side in one local buffer at most (one SIMD-friendly group); the
#: runs per batch are a multiple of it.
LANES = 64
#: Bytes a lane group's buffer may take: the buffer is read and written at every stage, and
#: well beyond the core's L1 data cache (48 KiB on the machine of bench/README.md: buffers of
#: 66–100 KB ran 1.7–2 times slower than of 25–50 KB) every stage waits on L2. A vehicle whose
#: rows do not fit 64 lanes in it gets 32 or 16 lanes; 40 KiB was never slower there.
L1_BUDGET = 40 * 1024
#: Steps per block of excitation samples: a block (2 · 128 + 1 samples of every column and
#: lane) and the synthesis basis rows stay in the core's L2 cache (bench/README.md).
SUB_STEPS = 128


@functools.cache
def source_version() -> str:
    """Hash of the sources a generated kernel depends on (this generator and the laws)."""
    here = Path(__file__).resolve()
    text = here.read_bytes() + (here.parent.parent / "model" / "laws.py").read_bytes()
    return hashlib.sha1(text).hexdigest()[:10]


class _Sym:
    """A symbolic number: arithmetic on it writes the expression as source text. A law's
    :func:`~ridetherm.model.laws.shared` values become named temporaries in ``sink`` (a stop's
    engagement, used by every power of its polynomial, is computed once)."""

    __slots__ = ("sink", "text")

    def __init__(self, text: str, sink: list[tuple[str, str]] | None = None) -> None:
        self.text = text
        self.sink = sink

    def _new(self, text: str, o: object = None) -> _Sym:
        sink = self.sink if self.sink is not None else getattr(o, "sink", None)
        return _Sym(text, sink)

    @staticmethod
    def _t(x: _Sym | float) -> str:
        return x.text if isinstance(x, _Sym) else repr(float(x))

    def __add__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self.text} + {self._t(o)})", o)

    def __radd__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self._t(o)} + {self.text})", o)

    def __sub__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self.text} - {self._t(o)})", o)

    def __rsub__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self._t(o)} - {self.text})", o)

    def __mul__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self.text} * {self._t(o)})", o)

    def __rmul__(self, o: _Sym | float) -> _Sym:
        return self._new(f"({self._t(o)} * {self.text})", o)

    def __neg__(self) -> _Sym:
        return self._new(f"(-{self.text})")

    def __abs__(self) -> _Sym:
        return self._new(f"abs({self.text})")

    # the variable first: max(x, b) returns b only where b > x, so a NaN x stays NaN
    def maximum(self, o: float) -> _Sym:
        return self._new(f"max({self.text}, {self._t(o)})", o)

    def minimum(self, o: float) -> _Sym:
        return self._new(f"min({self.text}, {self._t(o)})", o)

    def select_positive(self, if_positive: _Sym | float, otherwise: _Sym | float) -> _Sym:
        """``if_positive`` where this value is > 0, else ``otherwise`` (a select per lane).

        Both are evaluated before the choice, as named temporaries: a choice between two
        loads from the lane buffer is a branch the compiler may not turn into a select (it
        cannot tell that both loads are safe), and a branch keeps the lane loop scalar; a
        choice between two values in registers is one blend."""
        a, b = self._operand(if_positive), self._operand(otherwise)
        return self._new(f"({a} if {self.text} > 0.0 else {b})")

    def _operand(self, x: _Sym | float) -> str:
        if not isinstance(x, _Sym) or self.sink is None or x.text.isidentifier():
            return self._t(x)
        name = f"@{len(self.sink)}@"
        self.sink.append((name, x.text))
        return name

    def share(self) -> _Sym:
        """This value as a named temporary (computed once however often the law uses it)."""
        if self.sink is None:
            return self
        name = f"@{len(self.sink)}@"
        self.sink.append((name, self.text))
        return _Sym(name, self.sink)


def _emit(value: _Sym | float, sink: list[tuple[str, str]]) -> str:
    return value.text if isinstance(value, _Sym) else repr(float(value))


def _named(sink: list[tuple[str, str]], e: int, tag: str) -> list[tuple[str, str]]:
    """The temporaries of element ``e``'s laws as lines ``z{e}_{k}{tag} = …``."""
    return [(f"z{e}_{k}{tag}", _renamed(text, sink, e, tag)) for k, (_, text) in enumerate(sink)]


def _renamed(text: str, sink: list[tuple[str, str]], e: int, tag: str) -> str:
    for k in range(len(sink)):
        text = text.replace(f"@{k}@", f"z{e}_{k}{tag}")
    return text


@dataclass(frozen=True)
class Filter:
    """A linear filter integrated with the vehicle (the ride observer): ``ẋ_f = A x_f + B a_c``
    driven by the acceleration ``a_c = Σ_i w_i q̈_i`` of the comfort point (weights ``w`` per
    run, parameters after the topology's), output ``y = C x_f``. With it the kernel also sums,
    over the output samples, ``y²``, ``y⁴`` and ``max |y|``, and per element ``D²``, ``max |D|``,
    ``F`` and ``F²`` (``F`` the element's whole force)."""

    A: tuple[tuple[float, ...], ...]
    B: tuple[float, ...]
    C: tuple[float, ...]

    @property
    def order(self) -> int:
        return len(self.B)

    @property
    def key(self) -> str:
        return hashlib.sha1(repr(self).encode()).hexdigest()[:8]


#: Ride sums after the power sums: Σ y², Σ y⁴, max |y|, then per element Σ D², max |D|, Σ F, Σ F².
RIDE_SUMS = 3


class _Layout:
    """Row offsets of the lane buffer (each row holds ``lanes`` values)."""

    def __init__(self, t: Topology, f: Filter | None = None) -> None:
        n, m = t.n_dof, t.n_element
        self.nf = 0 if f is None else f.order
        self.npar = t.n_parameter + (0 if f is None else n)  # + the comfort weights
        self.ns = 2 * m + (0 if f is None else RIDE_SUMS + 4 * m)  # sums per lane
        self.nx = 2 * n  # positions and velocities: the states the RK4 stages advance
        self.ny = self.nx + self.nf  # the state: then the filter's (stepped in closed form)
        self.na = 1 + m  # input work W, then the energy dissipated per element
        self.nd = self.nx + self.na  # derivatives the stages sum
        # two stages a loop read their parameters from two copies (see _stage_loops); a loop
        # of one stage needs one
        fused = self.nd <= FUSE_LIMIT
        rows: dict[str, int] = {}
        at = 0
        for name, size in (
            ("Y", self.ny),  # state
            ("A", self.na),  # integrals
            ("P", self.npar),  # parameters, read by the first stage of a loop
            ("P2", self.npar if fused else 0),  # a copy, read by the second
            ("X", 3 * t.n_excitation),  # excitation at the step's start, middle and end
            ("SP", self.ns),  # Σ P_e, Σ P_e² (and the ride sums) over output samples
            ("PO", m),  # P_e at the last evaluated state
            ("DO", m if f is not None else 0),  # D_e there (ride observer)
            ("FO", m if f is not None else 0),  # F_e there (ride observer)
            ("BAD", 1),  # lane flagged by the bounds check
            ("AC", 3 if f is not None else 0),  # comfort acceleration at stages 1-3 of a step
            ("T", self.nx),  # trial state of the next stage
            ("S", self.nd),  # running stage sum k1 + 2 k2 + 2 k3
        ):
            rows[name] = at
            at += size
        if not fused:
            rows["P2"] = rows["P"]
        self.rows = rows
        self.nv = at
        # the most lanes (of 64, 32, 16) whose buffer stays in L1_BUDGET; 16 at the least,
        # two 512-bit vectors a row
        self.lanes = next((n for n in (LANES, LANES // 2) if 8 * at * n <= L1_BUDGET), LANES // 4)


def _weighted(w: float | None, var: str, par: str) -> str:
    if w == 1.0:
        return f"+ {var}"
    if w == -1.0:
        return f"- {var}"
    return f"+ {par} * {var}"


def _sum(terms: list[str]) -> str:
    return " ".join(terms).removeprefix("+ ") or "0.0"


def _rhs_body(
    t: Topology,
    q: list[str],
    v: list[str],
    x: list[str],
    p: list[str],
    indent: str,
    tag: str,
    filt: Filter | None = None,
    fs: list[str] | None = None,
) -> tuple[list[str], list[str], list[str]]:
    """The right-hand side as straight-line source.

    ``q, v, x, p`` are the expressions of the positions, velocities, excitation columns and
    parameters; ``tag`` suffixes the local names so that the body can be written twice in one
    loop. Returns the lines, the derivative expressions (q̇, q̈, Ẇ, Ė_e) and the deformation
    expressions (D_e…, Ḋ_e…).
    """
    n, m = t.n_dof, t.n_element
    body = []
    slot = n  # parameters after 1/M
    force_terms: dict[int, list[str]] = {i: [] for i in range(n)}
    weights: dict[int, dict[int, str]] = {}  # per element, its parameter weights by DOF
    lead_of = [e if t.alias[e] < 0 else t.alias[e] for e in range(m)]
    # the forces each lead element's incidence row carries, with their signs: its own and its
    # aliases' (+), and those of elements whose row is a difference of two rows (±)
    carried: dict[int, list[tuple[str, str]]] = {}
    for e, conn in enumerate(t.connects):
        lead, diff = lead_of[e], t.difference[e]
        if lead == e and diff is None:
            weights[e] = {}
            for d, c in conn:
                if c is None:
                    weights[e][d] = p[slot]
                    slot += 1
        (spring, s_shape), (damper, d_shape) = t.springs[e], t.dampers[e]
        k = [_Sym(s) for s in p[slot : slot + len(spring.parameters(s_shape))]]
        slot += len(k)
        c_ = [_Sym(s) for s in p[slot : slot + len(damper.parameters(d_shape))]]
        slot += len(c_)
        D, V, fd, F = (f"{s}{e}{tag}" for s in ("D", "V", "fd", "F"))
        if diff is not None:  # b_e = b_i − b_j: D_e = D_i − D_j (an anti-roll bar)
            i, j = diff
            body.append(f"{indent}{D} = D{i}{tag} - D{j}{tag}")
            body.append(f"{indent}{V} = V{i}{tag} - V{j}{tag}")
        elif lead == e:
            pars = weights[e]
            dq = _sum([_weighted(c, q[d], pars.get(d, "")) for d, c in conn])
            dv = _sum([_weighted(c, v[d], pars.get(d, "")) for d, c in conn])
            r = t.road[e]
            if r >= 0:
                dq += f" - {x[2 * r]}"
                dv += f" - {x[2 * r + 1]}"
            body.append(f"{indent}{D} = {dq}")
            body.append(f"{indent}{V} = {dv}")
        else:  # the deformation of the element it shares its incidence row with
            D, V = f"D{lead}{tag}", f"V{lead}{tag}"
        local: list[tuple[str, str]] = []  # the law's shared subexpressions
        elastic = _emit(spring.evaluate(_Sym(D, local), k, s_shape), local)
        if damper.dissipates:
            force = _emit(damper.evaluate(_Sym(V, local), _Sym(D, local), c_, d_shape), local)
            body += [f"{indent}{name} = {text}" for name, text in _named(local, e, tag)]
            body.append(f"{indent}{fd} = {_renamed(force, local, e, tag)}")
            body.append(f"{indent}{F} = {_renamed(elastic, local, e, tag)} + {fd}")
        else:
            body += [f"{indent}{name} = {text}" for name, text in _named(local, e, tag)]
            body.append(f"{indent}{F} = {_renamed(elastic, local, e, tag)}")
        if diff is not None:
            carried.setdefault(diff[0], []).append(("+", F))
            carried.setdefault(diff[1], []).append(("-", F))
        else:
            carried.setdefault(lead, []).append(("+", F))
    for lead, forces in sorted(carried.items()):
        if len(forces) == 1:
            F = forces[0][1]
        else:  # the row's force acts once
            F = f"G{lead}{tag}"
            body.append(f"{indent}{F} = {_sum([f'{sg} {name}' for sg, name in forces])}")
        pars = weights[lead]
        for d, c in t.connects[lead]:  # −b_e F_e on each DOF the element connects
            force_terms[d].append(
                f"- {F}" if c == 1.0 else f"+ {F}" if c == -1.0 else f"- {pars.get(d)} * {F}"
            )
    work = [f"- F{e}{tag} * {x[2 * t.road[e] + 1]}" for e in range(m) if t.road[e] >= 0]
    for j, f in enumerate(t.forces):
        xf = x[2 * t.n_road + j]
        gv = []
        for d, c in f:
            par = ""
            if c is None:
                par = p[slot]
                slot += 1
            force_terms[d].append(_weighted(c, xf, par))
            gv.append(_weighted(c, v[d], par))
        work.append(f"+ {xf} * ({_sum(gv)})")
    if slot != t.n_parameter:
        raise AssertionError("parameter slots out of step with Topology.parameter_names")
    for i in range(n):
        body.append(f"{indent}a{i}{tag} = ({_sum(force_terms[i])}) * {p[i]}")
    body.append(f"{indent}dW{tag} = {_sum(work)}")
    derivs = list(v) + [f"a{i}{tag}" for i in range(n)]
    if filt is not None:  # the ride observer's input: the comfort point's acceleration a_c
        wc = p[t.n_parameter : t.n_parameter + n]
        body.append(f"{indent}ac{tag} = {' + '.join(f'{wc[i]} * a{i}{tag}' for i in range(n))}")
    if filt is not None and fs is not None:  # the filter's derivatives, driven by a_c
        for i in range(filt.order):
            terms = [
                f"{filt.A[i][j]!r} * {fs[j]}" for j in range(filt.order) if filt.A[i][j] != 0.0
            ]
            if filt.B[i] != 0.0:
                terms.append(f"{filt.B[i]!r} * ac{tag}")
            body.append(f"{indent}xf{i}{tag} = {' + '.join(terms) or '0.0'}")
        derivs += [f"xf{k}{tag}" for k in range(filt.order)]
    derivs += [f"dW{tag}"]
    derivs += [
        f"fd{e}{tag} * V{lead_of[e]}{tag}" if t.dampers[e][0].dissipates else "0.0"
        for e in range(m)
    ]
    checks = [f"D{lead_of[e]}{tag}" for e in range(m)] + [f"V{lead_of[e]}{tag}" for e in range(m)]
    return body, derivs, checks


def _inline(
    t: Topology,
    lay: _Layout,
    state: str | list[str],
    ex: int,
    prow: str,
    indent: str,
    tag: str,
    f: Filter | None = None,
) -> list[str]:
    """The right-hand side inline for lane ``r``: the positions and velocities from buffer
    rows ``state`` (or the local names given), the excitation from the rows of point ``ex``
    (0, 1, 2: the step's start, middle, end), the parameters from rows ``prow``. Defines
    ``k{tag}_i`` (derivatives of the ``nd`` summed quantities), ``dv{tag}_i`` (deformations)
    and, with the ride observer ``f``, ``ac{tag}`` (its input; the filter itself is stepped in
    closed form, see :func:`_filter_step`)."""
    R, L = lay.rows, lay.lanes
    if isinstance(state, str):
        lines = [f"{indent}y{i}{tag} = w[{(R[state] + i) * L} + r]" for i in range(lay.nx)]
        y = [f"y{i}{tag}" for i in range(lay.nx)]
    else:
        lines, y = [], list(state)
    X = lay.rows["X"] + ex * t.n_excitation
    x = [f"w[{(X + c) * L} + r]" for c in range(t.n_excitation)]
    p = [f"w[{(R[prow] + k) * L} + r]" for k in range(lay.npar)]
    n = t.n_dof
    body, derivs, checks = _rhs_body(t, y[:n], y[n : 2 * n], x, p, indent, tag, f)
    lines += body
    lines += [f"{indent}k{tag}_{i} = {d}" for i, d in enumerate(derivs)]
    lines += [f"{indent}dv{tag}_{i} = {c}" for i, c in enumerate(checks)]
    return lines


#: Derivatives of the extended state above which each RK4 stage gets its loop of its own: two
#: stages of a full car's right-hand side in one loop body exceed the vector registers, the
#: compiler then narrows or drops the vectorisation (bench/README.md).
FUSE_LIMIT = 20


#: Lane groups of at most this many lanes (large vehicles, whose buffer limits the lanes) run
#: their lane loops over all L lanes, the unused lanes of a last, partial group computing
#: zeros (their buffer rows are zero: 1/M = 0 holds them at rest). With a constant count that
#: is a multiple of the vector width LLVM needs no scalar copy of each loop for the remaining
#: lanes: alone, this cut the first-use compile of the full cars by a quarter to a half
#: (measured under load). A small vehicle's groups of 64 lanes keep the count of their runs: a
#: single run computes one lane, not 64.
CONSTANT_TRIP = 16


def _fused(lay: _Layout) -> bool:
    """Two RK4 stages per lane loop (small vehicles) or one (large ones)."""
    return lay.nd <= FUSE_LIMIT


#: RK4 of the linear filter ``ẋ = A x + B u`` over one step of length h, ``H = h A``, with the
#: inputs ``u_1 … u_4`` of its four stages: ``x⁺ = (I + H + H²/2 + H³/6 + H⁴/24) x
#: + (h/6) Σ_s (Σ_k c_sk H^k) B u_s`` — the stages multiplied out. ``c_sk`` per stage:
RK4_INPUT = ((1.0, 1.0, 0.5, 0.25), (2.0, 1.0, 0.5), (2.0, 1.0), (1.0,))


def _filter_powers(f: Filter) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``A^k`` (k = 0 … 4) and ``A^k B`` (k = 0 … 3) of the filter."""
    A, B = np.array(f.A, dtype=float), np.array(f.B, dtype=float)
    Ak = [np.eye(f.order)]
    for _ in range(4):
        Ak.append(Ak[-1] @ A)
    return Ak, [a @ B for a in Ak[:4]]


def filter_step(f: Filter, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The RK4 step of the ride observer's filter multiplied out (:data:`RK4_INPUT`): ``M``
    (order × order) and ``G`` (4 × order), so that ``x⁺ = M x + Σ_s G[s] u_s`` is the RK4 step
    of ``ẋ = A x + B u`` with stage inputs ``u_s`` (up to round-off). The kernel evaluates the
    same polynomials in ``h`` (:func:`_filter_step`)."""
    Ak, AkB = _filter_powers(f)
    M = sum((h**k / math.factorial(k) * Ak[k] for k in range(5)), start=np.zeros_like(Ak[0]))
    G = np.array([h / 6 * sum(c * h**k * AkB[k] for k, c in enumerate(cs)) for cs in RK4_INPUT])
    return M, G


def _filter_step(f: Filter) -> tuple[list[str], list[list[int]], list[list[bool]]]:
    """The coefficients of :func:`filter_step` as source evaluated once per kernel call (they
    depend on the step ``h``): ``fm{i}_{j}`` and ``fg{s}_{i}``; with the entries of ``M`` that
    can be non-zero (of ``A``'s pattern: a cascade of sections is block lower triangular) and
    of ``G``."""
    Ak, AkB = _filter_powers(f)
    nz = np.any([a != 0.0 for a in Ak], axis=0)
    cols = [[j for j in range(f.order) if nz[i, j]] for i in range(f.order)]
    lines = ["    hp = (1.0, h, h * h, h * h * h, h * h * h * h)"]
    for i in range(f.order):
        for j in cols[i]:
            terms = [f"hp[{k}] * {Ak[k][i, j] / math.factorial(k)!r}" for k in range(5)]
            lines.append(f"    fm{i}_{j} = {' + '.join(terms)}")
    gnz = []
    for s, cs in enumerate(RK4_INPUT):
        row = []
        for i in range(f.order):
            terms = [f"hp[{k + 1}] * {c * AkB[k][i] / 6.0!r}" for k, c in enumerate(cs)]
            row.append(any(AkB[k][i] != 0.0 for k in range(len(cs))))
            if row[-1]:
                lines.append(f"    fg{s}_{i} = {' + '.join(terms)}")
        gnz.append(row)
    return lines, cols, gnz


def _stage_loops(t: Topology, lay: _Layout, f: Filter | None) -> dict[str, list[str]]:
    """The three lane loops of a step, written into ``run_groups`` (a call per loop and step
    would cost a single run about a third of its time).

    The two stages of a loop read their parameters from two copies (rows ``P`` and ``P2``):
    from one copy the compiler keeps them in registers across both stages and spills other
    values instead (bench/README.md).

    With the ride observer ``f``, the stages keep its input ``a_c`` (rows ``AC``) and the
    filter is stepped once per step, after the last stage, by the RK4 step multiplied out
    (:func:`filter_step`): the same numbers as integrating its states in every stage, with a
    matrix product in place of four stage evaluations.
    """
    R, L, nx, ny, na, nd, m = lay.rows, lay.lanes, lay.nx, lay.ny, lay.na, lay.nd, t.n_element
    i16, i20 = " " * 16, " " * 20
    # the lane count of the loops: see CONSTANT_TRIP
    trip = "L" if L <= CONSTANT_TRIP else "nl"
    ac = R.get("AC", 0)
    # the heat of an element that cannot dissipate (a bar, a dry stop) is 0: its rows are
    # never written (they stay at their start, 0), so the loops move no zeros around
    live = [i for i in range(nd) if not (i > nx and not t.dampers[i - nx - 1][0].dissipates)]
    heated = [e for e in range(m) if t.dampers[e][0].dissipates]
    st0 = [f"{i16}for r in range({trip}):"]
    st0 += _inline(t, lay, "Y", 0, "P", i20, "a", f)
    st0 += [f"{i20}w[{(R['S'] + i) * L} + r] = ka_{i}" for i in live]
    st0 += [
        f"{i20}w[{(R['T'] + i) * L} + r] = w[{(R['Y'] + i) * L} + r] + hh * ka_{i}"
        for i in range(nx)
    ]
    st0 += [f"{i20}w[{(R['PO'] + e) * L} + r] = ka_{nx + 1 + e}" for e in heated]
    if f is not None:  # the state's deformations and forces, for the t = 0 sample
        st0 += [f"{i20}w[{ac * L} + r] = aca"]
        st0 += [f"{i20}w[{(R['DO'] + e) * L} + r] = dva_{e}" for e in range(m)]
        st0 += [f"{i20}w[{(R['FO'] + e) * L} + r] = F{e}a" for e in range(m)]

    if not _fused(lay):  # one stage per loop: a large vehicle's stage fills the registers alone
        s12 = []
        for stage, (hx, prow) in enumerate((("hh", "P"), ("h", "P2")), start=1):  # 2 and 3
            s12 += [f"{i16}for r in range({trip}):"]
            s12 += _inline(t, lay, "T", 1, prow, i20, "a", f)
            s12 += [
                f"{i20}w[{(R['S'] + i) * L} + r] = w[{(R['S'] + i) * L} + r] + 2.0 * ka_{i}"
                for i in live
            ]
            s12 += [
                f"{i20}w[{(R['T'] + i) * L} + r] = w[{(R['Y'] + i) * L} + r] + {hx} * ka_{i}"
                for i in range(nx)
            ]
            if f is not None:
                s12 += [f"{i20}w[{(ac + stage) * L} + r] = aca"]
    else:
        s12 = [f"{i16}for r in range({trip}):"]
        s12 += _inline(t, lay, "T", 1, "P", i20, "a", f)
        s12 += [f"{i20}t{i} = w[{(R['Y'] + i) * L} + r] + hh * ka_{i}" for i in range(nx)]
        s12 += _inline(t, lay, [f"t{i}" for i in range(nx)], 1, "P2", i20, "b", f)
        s12 += [
            f"{i20}w[{(R['S'] + i) * L} + r] = (w[{(R['S'] + i) * L} + r] "
            f"+ 2.0 * ka_{i}) + 2.0 * kb_{i}"
            for i in live
        ]
        s12 += [
            f"{i20}w[{(R['T'] + i) * L} + r] = w[{(R['Y'] + i) * L} + r] + h * kb_{i}"
            for i in range(nx)
        ]
        if f is not None:
            s12 += [f"{i20}w[{(ac + 1) * L} + r] = aca", f"{i20}w[{(ac + 2) * L} + r] = acb"]

    s30 = [f"{i16}for r in range({trip}):"]
    s30 += _inline(t, lay, "T", 2, "P", i20, "a", f)
    for i in range(nx):
        y_i, s_i = (R["Y"] + i) * L, (R["S"] + i) * L
        s30.append(f"{i20}n{i} = w[{y_i} + r] + h6 * (w[{s_i} + r] + ka_{i})")
        s30.append(f"{i20}w[{(R['Y'] + i) * L} + r] = n{i}")
    for a in range(na):
        i = nx + a
        if i not in live:
            continue
        s30.append(f"{i20}w[{(R['A'] + a) * L} + r] += h6 * (w[{(R['S'] + i) * L} + r] + ka_{i})")
    if f is not None:  # the filter's RK4 step multiplied out, from its stage inputs
        _, cols, gnz = _filter_step(f)
        u = [f"w[{(ac + s) * L} + r]" for s in range(3)] + ["aca"]
        for i in range(f.order):
            terms = [f"fm{i}_{j} * w[{(R['Y'] + nx + j) * L} + r]" for j in cols[i]]
            terms += [f"fg{s}_{i} * {u[s]}" for s in range(4) if gnz[s][i]]
            s30.append(f"{i20}n{nx + i} = {' + '.join(terms) or '0.0'}")
        s30 += [f"{i20}w[{(R['Y'] + nx + i) * L} + r] = n{nx + i}" for i in range(f.order)]
    if not _fused(lay):  # stage 3 alone; the next stage 0 in a loop of its own, from Y
        s30 += [f"{i16}for r in range({trip}):"]
        s30 += [f"{i20}n{i} = w[{(R['Y'] + i) * L} + r]" for i in range(ny)]
    s30 += _inline(t, lay, [f"n{i}" for i in range(nx)], 2, "P2", i20, "b", f)
    s30 += [f"{i20}w[{(R['S'] + i) * L} + r] = kb_{i}" for i in live]
    s30 += [f"{i20}w[{(R['T'] + i) * L} + r] = n{i} + hh * kb_{i}" for i in range(nx)]
    # the new state's power; summed (weight ow = 1) where it is an output sample
    for e in heated:
        pe = f"kb_{nx + 1 + e}"
        s30.append(f"{i20}w[{(R['PO'] + e) * L} + r] = {pe}")
        s30.append(f"{i20}w[{(R['SP'] + e) * L} + r] += ow * {pe}")
        s30.append(f"{i20}w[{(R['SP'] + m + e) * L} + r] += ow * {pe} * {pe}")
    if f is not None:  # the ride observer: the filter output and every element's D and F
        s30.append(f"{i20}w[{ac * L} + r] = acb")
        sp = R["SP"] + 2 * m
        yw = " + ".join(f"{c!r} * n{nx + k}" for k, c in enumerate(f.C) if c != 0.0)
        s30.append(f"{i20}yw = {yw or '0.0'}")
        s30.append(f"{i20}yw2 = yw * yw")
        s30.append(f"{i20}w[{sp * L} + r] += ow * yw2")
        s30.append(f"{i20}w[{(sp + 1) * L} + r] += ow * yw2 * yw2")
        s30.append(f"{i20}w[{(sp + 2) * L} + r] = max(w[{(sp + 2) * L} + r], ow * abs(yw))")
        for e in range(m):
            o = sp + RIDE_SUMS
            s30.append(f"{i20}w[{(R['DO'] + e) * L} + r] = dvb_{e}")
            s30.append(f"{i20}w[{(R['FO'] + e) * L} + r] = F{e}b")
            s30.append(f"{i20}w[{(o + e) * L} + r] += ow * dvb_{e} * dvb_{e}")
            s30.append(
                f"{i20}w[{(o + m + e) * L} + r] = max(w[{(o + m + e) * L} + r], ow * abs(dvb_{e}))"
            )
            s30.append(f"{i20}w[{(o + 2 * m + e) * L} + r] += ow * F{e}b")
            s30.append(f"{i20}w[{(o + 3 * m + e) * L} + r] += ow * F{e}b * F{e}b")
    # Σ D² ≤ bd² and Σ Ḋ² ≤ bv² imply every |D_e| ≤ bd and |Ḋ_e| ≤ bv; NaN compares false and
    # inf exceeds the bound, so a non-finite lane is flagged too. A flagged lane is checked
    # element by element (classify), which tells a failure from a false alarm.
    own = [e for e in range(m) if t.alias[e] < 0]  # an alias's deformation is its lead's
    # as running sums (sd_k = sd_{k-1} + D², in the order of a + b + … written out), which
    # _hoisted moves up to each deformation: the deformations need not all be held to the end
    for x, o in (("sd", 0), ("sv", m)):
        for k, e in enumerate(own):
            sq = f"dvb_{o + e} * dvb_{o + e}"
            s30.append(f"{i20}{x}{k} = {sq}" if k == 0 else f"{i20}{x}{k} = {x}{k - 1} + {sq}")
    s30.append(f"{i20}ok = (sd{len(own) - 1} <= bd2) & (sv{len(own) - 1} <= bv2)")
    s30.append(f"{i20}w[{(R['BAD']) * L} + r] = 0.0 if ok else 1.0")
    # an integer count: a floating-point reduction would keep the loop from vectorising
    s30.append(f"{i20}nbad += 0 if ok else 1")
    return {"stage0": _hoisted(st0), "stages12": _hoisted(s12), "stage30": _hoisted(s30)}


_NAME = re.compile(r"\b[A-Za-z_]\w*\b")
_ADDR = re.compile(r"w\[([^\]]*)\]")
_KEYWORDS = frozenset({"w", "r", "max", "min", "abs", "if", "else", "and", "or", "not"})


def _hoisted(lines: list[str]) -> list[str]:
    """The lane loops' lines with every store to the buffer (and every derivative it stores)
    moved up to just after the last line it depends on: the values it reads, the earlier reads
    and writes of its row. Each value is computed by the same operations from the same
    operands as before, so the results do not change; the values die sooner, so fewer are held
    at once (fewer spills)."""
    out: list[str] = []
    body: list[str] = []

    def flush() -> None:
        placed: list[tuple[str, set[str], set[str], set[str]]] = []  # line, defs, uses, rows
        for line in body:
            code = line.strip()
            lhs, op, rhs = code.partition(" = ") if " += " not in code else code.partition(" += ")
            rows = set(_ADDR.findall(code))
            uses = set(_NAME.findall(_ADDR.sub("", rhs))) - _KEYWORDS
            store = lhs.startswith("w[")
            defs = set() if store else {lhs}
            if op == " += ":
                uses |= defs
            movable = (
                store
                or lhs.startswith(("ka_", "kb_", "dva_", "dvb_"))
                or re.fullmatch(r"(n|sd|sv)\d+", lhs) is not None
            )
            at = len(placed)
            if movable:
                at = 0
                for k, (_, d, _u, rw) in enumerate(placed):
                    if d & uses or d & defs or (rows & rw):
                        at = k + 1
            placed.insert(at, (line, defs, uses, rows))
        out.extend(x[0] for x in placed)
        body.clear()

    for line in lines:
        if line.lstrip().startswith("for r in range"):
            flush()
            out.append(line)
        else:
            body.append(line)
    flush()
    return out


def _rhs_functions(t: Topology, lay: _Layout, f: Filter | None) -> list[str]:
    n = t.n_dof
    q = [f"q{i}" for i in range(n)]
    v = [f"v{i}" for i in range(n)]
    xf = [f"s{k}" for k in range(lay.nf)]
    x = [f"x{c}" for c in range(t.n_excitation)]
    p = [f"p{k}" for k in range(lay.npar)]
    body, derivs, checks = _rhs_body(t, q, v, x, p, "    ", "", f, xf)
    R, m = lay.rows, t.n_element
    cls = _inline(t, lay, "Y", 2, "P", "    ", "c", f)
    out = [
        "@nb.njit(cache=True, fastmath=FM)",
        f"def rhs({', '.join(q + v + xf + x + p)}):",
        '    """Derivatives of the extended state (q̇, q̈, Ẇ, Ė) and the deformations (D, Ḋ)."""',
        *body,
        f"    return ({', '.join(derivs)},), ({', '.join(checks)},)",
        "",
        "",
        "@nb.njit(cache=True, fastmath=FM)",
        "def rhs_array(y, x, p, out):",
        '    """rhs on arrays: y the state (q, q̇), x the excitation, p the parameters."""',
        f"    k, dv = rhs({', '.join([f'y[{i}]' for i in range(lay.ny)] + [f'x[{c}]' for c in range(t.n_excitation)] + [f'p[{k}]' for k in range(lay.npar)])})",  # noqa: E501
        f"    for i in range({len(derivs)}):",
        "        out[i] = k[i]",
        "",
        "",
        "@nb.njit(cache=True, fastmath=FM)",
        "def classify(w, r, bound_d, bound_v):",
        '    """(element, status) of the first element of lane r out of bounds at the state Y',
        '    and the excitation at the step\'s end; (-1, 0) if none (a false alarm)."""',
        *cls,
    ]
    for e in range(m):
        out += [
            f"    if not (np.isfinite(dvc_{e}) and np.isfinite(dvc_{m + e})):",
            f"        return {e}, 1",
            f"    if abs(dvc_{e}) > bound_d or abs(dvc_{m + e}) > bound_v:",
            f"        return {e}, 2",
        ]
    out += [
        "    return -1, 0",
        "",
        "",
        "@nb.njit(cache=True)",
        "def retire(w, r):",
        '    """Park a failed lane at rest: state, integrals, parameters and stages zeroed',
        '    (1/M = 0 keeps it there whatever the excitation); its sums are kept."""',
        f"    for v in range({lay.nv}):",
        f"        if v < {R['SP']} or v >= {R['BAD']}:",
        "            w[v * L + r] = 0.0",
    ]
    return out


def lanes(t: Topology, f: Filter | None = None) -> int:
    """Runs per lane group of the kernel of topology ``t`` (with the ride observer ``f``)."""
    return _Layout(t, f).lanes


def flops_per_step(t: Topology, f: Filter | None = None) -> int:
    """Floating-point operations of one RK4 step of one run (an FMA counts two), counted in
    the generated lane loops of a step (stages 1–2, stage 3 with the next stage 0 and its
    output sample): the bound a benchmark sets the measured time against."""
    loops = _stage_loops(t, _Layout(t, f), f)
    n = 0
    for line in loops["stages12"] + loops["stage30"]:
        code = re.sub(r"\[[^\]]*\]", "", line.split("#")[0])  # index arithmetic is not FP
        if "=" not in code or code.strip().startswith("for "):
            continue
        rhs = code.split("=", 1)[1]
        n += len(re.findall(r"(?<![e\d])[-+*/](?!=)", rhs)) + len(
            re.findall(r"\babs\(|\bmax\(", rhs)
        )
        n += 1 if re.search(r"[-+*/]=", code) else 0  # an augmented assignment adds one
    return n


def kernel_source(t: Topology, f: Filter | None = None) -> str:
    """The source text of the kernel module of topology ``t`` (with the ride observer's
    filter ``f``, if given)."""
    lay = _Layout(t, f)
    R = lay.rows
    loops = _stage_loops(t, lay, f)
    head = f'''"""Kernel of topology {t.key}, generated by ridetherm.solve.codegen; do not edit.

{t!r}
"""

import numba as nb
import numpy as np

FM = {{"contract"}}  # fused multiply-add only: NaN and inf keep their meaning
L = {lay.lanes}
SUB = {SUB_STEPS}
NY, NA, ND, NE, NQ, NPAR, NV = {lay.ny}, {lay.na}, {lay.ny + lay.na}, {t.n_element}, \\
    {t.n_excitation}, {lay.npar}, {lay.nv}
NS = {lay.ns}  # sums per run (power, then the ride observer's)
NF = {lay.nf}  # filter states (ride observer)
ROWS = {R!r}
'''
    fill = '''

@nb.njit(cache=True)
def aligned_zeros(n):
    """n zeros starting on a 64-byte boundary (numba aligns arrays to 32 bytes only, and a
    512-bit load that straddles two cache lines costs two)."""
    buf = np.zeros(n + 8)
    a = (8 - (buf.ctypes.data // 8) % 8) % 8
    return buf[a : a + n]
'''
    Y, A, P, P2, X, SP, PO, DO, FO, BAD = (
        R[k] for k in ("Y", "A", "P", "P2", "X", "SP", "PO", "DO", "FO", "BAD")
    )
    # the ride observer's filter step: its coefficients depend on h, once per call
    fstep = "\n".join(_filter_step(f)[0]) if f is not None else ""
    driver = f'''

@nb.njit(cache=True, nogil=True, fastmath=FM)
def run_groups(g_lo, g_hi, params, xsh, xpr, basis, coef, src, h, n_out, substeps, step0,
               bound_d, bound_v, y_all, acc_all, sums, status, fail_step, fail_element,
               xends, store):
    """Advance lane groups g_lo … g_hi − 1 by n_out output steps of substeps RK4 steps each.

    The excitation at internal half-step j of the chunk, column c (src[c] = kind, index):
    xsh[j, index] (kind 0, shared by every run), xpr[g, j, index L + r] (kind 1, sampled per
    run) or (basis[j] @ coef[g])[index L + r] (kind 2, per run, synthesised here a block at a
    time). xends[b, 0] receives the excitation at the chunk's start, xends[b, 1] at its end
    (for the energy balance). With store.shape[0] > 0, store[b, s] receives (q, q̇, P) at the
    chunk's output samples s = 0 (its start) … n_out.
    """
    B = params.shape[0]
    big = np.finfo(np.float64).max
    bd2 = min(bound_d * bound_d, big)
    bv2 = min(bound_v * bound_v, big)
    hh = 0.5 * h
    h6 = h / 6.0
{fstep}
    W = NQ * L
    blk = SUB * substeps  # internal steps per block
    rows = 2 * blk + 1  # half-step samples per block
    m = 2 * n_out * substeps + 1  # half-step samples in the chunk
    synth = coef.shape[0] > 0
    local = aligned_zeros((rows if synth else 1) * coef.shape[2]).reshape(
        (rows if synth else 1, coef.shape[2]))
    storing = store.shape[0] > 0
    for g in range(g_lo, g_hi):
        b0 = g * L
        nl = min(L, B - b0)
        w = aligned_zeros(NV * L)
        for r in range(nl):
            b = b0 + r
            for v in range(NY):
                w[({Y} + v) * L + r] = y_all[b, v]
            for v in range(NA):
                w[({A} + v) * L + r] = acc_all[b, v]
            for p in range(NPAR):
                w[({P} + p) * L + r] = params[b, p]
                w[({P2} + p) * L + r] = params[b, p]
            for v in range(NS):
                w[({SP} + v) * L + r] = sums[b, v]
            if status[b] != 0:
                retire(w, r)
        c0 = 0
        for s in range(n_out):
            for sub in range(substeps):
                i = s * substeps + sub
                j = 2 * i
                if synth and j % (2 * blk) == 0:  # a new block of samples j … j + 2 blk
                    c0 = j
                    np.dot(basis[c0 : c0 + min(rows, m - c0)], coef[g], local[: min(rows, m - c0)])
                # the step's samples into the rows of its start (first step only), middle
                # and end: the lane loops then read and write one buffer at fixed offsets,
                # which the compiler vectorises without run-time alias checks
                for pt in range(0 if i == 0 else 1, 3):
                    jj = j + pt
                    for c in range(NQ):
                        row = ({X} + pt * NQ + c) * L
                        kind = src[c, 0]
                        col = src[c, 1]
                        if kind == 0:
                            val = xsh[jj, col]
                            for r in range(nl):
                                w[row + r] = val
                        elif kind == 1:
                            for r in range(nl):
                                w[row + r] = xpr[g, jj, col * L + r]
                        else:
                            for r in range(nl):
                                w[row + r] = local[jj - c0, col * L + r]
                if i == 0:  # stage 0 of the chunk's first step
                    for r in range(nl):
                        for c in range(NQ):
                            xends[b0 + r, 0, c] = w[({X} + c) * L + r]
{chr(10).join("    " + x for x in loops["stage0"])}
                    if step0 == 0:  # the t = 0 sample is an output sample
                        for r in range(nl):
                            for e in range(NE):
                                pe = w[({PO} + e) * L + r]
                                w[({SP} + e) * L + r] += pe
                                w[({SP} + NE + e) * L + r] += pe * pe
                            if NF > 0:  # the filter starts at rest: y = 0
                                for e in range(NE):
                                    d = w[({DO} + e) * L + r]
                                    fe = w[({FO} + e) * L + r]
                                    o = {SP} + 2 * NE + {RIDE_SUMS}
                                    w[(o + e) * L + r] += d * d
                                    w[(o + NE + e) * L + r] = max(w[(o + NE + e) * L + r], abs(d))
                                    w[(o + 2 * NE + e) * L + r] += fe
                                    w[(o + 3 * NE + e) * L + r] += fe * fe
                    if storing:
                        for r in range(nl):
                            for v in range(NY):
                                store[b0 + r, 0, v] = w[({Y} + v) * L + r]
                            for e in range(NE):
                                store[b0 + r, 0, NY + e] = w[({PO} + e) * L + r]
{chr(10).join(loops["stages12"])}
                out = sub == substeps - 1
                ow = 1.0 if out else 0.0
                nbad = 0
{chr(10).join(loops["stage30"])}
                if nbad > 0:
                    for r in range(nl):
                        b = b0 + r
                        if w[{BAD} * L + r] != 0.0 and status[b] == 0:
                            el, kind = classify(w, r, bound_d, bound_v)
                            if kind == 0:  # a false alarm of the summed check
                                w[{BAD} * L + r] = 0.0
                                continue
                            status[b] = kind
                            fail_step[b] = step0 + s + 1
                            fail_element[b] = el
                            retire(w, r)
                if storing and out:
                    for r in range(nl):
                        if status[b0 + r] == 0:
                            for v in range(NY):
                                store[b0 + r, s + 1, v] = w[({Y} + v) * L + r]
                            for e in range(NE):
                                store[b0 + r, s + 1, NY + e] = w[({PO} + e) * L + r]
        for r in range(nl):
            b = b0 + r
            for c in range(NQ):
                xends[b, 1, c] = w[({X} + 2 * NQ + c) * L + r]
            for v in range(NY):
                y_all[b, v] = w[({Y} + v) * L + r]
            for v in range(NA):
                acc_all[b, v] = w[({A} + v) * L + r]
            for v in range(NS):
                sums[b, v] = w[({SP} + v) * L + r]
'''
    return head + "\n\n" + "\n".join(_rhs_functions(t, lay, f)) + fill + driver
