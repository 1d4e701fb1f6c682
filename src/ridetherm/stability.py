"""Stability pre-check of the fixed-step RK4 run (SPEC §4, issue 6 item 2).

Before a run, the chain (paper eqs. 1–3) is linearised about two operating points and the
eigenvalues ``λ`` of its state matrix are compared with the absolute-stability region of
classic RK4::

    R(z) = 1 + z + z²/2 + z³/6 + z⁴/24,        stable  ⇔  |R(hλ)| ≤ 1

(real-axis limit ``z ≈ −2.785``, imaginary-axis limit ``|z| = 2√2``). The two points are

* **at rest** (``D = 0``, ``Ḋ = 0``): tangent stiffness ``k_1``, tangent damping ``c_1``;
* **at the expected bound**: tangent stiffness ``k'(D) = Σ_p p k_p D^(p-1)`` at the expected
  deflection bound and tangent damping ``c'(Ḋ) = Σ_p p c_p |Ḋ|^(p-1)`` (the derivative of
  the damper law, ``c_1 + 2 c_2 |Ḋ|`` for the paper's quadratic dampers) at the expected
  rate bound.

The expected bounds come from :func:`response_bounds`: statistical linearisation of the chain
(Gaussian-equivalent ``k_eq``, ``c_eq``), its RMS response to every harmonic of road and
powertrain, times a crest factor of 4. It is an *estimate*, an upper-ish bound and not a
guarantee.

Decision, from the numbers (paper vehicles, Table 1–2, ``paper_road(speed=20, A0=2e-2,
B0=4e-5)``; for steps above 1 ms the road is cut at the Nyquist frequency ``1/(2 dt)``):

===============  =============  =============  ===========================
vehicle, road    h_max at rest  h_max at bound  RK4 really diverges
===============  =============  =============  ===========================
ICE, to 500 Hz   19.1 ms        3.19 ms         (dt ≤ 1 ms by Nyquist)
EM, to 500 Hz    22.8 ms        3.95 ms         (dt ≤ 1 ms by Nyquist)
ICE, to 50 Hz    19.1 ms        5.98 ms         at dt = 10 ms, not at 7 ms
EM, to 50/33 Hz  22.8 ms        6.99/7.94 ms    at dt = 15 ms, not at 10 ms
===============  =============  =============  ===========================

The at-rest limit is *not* conservative — the quadratic dampers stiffen the chain with the
rate, and runs diverge at about half the at-rest limit — while the bound-based limit lies
below the real one by a factor 1.3–2 and still admits the paper's 1 ms with a margin of 3.
The pre-check therefore enforces ``h_max = min(h_max_rest, h_max_bound)`` (in practice the
bound); ``unsafe=True`` (``--unsafe``) runs a refused step anyway, with a warning.

A step that leaves fewer than 4 samples per period of the highest excitation frequency at
the *internal* step ``h = dt/substeps`` gets a warning naming sub-steps as the fix (the paper's
own settings have 2 samples per period at 500 Hz: accepted, with that warning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .chain import Chain, PackedChain
from .errors import InputError
from .excitation.harmonic import HarmonicSeries
from .simulate import Case, Solver

__all__ = [
    "CREST_FACTOR",
    "MIN_SAMPLES_PER_PERIOD",
    "PrecheckReport",
    "linearise",
    "precheck",
    "response_bounds",
    "rk4_max_step",
    "rk4_stability_function",
]

#: Fewest samples per period of the highest excitation frequency at the internal step before
#: the pre-check warns (RK4's phase and amplitude errors grow quickly below it).
MIN_SAMPLES_PER_PERIOD = 4.0

#: Peak / RMS ratio taken for the expected response bound [-]: the largest of ~10⁴
#: independent Gaussian samples lies near √(2 ln 10⁴) ≈ 4.3 σ; band-limited records have
#: fewer independent samples. Assumption.
CREST_FACTOR = 4.0

_MAX_ITER = 200

# |R| may exceed 1 by round-off on the imaginary axis, where |R(iy)|² = 1 − y⁶/72 + y⁸/576.
_TOL = 1e-12
# the RK4 region lies inside |z| < 3 (its widest extent, near the imaginary axis, is ≈ 2.83)
_Z_SCAN = np.linspace(0.0, 3.2, 3201)[1:]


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
    # Re z > 0 is a growing mode of the linearisation itself: the step is only to blame if
    # RK4 amplifies faster than the exact flow |e^z|, so the bound is max(1, |e^z|).
    bound = np.maximum(1.0, np.exp(np.minimum(z.real, 700.0)))
    return np.abs(rk4_stability_function(z)) <= bound * (1.0 + _TOL)


def rk4_max_step(eigenvalues: np.ndarray) -> float:
    """Largest step ``h`` [s] for which RK4 is stable for every eigenvalue, on all of ``(0, h]``.

    For each eigenvalue the ray ``z = s λ/|λ|``, ``s > 0`` is scanned for the first point
    that leaves the stability region and the crossing is refined by bisection; the result is
    the smallest ``s/|λ|``. Eigenvalues ``λ = 0`` impose no limit.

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
    """
    lam = np.asarray(eigenvalues, dtype=complex).reshape(-1)
    mag = np.abs(lam)
    lam, mag = lam[mag > 0], mag[mag > 0]
    if lam.size == 0:
        return math.inf
    u = lam / mag  # unit directions
    ok = _stable(np.multiply.outer(u, _Z_SCAN))  # (m, S)
    bad = ~ok
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), -1)
    radius = np.full(lam.size, math.inf)
    for j in np.flatnonzero(first >= 0):
        i = first[j]
        lo = _Z_SCAN[i - 1] if i > 0 else 0.0
        hi = _Z_SCAN[i]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if _stable(np.asarray(mid * u[j])):
                lo = mid
            else:
                hi = mid
        radius[j] = lo
    return float(np.min(radius / mag))


def _packed(chain: Chain | PackedChain) -> PackedChain:
    return chain.pack() if isinstance(chain, Chain) else chain


def _tangent(
    p: PackedChain, velocity_scale: np.ndarray | None, deflection_scale: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    n = p.masses.size
    V = np.zeros(n) if velocity_scale is None else np.abs(np.asarray(velocity_scale, float))
    D = np.zeros(n) if deflection_scale is None else np.abs(np.asarray(deflection_scale, float))
    if V.shape != (n,) or D.shape != (n,):
        raise InputError("scales", (V.shape, D.shape), f"shape ({n},), one value per element")
    powers = np.arange(1, p.spring.shape[1] + 1)
    # k'(±D) = Σ p k_p (±D)^(p-1); the stiffer side is the conservative one for the step
    k_plus = (powers * p.spring * D[:, None] ** (powers - 1)).sum(axis=1)
    k_minus = (powers * p.spring * (-D[:, None]) ** (powers - 1)).sum(axis=1)
    k_t = np.maximum(k_plus, k_minus)
    powers = np.arange(1, p.damper.shape[1] + 1)
    # d/dV [c_p V |V|^(p-1)] = p c_p |V|^(p-1)
    c_t = (powers * p.damper * V[:, None] ** (powers - 1)).sum(axis=1)
    return k_t, c_t


def _assemble(e: np.ndarray) -> np.ndarray:
    """Tridiagonal chain matrix of element coefficients ``e_i`` (element i below mass i)."""
    n = e.size
    K = np.diag(e.astype(float))
    K[:-1, :-1] += np.diag(e[1:])
    idx = np.arange(1, n)
    K[idx, idx - 1] = -e[1:]
    K[idx - 1, idx] = -e[1:]
    return K


def linearise(
    chain: Chain | PackedChain,
    velocity_scale: np.ndarray | None = None,
    deflection_scale: np.ndarray | None = None,
) -> np.ndarray:
    """State matrix of the chain linearised about ``|Ḋ_i| = V_i``, ``|D_i| = D_i`` (eqs. 1–3).

    With the state ``y = (q, q̇)`` and the excitations held fixed::

        A = [[0, I], [−M⁻¹K, −M⁻¹C]]

    ``K`` and ``C`` are the tridiagonal chain matrices of the tangent stiffness
    ``k_i' = Σ_p p k_{i,p} D_i^(p-1)`` (at ``+D_i`` or ``−D_i``, whichever is stiffer) and of
    the tangent damping ``c_i' = Σ_p p c_{i,p} |Ḋ_i|^(p-1)``.

    Parameters
    ----------
    chain : Chain or PackedChain
    velocity_scale : ndarray, shape (n,), optional
        ``|Ḋ_i|`` [m/s] per element. Default zeros (at rest).
    deflection_scale : ndarray, shape (n,), optional
        ``|D_i|`` [m] per element. Default zeros (at rest).

    Returns
    -------
    ndarray, shape (2n, 2n)
        ``A`` [1/s², 1/s in its blocks].

    Examples
    --------
    >>> from ridetherm import Chain, DamperLaw, Element, SpringLaw
    >>> c = Chain((1.0,), (Element("e", SpringLaw((4.0,)), DamperLaw((0.0,))),))
    >>> np.sort(np.linalg.eigvals(linearise(c)).imag)   # ±i ω_n, ω_n = √(k/m) = 2 rad/s
    array([-2.,  2.])
    """
    p = _packed(chain)
    k_t, c_t = _tangent(p, velocity_scale, deflection_scale)
    n = p.masses.size
    minv = 1.0 / p.masses[:, None]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -minv * _assemble(k_t)
    A[n:, n:] = -minv * _assemble(c_t)
    return A


def _gauss_abs_moment(sigma: np.ndarray, m: int) -> np.ndarray:
    """``E|X|^m`` of a zero-mean Gaussian ``X`` of standard deviation ``sigma``."""
    return sigma**m * 2.0 ** (m / 2) * math.gamma((m + 1) / 2) / math.sqrt(math.pi)


def _equivalent(coef: np.ndarray, sigma: np.ndarray, spring: bool) -> np.ndarray:
    # E[dF/dx] for F = Σ_p coef_p x|x|^(p-1) (damper) or Σ_p coef_p x^p (spring), x Gaussian;
    # for the spring, E[x^(p-1)] vanishes when p-1 is odd
    out = np.zeros(coef.shape[0])
    for j in range(coef.shape[1]):
        p = j + 1
        if spring and (p - 1) % 2:
            continue
        out += p * coef[:, j] * _gauss_abs_moment(sigma, p - 1)
    return out


def _harmonic_rms(
    p: PackedChain, k_eq: np.ndarray, c_eq: np.ndarray, road: HarmonicSeries, force: HarmonicSeries
) -> tuple[np.ndarray, np.ndarray]:
    """RMS of ``Ḋ_i`` [m/s] and ``D_i`` [m] of the linear chain ``k_eq``, ``c_eq``."""
    n = p.masses.size
    M, K, C = np.diag(p.masses), _assemble(k_eq), _assemble(c_eq)
    T = np.eye(n) - np.eye(n, k=-1)  # D = T q − e_0 q0
    var_v, var_d = np.zeros(n), np.zeros(n)
    for series, is_road in ((road, True), (force, False)):
        keep = series.amplitudes != 0
        if not keep.any():
            continue
        w = 2.0 * np.pi * series.frequencies[keep]
        a = series.amplitudes[keep]
        Z = -(w**2)[:, None, None] * M + 1j * w[:, None, None] * C + K  # (F, n, n)
        rhs = np.zeros((w.size, n, 1), dtype=complex)
        if is_road:  # the road acts through element 0: (k_0 + iω c_0) q0 on mass 0
            rhs[:, 0, 0] = k_eq[0] + 1j * w * c_eq[0]
        else:
            rhs[:, p.forced, 0] = 1.0
        D = T @ np.linalg.solve(Z, rhs)[..., 0].T  # (n, F) per unit amplitude
        if is_road:
            D[0] -= 1.0
        var_d += np.sum(np.abs(D) ** 2 * a**2 / 2, axis=1)
        var_v += np.sum(np.abs(D) ** 2 * (w * a) ** 2 / 2, axis=1)
    return np.sqrt(var_v), np.sqrt(var_d)


def response_bounds(
    chain: Chain | PackedChain,
    road: HarmonicSeries,
    force: HarmonicSeries,
    *,
    crest_factor: float = CREST_FACTOR,
) -> tuple[np.ndarray, np.ndarray]:
    """Expected bounds of ``|Ḋ_i|`` [m/s] and ``|D_i|`` [m]: statistical linearisation.

    The nonlinear elements are replaced by the linear ones that are equivalent for a
    Gaussian response of standard deviation ``σ`` (Caughey's statistical linearisation,
    ``k_eq = E[dF_spring/dD]``, ``c_eq = E[dF_damp/dḊ]``; for the quadratic damper
    ``c_eq = c_1 + 2 c_2 E|Ḋ| = c_1 + 2 c_2 σ √(2/π)``). The RMS of ``D_i`` and ``Ḋ_i`` of that
    linear chain follows from its frequency response to every harmonic of the road (through
    element 0) and of the powertrain force (on the forced mass),
    ``σ² = Σ_k |H(ω_k)|² a_k²/2``; ``σ`` and ``k_eq, c_eq`` are iterated to a fixed point,
    starting from the chain at rest. The bound is ``crest_factor · σ``.

    An estimate, an upper-ish bound and not a guarantee: no linear model sees jumps or
    sub-harmonics, and the crest factor of a non-Gaussian response can be larger. On the
    paper's vehicles (road to 500 Hz) it gives a suspension rate bound of ≈ 3.8 m/s (ICE)
    against ≈ 2.7 m/s peak in a simulation (RMS ≈ 0.96 m/s).

    Parameters
    ----------
    chain : Chain or PackedChain
    road : HarmonicSeries
        Road profile ``q0(t)`` [m].
    force : HarmonicSeries
        Powertrain force ``F_in(t)`` [N] on ``chain.forced``.
    crest_factor : float
        Peak / RMS [-]. Default :data:`CREST_FACTOR`.

    Returns
    -------
    velocity_scale, deflection_scale : ndarray, shape (n,)
        [m/s], [m] per element (``inf`` if the linearisation resonates undamped).
    """
    p = _packed(chain)
    n = p.masses.size
    sig_v, sig_d = np.zeros(n), np.zeros(n)
    for _ in range(_MAX_ITER):
        k_eq = _equivalent(p.spring, sig_d, spring=True)
        c_eq = _equivalent(p.damper, sig_v, spring=False)
        try:
            g_v, g_d = _harmonic_rms(p, k_eq, c_eq, road, force)
        except np.linalg.LinAlgError:
            g_v, g_d = np.full(n, np.inf), np.full(n, np.inf)
        if not (np.all(np.isfinite(g_v)) and np.all(np.isfinite(g_d))):
            if np.any(p.damper[:, 1:] > 0) and not np.any(sig_v):
                # undamped at rest but with rate-dependent damping: restart from a large rate
                sig_v, sig_d = np.full(n, 1e3), np.zeros(n)
                continue
            return np.full(n, np.inf), np.full(n, np.inf)
        # the response falls as the equivalent damping rises: the geometric mean of old and
        # new damps the oscillation of the plain fixed-point iteration
        new_v = np.sqrt(sig_v * g_v) if np.any(sig_v) else g_v
        new_d = np.sqrt(sig_d * g_d) if np.any(sig_d) else g_d
        done = np.allclose(new_v, sig_v, rtol=1e-4, atol=0) and np.allclose(
            new_d, sig_d, rtol=1e-4, atol=0
        )
        sig_v, sig_d = new_v, new_d
        if done:
            break
    return crest_factor * sig_v, crest_factor * sig_d


@dataclass(frozen=True)
class PrecheckReport:
    """Outcome of :func:`precheck`.

    Attributes
    ----------
    eigenvalues_rest : ndarray of complex, shape (2n,)
        Eigenvalues of the chain linearised at rest [1/s].
    eigenvalues_bound : ndarray of complex, shape (2n,)
        Eigenvalues linearised at the expected bounds ``velocity_scale``,
        ``deflection_scale`` [1/s].
    velocity_scale, deflection_scale : ndarray, shape (n,)
        Expected bounds of ``|Ḋ_i|`` [m/s] and ``|D_i|`` [m] (:func:`response_bounds`).
    h_max_rest, h_max_bound : float
        Largest RK4-stable internal step at rest and at the bound [s].
    h_max : float
        ``min(h_max_rest, h_max_bound)`` [s], the limit the pre-check enforces.
    h : float
        The internal step ``dt/substeps`` [s].
    f_max : float
        Highest excitation frequency, road or powertrain [Hz].
    samples_per_period_output, samples_per_period_internal : float
        ``1/(f_max dt)`` and ``1/(f_max h)`` [-] (``inf`` without excitation).
    warnings : list of str
    ok : bool
        ``True`` if the step is within the stability limit (``False`` only with ``unsafe``).
    """

    eigenvalues_rest: np.ndarray
    eigenvalues_bound: np.ndarray
    velocity_scale: np.ndarray
    deflection_scale: np.ndarray
    h_max_rest: float
    h_max_bound: float
    h_max: float
    h: float
    f_max: float
    samples_per_period_output: float
    samples_per_period_internal: float
    warnings: list[str]
    ok: bool


def _ms(x: float) -> str:
    return f"{x * 1e3:.3g} ms"


def precheck(case: Case, solver: Solver, *, unsafe: bool = False) -> PrecheckReport:
    """Check an RK4 run for stability and resolution before it starts (SPEC §4).

    Parameters
    ----------
    case : Case
        Chain and excitations.
    solver : Solver
        Output step ``dt`` [s] and ``substeps`` (internal step ``h = dt/substeps``).
    unsafe : bool
        Run anyway (``--unsafe``): a step beyond the stability limit gives a warning and
        ``ok = False`` instead of an error.

    Returns
    -------
    PrecheckReport

    Raises
    ------
    InputError
        ``field="solver.dt"`` if ``h > h_max`` and not ``unsafe``; the message gives the
        largest safe step and the number of sub-steps that makes the run safe.

    Examples
    --------
    >>> from ridetherm import Case, Solver, ice_force, paper_chain, paper_road
    >>> from ridetherm.presets import MASSES
    >>> case = Case(paper_chain(MASSES["ice"]), paper_road(speed=20, A0=2e-2, B0=4e-5),
    ...             ice_force(rpm=1500))
    >>> report = precheck(case, Solver(dt=1e-3))
    >>> report.ok, report.samples_per_period_internal
    (True, 2.0)
    """
    p = case.chain.pack()
    n = p.masses.size
    dt, k, h = solver.dt, solver.substeps, solver.h
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is an infinite bound
        vel, dfl = response_bounds(p, case.road, case.force)
    lam_rest = np.linalg.eigvals(linearise(p))
    finite = bool(np.all(np.isfinite(vel)) and np.all(np.isfinite(dfl)))
    if finite:
        lam_bound = np.linalg.eigvals(linearise(p, vel, dfl))
        h_bound = rk4_max_step(lam_bound)
    else:
        lam_bound = np.full(2 * n, np.nan + 0j)
        h_bound = 0.0
    h_rest = rk4_max_step(lam_rest)
    h_max = min(h_rest, h_bound)
    warnings: list[str] = []
    if not finite:
        warnings.append(
            "the chain linearised at rest resonates undamped at an excitation frequency, so "
            "the expected response bound is infinite; the stability check uses the at-rest "
            "limit only"
        )
        h_max = h_rest

    ok = h <= h_max
    if not ok:
        where = "at rest" if h_max == h_rest else "at the expected response bound"
        fastest = lam_rest if h_max == h_rest else lam_bound
        safe_k = max(k + 1, math.ceil(dt / h_max))
        allowed = (
            f"<= {k * h_max:.3g} s with solver.substeps = {k} (internal step dt/substeps "
            f"<= {h_max:.3g} s for RK4 stability of the chain linearised {where}, fastest "
            f"mode |λ| = {np.max(np.abs(fastest)):.3g} 1/s"
        )
        if where != "at rest":
            allowed += f"; the at-rest limit is {h_rest:.3g} s"
        allowed += ")"
        fix = (
            f"use solver.substeps >= {safe_k} (internal step {_ms(dt / safe_k)}) or "
            f"solver.dt <= {k * h_max:.3g} s, or --unsafe to run anyway"
        )
        if not unsafe:
            raise InputError("solver.dt", dt, allowed, fix)
        warnings.append(
            f"--unsafe: internal step {_ms(h)} exceeds the RK4 stability limit {_ms(h_max)} "
            f"({where}); the run may diverge — {fix.split(', or')[0]} to be safe"
        )

    name, f_max = max(
        (("road.f_max", case.road.f_max), ("powertrain.f_max", case.force.f_max)),
        key=lambda x: x[1],
    )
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
        eigenvalues_rest=lam_rest,
        eigenvalues_bound=lam_bound,
        velocity_scale=vel,
        deflection_scale=dfl,
        h_max_rest=h_rest,
        h_max_bound=h_bound,
        h_max=h_max,
        h=h,
        f_max=f_max,
        samples_per_period_output=spp_out,
        samples_per_period_internal=spp_int,
        warnings=warnings,
        ok=ok,
    )
