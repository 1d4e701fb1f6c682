"""Stability pre-check of the fixed-step RK4 run, for every vehicle of the incidence formulation.

Before a run the vehicle is linearised (:mod:`ridetherm.model.linear`) and the eigenvalues
``λ`` of its state matrix are compared with the absolute-stability region of classic RK4::

    R(z) = 1 + z + z²/2 + z³/6 + z⁴/24,        stable  ⇔  |R(hλ)| ≤ 1

(real-axis limit ``z ≈ −2.785``, imaginary-axis limit ``|z| = 2√2``; Hairer & Wanner,
*Solving Ordinary Differential Equations II*, Springer, 2nd ed. 1996, §IV.2). In order:

1. **Static stability** (:func:`check_static_stability`). The vehicle at rest must have a
   positive definite stiffness matrix ``K = Σ_e k_1,e b_e b_eᵀ``. A negative spring rate that
   makes ``K`` indefinite gives the state matrix an eigenvalue with a positive real part
   whatever the damping (Kelvin–Tait–Chetaev theorem: dissipation cannot stabilise an
   equilibrium that is not a minimum of the potential energy; Merkin, *Introduction to the
   Theory of Stability*, Springer, 1997): the vehicle itself diverges, and no step
   can help. It is refused, naming the element. A mode that no spring holds at all (zero
   frequency) is refused too.
2. **Expected response** (:func:`response_bounds`): statistical linearisation of the element
   laws (:func:`ridetherm.model.equivalent.equivalent_linear`) driven by every road contact's
   own profile (with its phases: a rear wheel sees the front track delayed) and every
   powertrain force; per element the stationary RMS times a crest factor of 4, **plus** the
   start transient: the run starts from rest while the road and the forces do not, so the
   vehicle first rings in its own modes from the mismatch between the rest state and the
   stationary state at ``t = 0``.
3. **Step limit**: the largest RK4-stable step ``h(s)`` of the vehicle linearised at ``s``
   times the expected bounds, for ``s`` from 0 (at rest) to 1 (at the bound) on
   :data:`PATH_POINTS` points; ``h_max = SAFETY_FACTOR · min_s h(s)``.

Why the previous two-point check (at rest and at the stationary bound, no start transient, no
safety factor) was not conservative: a stiff tyre (``x1 = 5.6e8 N/m`` on the paper's ICE
vehicle, Demić, Tables 1–2) with the road cut at 166 Hz (``solver.dt = 3 ms``, 3 sub-steps)
passed at an internal step of 1 ms against a limit of 1.09 ms and diverged at ``t = 0.23 s``;
with ``dt = 5 ms`` and 5 sub-steps (limit 1.03 ms) it diverged at ``t = 5 ms``. Two causes,
both measured on the paper's chain:

* *The start transient.* A wheel on a stiff tyre starts at rest above a road that is not at
  zero (``u(0) ≈ 11 mm``) and rings at wheel hop with ``|Ḋ| ≈ ω u(0)``: in the 3 ms case the
  tyre reaches 23 m/s at ``t = 0.4 ms`` against a stationary bound of 3.3 m/s; with a 40 kg
  wheel and the road cut at 50 Hz the suspension reaches 17 m/s against 5.1 m/s, where its
  quadratic damper's tangent ``c_1 + 2 c_2 |Ḋ|`` is 35 times its value at rest. Stationary
  statistics cannot see it; the transient term of :func:`response_bounds` does.
* *The limit is not monotone on the way from rest to the bound.* Damping that rises with the
  rate turns the lightly damped wheel-hop pair from near the imaginary axis (RK4 limit
  ``2.83/|λ|``) towards ``arg λ ≈ 122°``, where the RK4 region is narrowest (``2.62/|λ|``),
  and on to the real axis (``2.785/|λ|``): in the 3 ms case ``h(s)`` is 1.09 ms at rest,
  1.13 ms at the stationary bound and 1.02 ms at ``s ≈ 0.65``. Hence the scan.

What remains is the frozen-coefficient nature of the check (the tangent damping varies within
a period, and a run near the linear limit grows slowly) and the estimates behind the bounds
(crest factor, Gaussian linearisation); :data:`SAFETY_FACTOR` covers it, with the measured
family given there. On the paper's vehicles (``paper_road(speed=20, A0=2e-2, B0=4e-5)``, cut
at the Nyquist frequency ``1/(2 dt)`` for steps above 1 ms; runs of 20 s):

===============  ========  =========  ========  =====================================
vehicle, road    at rest   min h(s)   h_max     RK4 really diverges
===============  ========  =========  ========  =====================================
ICE, to 500 Hz   19.1 ms   2.25 ms    1.80 ms   (dt ≤ 1 ms by Nyquist)
EM, to 500 Hz    22.8 ms   2.78 ms    2.22 ms   (dt ≤ 1 ms by Nyquist)
ICE, to 50 Hz    19.1 ms   4.61 ms    3.69 ms   from 8.9 ms on
EM, to 50 Hz     22.8 ms   5.23 ms    4.19 ms   not up to 6.67 ms (Nyquist of 75 Hz)
===============  ========  =========  ========  =====================================

so the paper's 1 ms is admitted with a margin of 1.8.

A step that leaves fewer than :data:`MIN_SAMPLES_PER_PERIOD` samples per period of the highest
excitation frequency at the internal step ``h = dt/substeps`` gets a warning naming sub-steps
as the fix (the paper's own settings, ``dt = 1 ms`` against a 500 Hz road harmonic, have 2).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import InputError, SimulationError
from ..excitation.harmonic import HarmonicSeries
from ..model.equivalent import EquivalentState, equivalent_state
from ..model.linear import (
    LinearVehicle,
    linear_vehicle,
    operating_tangents,
    state_matrix,
    tangents,
)
from ..model.modal import frequency_response
from ..model.vehicle import Vehicle
from .engine import Case, Solver

__all__ = [
    "CREST_FACTOR",
    "MIN_SAMPLES_PER_PERIOD",
    "PATH_POINTS",
    "SAFETY_FACTOR",
    "PrecheckReport",
    "ResponseBounds",
    "check_static_stability",
    "equivalent_operating_point",
    "equivalent_vehicle",
    "precheck",
    "response_bounds",
    "rk4_max_step",
    "rk4_stability_function",
]

#: Fewest samples per period of the highest excitation frequency at the internal step before
#: the pre-check warns (RK4's phase and amplitude errors grow quickly below it; assumption).
MIN_SAMPLES_PER_PERIOD = 4.0

#: Peak / RMS ratio of the stationary response [-]: the largest of ~10⁴ independent Gaussian
#: samples lies near √(2 ln 10⁴) ≈ 4.3 σ; band-limited records have fewer independent samples
#: (assumption).
CREST_FACTOR = 4.0

#: Points of the scan from rest (0) to the expected bound (1) [-]. The limit ``h(s)`` is
#: smooth in ``s``; 41 points find its minimum to about 0.1 % on the paper's vehicles.
PATH_POINTS = 41

#: Fraction of the scanned RK4 limit ``min_s h(s)`` that the pre-check admits [-]. Basis,
#: measured with :func:`ridetherm.solve.engine.simulate` (runs of 20 s from rest, the largest
#: step that does not diverge found by bisection): 480 near-limit variants of the paper's
#: vehicles (ICE and EM, Demić, Tables 1–2; tyre rate x1 = 2e5, 1e7, 1e8, 5.6e8, 2e9 N/m;
#: quadratic suspension damper × 1, 10, 100; unsprung mass × 0.5, 1, 3; road cut at 500,
#: 166 and 50 Hz) as a chain (193), a half car (149) and a full car (138). The largest stable
#: step was never below 1.007 times the scanned limit; it comes that close where the lightly
#: damped tyre mode at rest governs, whose linear limit is exact. (Two chain variants drifted
#: physically: the body rose by 1 m at the same time at every step, with no numerical cause.)
#: Near the linear limit a run grows slowly, so 20 s can hide a divergence of a longer
#: record, and the family does not cover every road, seed and topology: 0.8 keeps a fifth of
#: the step in reserve (estimate, from that family).
SAFETY_FACTOR = 0.8

# |R| may exceed 1 by round-off on the imaginary axis, where |R(iy)|² = 1 − y⁶/72 + y⁸/576
_TOL = 1e-12
# the RK4 region lies inside |z| < 3 (its widest extent, at arg z ≈ 100°, is ≈ 2.95)
_Z_SCAN = np.linspace(0.0, 3.2, 3201)[1:]
# relative size below which an eigenvalue of K M⁻¹ counts as zero [-]
_ZERO = 1e-9


# --- RK4 --------------------------------------------------------------------------------------


def rk4_stability_function(z: np.ndarray | complex) -> np.ndarray:
    """Amplification factor of classic RK4 on ``y' = λ y``: ``R(z) = Σ_{j=0}^{4} z^j / j!``.

    Parameters
    ----------
    z : complex or ndarray
        ``h λ`` [-].

    Returns
    -------
    ndarray
        ``R(z)`` [-]; RK4 is absolutely stable at ``z`` iff ``|R(z)| ≤ 1``.

    Examples
    --------
    >>> round(float(abs(rk4_stability_function(-2.785293563405282))), 9)
    1.0
    """
    z = np.asarray(z, dtype=complex)
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def _stable(z: np.ndarray) -> np.ndarray:
    # Re z > 0 is a growing mode of the linearisation itself (e.g. a spring that softens below
    # zero at the bound): the step is only to blame if RK4 amplifies faster than the exact
    # flow |e^z|, so the bound is max(1, |e^z|)
    bound = np.maximum(1.0, np.exp(np.minimum(z.real, 700.0)))
    return np.abs(rk4_stability_function(z)) <= bound * (1.0 + _TOL)


def rk4_max_step(eigenvalues: np.ndarray) -> float:
    """Largest step ``h`` [s] for which RK4 is stable for every eigenvalue, on all of ``(0, h]``.

    For each eigenvalue the ray ``z = s λ/|λ|``, ``s > 0``, is scanned for the first point that
    leaves the stability region and the crossing is refined by bisection; the result is the
    smallest ``s/|λ|``. Eigenvalues ``λ = 0`` impose no limit.

    Parameters
    ----------
    eigenvalues : ndarray of complex
        ``λ`` [1/s].

    Returns
    -------
    float
        ``h_max`` [s]; ``inf`` if no eigenvalue limits the step.

    Examples
    --------
    >>> round(rk4_max_step(np.array([-1000.0])), 7)   # real axis: 2.785/|λ|
    0.0027853
    >>> round(rk4_max_step(np.array([1000j])), 7)     # imaginary axis: 2√2/|λ|
    0.0028284
    """
    return float(_max_steps([np.asarray(eigenvalues, dtype=complex).reshape(-1)])[0])


def _max_steps(eigenvalue_sets: Sequence[np.ndarray]) -> np.ndarray:
    """:func:`rk4_max_step` of each set of eigenvalues, all scanned and bisected at once."""
    lam = np.concatenate([np.asarray(e, dtype=complex).reshape(-1) for e in eigenvalue_sets])
    owner = np.repeat(np.arange(len(eigenvalue_sets)), [np.size(e) for e in eigenvalue_sets])
    keep = np.abs(lam) > 0
    lam, owner = lam[keep], owner[keep]
    out = np.full(len(eigenvalue_sets), math.inf)
    if lam.size == 0:
        return out
    # each distinct eigenvalue scanned once: a vehicle of linear laws has the same ones at
    # every point of the pre-check's path, and the scan is elementwise (same numbers)
    lam, back = np.unique(lam, return_inverse=True)
    mag = np.abs(lam)
    u = lam / mag  # unit directions
    bad = ~_stable(np.multiply.outer(u, _Z_SCAN))  # (m, S)
    radius = np.full(lam.size, math.inf)
    rows = np.flatnonzero(bad.any(axis=1))
    if rows.size:  # bisection of each crossing, all directions at once
        i = bad[rows].argmax(axis=1)
        lo = np.where(i > 0, _Z_SCAN[np.maximum(i - 1, 0)], 0.0)
        hi = _Z_SCAN[i]
        d = u[rows]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            ok = _stable(mid * d)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        radius[rows] = lo
    np.minimum.at(out, owner, (radius / mag)[back.reshape(-1)])
    return out


# --- static stability -------------------------------------------------------------------------


def _dof_list(vehicle: Vehicle, mode: np.ndarray) -> str:
    big = np.abs(mode) * np.sqrt(vehicle.inertias)  # share of the mode's kinetic energy
    order = [i for i in np.argsort(-big) if big[i] > 0.05 * big.max()]
    return ", ".join(vehicle.dof_names[i] for i in order)


def _held_nonlinearly(vehicle: Vehicle, elements: np.ndarray) -> int | None:
    """An element among ``elements`` whose spring restores on both sides beyond its zero
    rate at rest (:meth:`~ridetherm.model.laws.SpringLaw.restores_both_sides`: ``k_3 D³``
    with ``k_3 > 0``, say; not a stop, which holds one side only), else None."""
    for e in elements:
        if vehicle.elements[e].spring.restores_both_sides():
            return int(e)
    return None


def check_static_stability(vehicle: Vehicle) -> tuple[str, ...]:
    """Refuse a vehicle whose rest position is not a stable equilibrium.

    From the stiffness at rest ``K = Σ_e k_1,e b_e b_eᵀ`` (tangent spring rates at ``D = 0``)
    and the generalised eigenproblem ``K φ = ω² M φ``:

    * ``ω² < 0`` for some mode: **statically unstable** (a negative spring rate makes ``K``
      indefinite; with ``M > 0`` and damping ``C ≥ 0`` the state matrix then has an eigenvalue
      with a positive real part whatever ``C``, Kelvin–Tait–Chetaev theorem, Merkin 1997).
      The element named is the one that adds the most negative strain energy
      ``k_e (b_e · φ)²`` to the unstable mode — the negative spring that makes ``K``
      indefinite; if no element has a negative rate (only possible by round-off), the one
      most deflected in the mode, ``max |b_e · φ|``.
    * ``ω² = 0`` (to ``1e-9`` of the largest): a mode no spring holds at rest. Refused unless
      an element deflected by it has a spring that restores on both sides from its lowest
      non-zero term on (``k_3 D³`` with ``k_3 > 0``, say, and ``k_1 = k_2 = 0``), in which case
      the mode is held beyond rest and a warning is returned. Without any spring, the mode
      drifts under any net force; a lowest even term (``k_2 D²``) restores on one side only.

    Parameters
    ----------
    vehicle : Vehicle

    Returns
    -------
    tuple of str
        Warnings (a mode held only by a nonlinear spring term), possibly empty.

    Raises
    ------
    InputError
        Statically unstable: ``field`` is ``vehicle.elements.<name>.spring``, the message
        says so and does not advise a smaller step (no step can stabilise it). A mode no
        spring holds: ``field`` is ``vehicle``, the value names its DOFs.

    Examples
    --------
    >>> from ridetherm.model.builders import Part, chain
    >>> v = chain((80.0, 400.0), [Part.of("tyre", (2e5,), (0.0,), "tyre"),
    ...                           Part.of("suspension", (-3e4,), (1e3,), "suspension")])
    >>> try:
    ...     check_static_stability(v)
    ... except InputError as err:
    ...     print(err.field)
    vehicle.elements.suspension.spring
    """
    k0, _ = tangents(vehicle)
    B, M = vehicle.incidence, vehicle.inertias
    K = (B.T * k0) @ B
    w2, modes = scipy.linalg.eigh(K, np.diag(M))
    scale = max(float(np.max(np.abs(w2))), 1e-300)
    if w2[0] < -_ZERO * scale:
        phi = modes[:, 0]
        defl = B @ phi
        energy = k0 * defl**2
        e = int(np.argmin(energy)) if np.any(k0 < 0) else int(np.argmax(np.abs(defl)))
        name = vehicle.element_names[e]
        others = [vehicle.element_names[j] for j in np.flatnonzero((energy < 0) & (k0 < 0))]
        others = [o for o in others if o != name]
        also = f" (with {', '.join(others)})" if others else ""
        tau = 1.0 / math.sqrt(-w2[0])
        raise InputError(
            f"vehicle.elements.{name}.spring",
            f"k_1 = {k0[e]:.4g} N/m",
            "a spring rate at rest that leaves the vehicle statically stable (stiffness "
            "matrix at rest positive definite)",
            f"the vehicle is statically unstable: element '{name}'{also} gives the mode of "
            f"{_dof_list(vehicle, phi)} a negative stiffness, so the vehicle itself diverges "
            f"from rest (undamped, as e^(t/τ) with τ = {tau:.3g} s) whatever the time step; "
            f"make the spring rate of '{name}' positive or hold the mode with stiffer elements",
        )
    warnings: list[str] = []
    for j in np.flatnonzero(np.abs(w2) <= _ZERO * scale):
        phi = modes[:, j]
        defl = np.abs(B @ phi)
        involved = np.flatnonzero(defl > 1e-6 * max(float(defl.max()), 1e-300))
        dofs = _dof_list(vehicle, phi)
        listed = ", ".join(vehicle.element_names[e] for e in involved) or "none"
        holder = _held_nonlinearly(vehicle, involved)
        if holder is None:
            raise InputError(
                "vehicle",
                f"mode of {dofs} held by no spring at rest",
                "every DOF held by elements with a spring rate > 0 at rest (a mode without "
                "stiffness has no equilibrium and drifts)",
                f"give an element connecting {dofs} a spring rate k_1 > 0 (elements deflected "
                f"in the mode: {listed})",
            )
        warnings.append(
            f"the mode of {dofs} has no stiffness at rest: only the nonlinear spring of "
            f"element '{vehicle.element_names[holder]}' holds it (zero natural frequency at "
            "rest; the response bound and step limit rest on its stiffening)"
        )
    return tuple(warnings)


# --- expected response ------------------------------------------------------------------------


@dataclass(frozen=True)
class ResponseBounds:
    """Expected bounds of ``|Ḋ_e|`` and ``|D_e|`` per element (:func:`response_bounds`).

    Attributes
    ----------
    rate : ndarray, shape (n_el,)
        ``crest_factor · rate_rms + rate_transient`` [m/s].
    deflection : ndarray, shape (n_el,)
        ``crest_factor · deflection_rms + deflection_transient + |deflection_static|
        + |deflection_offset|`` [m].
    rate_rms, deflection_rms : ndarray, shape (n_el,)
        Stationary RMS of ``Ḋ_e`` [m/s] and ``D_e`` [m] of the equivalent linear vehicle.
    rate_transient, deflection_transient : ndarray, shape (n_el,)
        Bound of the start transient [m/s], [m] (see :func:`response_bounds`).
    deflection_static : ndarray, shape (n_el,)
        Deflection [m] by the constant (0 Hz) terms of the excitations, if any.
    deflection_offset : ndarray, shape (n_el,)
        Mean deflection [m] by the mean forces of laws that are not odd under the response
        (an asymmetric damper's jacking, a stop, an even spring power):
        :meth:`ridetherm.model.equivalent.EquivalentState.static_offset`.
    equivalent : LinearVehicle
        The equivalent linear vehicle (``k_eq``, ``c_eq`` per element).
    """

    rate: np.ndarray
    deflection: np.ndarray
    rate_rms: np.ndarray
    deflection_rms: np.ndarray
    rate_transient: np.ndarray
    deflection_transient: np.ndarray
    deflection_static: np.ndarray
    deflection_offset: np.ndarray
    equivalent: LinearVehicle


def _input_names(lv: LinearVehicle, case: Case) -> tuple[list[str], list[HarmonicSeries]]:
    v = case.vehicle
    names = [f"road:{v.element_names[e]}" for e in v.road_elements]
    names += [f"force:{n}" for n in lv.force_names]
    return names, [*case.roads, *case.forces]


def _kept(series: HarmonicSeries) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The harmonics that move the vehicle: a constant (f = 0) only shifts the static
    deflection, a zero amplitude does nothing."""
    keep = (series.amplitudes != 0) & (series.frequencies > 0)
    if not keep.any():
        return None
    return series.frequencies[keep], series.amplitudes[keep], series.phases[keep]


def equivalent_operating_point(
    case: Case, rest: LinearVehicle | None = None, *, max_iter: int = 500
) -> EquivalentState:
    """The vehicle of a case statistically linearised under the case's own road and
    powertrain harmonics (:func:`ridetherm.model.equivalent.equivalent_state`, Gaussian),
    with the response statistics and mean forces there.

    Parameters
    ----------
    case : Case
    rest : LinearVehicle, optional
        The vehicle linearised at rest (:func:`ridetherm.model.linear.linear_vehicle`);
        made here if not given.
    max_iter : int
        Iteration limit of the linearisation.

    Raises
    ------
    SimulationError
        The linearisation does not converge.
    """
    v = case.vehicle
    lv = linear_vehicle(v) if rest is None else rest
    road: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    forces: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for target, keys, series in (
        (road, [v.element_names[e] for e in v.road_elements], case.roads),
        (forces, lv.force_names, case.forces),
    ):
        for key, s in zip(keys, series, strict=True):
            kept = _kept(s)
            if kept is not None:
                target[key] = kept
    return equivalent_state(
        lv,
        [el.spring for el in v.elements],
        [el.damper for el in v.elements],
        road,
        forces,
        max_iter=max_iter,
    )


def equivalent_vehicle(
    case: Case, rest: LinearVehicle | None = None, *, max_iter: int = 500
) -> LinearVehicle:
    """The equivalent linear vehicle of :func:`equivalent_operating_point` (same arguments)."""
    return equivalent_operating_point(case, rest, max_iter=max_iter).linear


def _equivalent(lv: LinearVehicle, case: Case) -> EquivalentState:
    try:
        return equivalent_operating_point(case, lv)
    except SimulationError as exc:
        raise InputError(
            "vehicle",
            "no expected response bound",
            "a vehicle whose statistical linearisation converges to finite, non-negative "
            f"element rates under this excitation ({exc})",
            "give the elements some linear damping c_1 > 0 or check the spring coefficients "
            "(without a bound no step can be shown stable)",
        ) from exc


def _phasors(inputs: list[HarmonicSeries], positive: bool) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies [Hz] (> 0, or = 0) and complex amplitudes ``a e^{iφ}`` per input, summed
    over harmonics of one frequency: ``x(t) = Im Σ_f X_f e^{iωt}``."""
    sel = [
        (s.amplitudes != 0) & ((s.frequencies > 0) if positive else (s.frequencies == 0))
        for s in inputs
    ]
    chosen = [s.frequencies[k] for s, k in zip(inputs, sel, strict=True)]
    freqs = np.unique(np.concatenate([*chosen, np.zeros(0)]))
    X = np.zeros((len(inputs), freqs.size), dtype=complex)
    for i, (s, k) in enumerate(zip(inputs, sel, strict=True)):
        idx = np.searchsorted(freqs, s.frequencies[k])
        np.add.at(X[i], idx, s.amplitudes[k] * np.exp(1j * s.phases[k]))
    return freqs, X


def _transient(lv: LinearVehicle, q0: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, ...]:
    """Bounds of ``|Ḋ_e|`` and ``|D_e|`` of the free response from ``(q0, v0)``.

    Modal sum ``Σ_m |b_e φ_m a_m|`` (each mode decays, so the sum of the modal amplitudes
    bounds their superposition at all times); for a nearly defective eigenbasis the energy
    bound ``|b_e · x| ≤ √(2 E_0 b_e X⁻¹ b_eᵀ)`` (``X = M`` for the rate, ``K`` for the
    deflection; energy never grows with ``C ≥ 0``) instead.
    """
    n = lv.masses.size
    B = lv.incidence
    y0 = np.concatenate([q0, v0])
    if not np.any(y0):
        return np.zeros(B.shape[0]), np.zeros(B.shape[0])
    _, V = np.linalg.eig(lv.state_matrix())
    if np.linalg.cond(V) < 1e8:
        a = np.linalg.solve(V, y0)
        return np.sum(np.abs((B @ V[n:]) * a), axis=1), np.sum(np.abs((B @ V[:n]) * a), axis=1)
    K = lv.stiffness_matrix
    E0 = 0.5 * q0 @ K @ q0 + 0.5 * np.sum(lv.masses * v0**2)
    rate = np.sqrt(2.0 * E0 * np.sum(B**2 / lv.masses, axis=1))
    defl = np.sqrt(2.0 * E0 * np.maximum(np.einsum("ei,ij,ej->e", B, np.linalg.pinv(K), B), 0))
    return rate, defl


def response_bounds(case: Case, crest_factor: float = CREST_FACTOR) -> ResponseBounds:
    """Expected bounds of ``|Ḋ_e|`` [m/s] and ``|D_e|`` [m] of every element of a run.

    * **Stationary part.** Each nonlinear element is replaced by the linear one equivalent
      under a Gaussian response (Caughey's statistical linearisation,
      :func:`ridetherm.model.equivalent.equivalent_linear`: ``k_eq = k_1 + 3 k_3 σ_D² + …``,
      ``c_eq = c_1 + 2 c_2 σ_Ḋ √(2/π) + …``), driven by every road contact's own profile
      ``u_e(t)`` (its phases included: the rear wheels of a half or full car see the front
      track delayed by wheelbase/speed) and every powertrain force. Its RMS per element
      ``σ² = Σ_f |Σ_inputs H(f) X(f)|² / 2`` times ``crest_factor``.
    * **Start transient.** The run starts at rest, ``q = q̇ = 0``, while the stationary state
      at ``t = 0`` is ``(q_s(0), q̇_s(0))``: the difference rings in the vehicle's modes. The
      bound of that free response (modal sum of the equivalent linear vehicle, each mode
      decaying) is added. For a stiff tyre on a rough road it dominates the rates: the wheel
      starts at rest above a road that is not at zero.
    * **Constant terms** (0 Hz harmonics) shift the deflection statically; that shift is
      added to the deflection bound.

    An estimate, an upper-ish bound and not a guarantee: no linear model sees jumps or
    sub-harmonics, and the crest factor of a non-Gaussian response can be larger. On the
    paper's ICE vehicle (Demić, Tables 1–2; ``paper_road(speed=20, A0=2e-2, B0=4e-5)``) it
    gives a suspension rate bound of ≈ 5.7 m/s against ≈ 2.7 m/s peak in a simulation.

    Parameters
    ----------
    case : Case
        Vehicle, one road profile per road contact [m], one force per force input [N].
    crest_factor : float
        Peak / RMS of the stationary part [-]. Default :data:`CREST_FACTOR`.

    Returns
    -------
    ResponseBounds

    Raises
    ------
    InputError
        If an element has a negative spring rate at rest (see
        :func:`ridetherm.model.linear.linear_vehicle`), or the statistical linearisation has
        no finite solution (an undamped resonance at an input frequency, a spring that
        softens below zero under the excitation).
    """
    if not (np.isfinite(crest_factor) and crest_factor > 0):
        raise InputError(
            "crest_factor", crest_factor, "a finite number > 0", f"the default is {CREST_FACTOR}"
        )
    v = case.vehicle
    op = _equivalent(linear_vehicle(v), case)
    eq = op.linear
    names, inputs = _input_names(eq, case)
    n_el = len(v.elements)
    defl_out = [f"deflection:{e}" for e in v.element_names]
    outs = defl_out + [f"displacement:{d}" for d in v.dof_names]
    sd, sv = np.zeros(n_el), np.zeros(n_el)
    q0, v0 = np.zeros(len(v.dofs)), np.zeros(len(v.dofs))
    freqs, X = _phasors(inputs, positive=True)
    if freqs.size:
        fr = frequency_response(eq, freqs, names, outs)
        Y = np.einsum("oif,if->of", fr.values, X)  # complex amplitudes, x = Im(Y e^{iωt})
        D, Q = Y[:n_el], Y[n_el:]
        w = 2.0 * np.pi * freqs
        sd = np.sqrt(np.sum(np.abs(D) ** 2, axis=1) / 2.0)
        sv = np.sqrt(np.sum(np.abs(D) ** 2 * w**2, axis=1) / 2.0)
        q0 = np.sum(Q.imag, axis=1)  # stationary state at t = 0
        v0 = np.sum((w * Q).real, axis=1)
    static = np.zeros(n_el)
    f0, X0 = _phasors(inputs, positive=False)
    if f0.size:
        Y0 = np.einsum("oif,if->of", frequency_response(eq, f0, names, outs).values, X0)
        static = Y0[:n_el, 0].imag  # a sin φ at 0 Hz
        q0 = q0 + Y0[n_el:, 0].imag
    tv, td = _transient(eq, q0, v0)
    _, offset = op.static_offset()
    return ResponseBounds(
        rate=crest_factor * sv + tv,
        deflection=crest_factor * sd + td + np.abs(static) + np.abs(offset),
        rate_rms=sv,
        deflection_rms=sd,
        rate_transient=tv,
        deflection_transient=td,
        deflection_static=static,
        deflection_offset=offset,
        equivalent=eq,
    )


# --- the pre-check ----------------------------------------------------------------------------


@dataclass(frozen=True)
class PrecheckReport:
    """Outcome of :func:`precheck`.

    Attributes
    ----------
    eigenvalues_rest : ndarray of complex, shape (2 n_dof,)
        Eigenvalues of the vehicle linearised at rest [1/s].
    eigenvalues_bound : ndarray of complex, shape (2 n_dof,)
        Eigenvalues linearised at the expected bounds [1/s].
    eigenvalues_limit : ndarray of complex, shape (2 n_dof,)
        Eigenvalues at the point of the scan that limits the step [1/s].
    rate_bound, deflection_bound : ndarray, shape (n_el,)
        Expected bounds of ``|Ḋ_e|`` [m/s] and ``|D_e|`` [m] (:func:`response_bounds`).
    h_max_rest, h_max_bound : float
        Largest RK4-stable internal step at rest and at the bound [s].
    h_max_path : float
        Smallest of the RK4-stable steps from rest to the bound [s].
    limit_fraction : float
        Fraction ``s`` of the bound where ``h_max_path`` is reached [-] (0 at rest).
    h_max : float
        ``SAFETY_FACTOR · h_max_path`` [s], the limit the pre-check enforces.
    h : float
        The internal step ``dt/substeps`` [s].
    f_max : float
        Highest excitation frequency, road or powertrain [Hz].
    samples_per_period_output, samples_per_period_internal : float
        ``1/(f_max dt)`` and ``1/(f_max h)`` [-] (``inf`` without excitation).
    warnings : tuple of str
    ok : bool
        ``True`` if the step is within the stability limit (``False`` only with ``unsafe``).
    equivalent : LinearVehicle or None
        The vehicle statistically linearised under the run's own road and powertrain
        (:attr:`ResponseBounds.equivalent`, :func:`equivalent_vehicle` with its defaults):
        the modes at the operating point, without a second linearisation.
    """

    eigenvalues_rest: np.ndarray
    eigenvalues_bound: np.ndarray
    eigenvalues_limit: np.ndarray
    rate_bound: np.ndarray
    deflection_bound: np.ndarray
    h_max_rest: float
    h_max_bound: float
    h_max_path: float
    limit_fraction: float
    h_max: float
    h: float
    f_max: float
    samples_per_period_output: float
    samples_per_period_internal: float
    warnings: tuple[str, ...]
    ok: bool
    equivalent: LinearVehicle | None = None


def _ms(x: float) -> str:
    return f"{x * 1e3:.3g} ms"


def _step_path(
    vehicle: Vehicle, rate: np.ndarray, deflection: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """RK4 limit [s] and eigenvalues at ``s · bound`` for ``s`` on :data:`PATH_POINTS` points."""
    s = np.linspace(0.0, 1.0, PATH_POINTS)[:, None]
    ks, cs = operating_tangents(vehicle, s * np.abs(deflection), s * np.abs(rate))
    for name, arr, unit in (("stiffness", ks, "N/m"), ("damping", cs, "N s/m")):
        if not np.all(np.isfinite(arr)):
            e = int(np.flatnonzero(~np.all(np.isfinite(arr), axis=0))[0])
            raise InputError(
                f"vehicle.elements.{vehicle.element_names[e]}",
                f"tangent {name}",
                f"finite [{unit}] at the expected response bound",
                "the operating point or the coefficients overflow; check them",
            )
    eigs = [np.linalg.eigvals(state_matrix(vehicle, k, c)) for k, c in zip(ks, cs, strict=True)]
    return _max_steps(eigs), eigs


def _highest(case: Case) -> tuple[str, float]:
    f_road = max((r.f_max for r in case.roads), default=0.0)
    f_force = max((f.f_max for f in case.forces), default=0.0)
    return ("road.f_max", f_road) if f_road >= f_force else ("powertrain.f_max", f_force)


def precheck(case: Case, solver: Solver, *, unsafe: bool = False) -> PrecheckReport:
    """Check an RK4 run for static stability, step stability and resolution before it starts.

    See the module text for the method and why it is conservative where it passes.

    Parameters
    ----------
    case : Case
        Vehicle and excitations.
    solver : Solver
        Output step ``dt`` [s] and ``substeps`` (internal step ``h = dt/substeps``).
    unsafe : bool
        Run anyway (``--unsafe``): a step beyond the stability limit gives a warning and
        ``ok = False`` instead of an error. It does not admit a statically unstable vehicle
        (no step makes it stable).

    Returns
    -------
    PrecheckReport

    Raises
    ------
    InputError
        A statically unstable vehicle or a mode no spring holds
        (:func:`check_static_stability`); no finite expected response
        (:func:`response_bounds`); ``field="solver.dt"`` if ``h > h_max`` and not
        ``unsafe``, the message giving the largest safe step and the sub-steps that make the
        run safe.

    Examples
    --------
    >>> from ridetherm.excitation.powertrain import ice_force
    >>> from ridetherm.excitation.road import paper_road
    >>> from ridetherm.model.builders import Part, chain
    >>> paper_ice = chain((80, 1600, 375), [
    ...     Part.of("tyre", (2e5, 1e5, 1e5), (8e3,), "tyre"),
    ...     Part.of("suspension", (3e5, 0.0, 1e5), (7e3, 7e3), "suspension"),
    ...     Part.of("mount", (8e4, 0.0, 8e4), (8e3, 8e3), "mount")])
    >>> case = Case(paper_ice, (paper_road(speed=20.0, A0=2e-2, B0=4e-5),),
    ...             (ice_force(rpm=1500),))
    >>> report = precheck(case, Solver(dt=1e-3))
    >>> report.ok, report.samples_per_period_internal
    (True, 2.0)
    """
    v = case.vehicle
    dt, k, h = solver.dt, solver.substeps, solver.h
    warnings = list(check_static_stability(v))
    bounds = response_bounds(case)
    steps, eigs = _step_path(v, bounds.rate, bounds.deflection)
    i = int(np.argmin(steps))
    h_rest, h_bound, h_path = float(steps[0]), float(steps[-1]), float(steps[i])
    h_max = SAFETY_FACTOR * h_path
    frac = i / (PATH_POINTS - 1)
    if i == 0:
        where = "at rest"
    elif i == PATH_POINTS - 1:
        where = "at the expected response bound"
    else:
        where = f"at {frac:.2g} of the expected response bound"

    ok = h <= h_max
    if not ok:
        safe_k = max(k + 1, math.ceil(dt / h_max))
        while dt / safe_k > h_max:  # round-off of the quotient
            safe_k += 1
        allowed = (
            f"<= {k * h_max:.3g} s with solver.substeps = {k} (internal step dt/substeps "
            f"<= {h_max:.3g} s: {SAFETY_FACTOR:g} × the RK4 stability limit {h_path:.3g} s of "
            f"the vehicle linearised {where}, fastest mode |λ| = "
            f"{np.max(np.abs(eigs[i])):.3g} 1/s; at rest the limit is {h_rest:.3g} s)"
        )
        fix = (
            f"use solver.substeps >= {safe_k} (internal step {_ms(dt / safe_k)}) or "
            f"solver.dt <= {k * h_max:.3g} s, or --unsafe to run anyway"
        )
        if not unsafe:
            raise InputError("solver.dt", dt, allowed, fix)
        warnings.append(
            f"--unsafe: internal step {_ms(h)} exceeds the RK4 stability limit {_ms(h_max)} "
            f"({where}); the run may diverge — use solver.substeps >= {safe_k} to be safe"
        )

    name, f_max = _highest(case)
    spp_out = 1.0 / (f_max * dt) if f_max > 0 else math.inf
    spp_int = 1.0 / (f_max * h) if f_max > 0 else math.inf
    if spp_int < MIN_SAMPLES_PER_PERIOD * (1 - 1e-12):
        need = math.ceil(MIN_SAMPLES_PER_PERIOD * f_max * dt - 1e-9)
        warnings.append(
            f"{name} = {f_max:.4g} Hz has {spp_int:.3g} samples per period at the internal "
            f"step {_ms(h)} (solver.dt = {_ms(dt)}, solver.substeps = {k}); raise "
            f"solver.substeps to >= {need} for at least {MIN_SAMPLES_PER_PERIOD:g} samples "
            f"per period (RK4 loses amplitude and phase at that frequency; the output step "
            f"can stay {_ms(dt)})"
        )
    return PrecheckReport(
        eigenvalues_rest=eigs[0],
        eigenvalues_bound=eigs[-1],
        eigenvalues_limit=eigs[i],
        rate_bound=bounds.rate,
        deflection_bound=bounds.deflection,
        h_max_rest=h_rest,
        h_max_bound=h_bound,
        h_max_path=h_path,
        limit_fraction=frac,
        h_max=h_max,
        h=h,
        f_max=f_max,
        samples_per_period_output=spp_out,
        samples_per_period_internal=spp_int,
        warnings=tuple(warnings),
        ok=ok,
        equivalent=bounds.equivalent,
    )
