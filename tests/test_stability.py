"""RK4 stability pre-check: linearisation, stability region, refusal, the paper's settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ridetherm import (
    Case,
    Chain,
    DamperLaw,
    Element,
    HarmonicSeries,
    InputError,
    Solver,
    em_force,
    ice_force,
    paper_chain,
    paper_road,
    simulate,
)
from ridetherm.chain import SpringLaw
from ridetherm.presets import MASSES
from ridetherm.stability import (
    linearise,
    precheck,
    response_bounds,
    rk4_max_step,
    rk4_stability_function,
)

PAPER_ROAD = paper_road(speed=20, A0=2e-2, B0=4e-5)
FORCES = {"ice": ice_force(rpm=1500), "em": em_force(rpm=1500)}


def oscillator(m: float, spring: tuple[float, ...], damper: tuple[float, ...]) -> Chain:
    return Chain((m,), (Element("e", SpringLaw(spring), DamperLaw(damper)),))


def paper_case(kind: str, road: HarmonicSeries = PAPER_ROAD) -> Case:
    return Case(paper_chain(MASSES[kind]), road, FORCES[kind])


# --- linearisation ----------------------------------------------------------------------------


def test_undamped_oscillator_eigenvalues_are_plus_minus_i_omega_n():
    lam = np.linalg.eigvals(linearise(oscillator(2.0, (800.0,), (0.0,))))
    np.testing.assert_allclose(np.sort_complex(lam), [-20j, 20j], atol=1e-12)


def test_damped_oscillator_eigenvalues_are_minus_zeta_omega_n_plus_minus_i_omega_d():
    m, k, c = 2.0, 800.0, 8.0
    wn = math.sqrt(k / m)
    zeta = c / (2 * m * wn)
    wd = wn * math.sqrt(1 - zeta**2)
    lam = np.linalg.eigvals(linearise(oscillator(m, (k,), (c,))))
    np.testing.assert_allclose(
        np.sort_complex(lam), [-zeta * wn - 1j * wd, -zeta * wn + 1j * wd], rtol=1e-12
    )


def test_tangent_damping_is_derivative_of_damper_law():
    # no spring: eigenvalues 0 and −c'(V)/m with c'(V) = c1 + 2 c2 |V|
    m, c1, c2, V = 4.0, 10.0, 3.0, 2.5
    lam = np.linalg.eigvals(linearise(oscillator(m, (0.0,), (c1, c2)), np.array([-V])))
    np.testing.assert_allclose(np.sort(lam.real), [-(c1 + 2 * c2 * V) / m, 0.0], atol=1e-12)


def test_tangent_stiffness_is_derivative_of_spring_law_on_stiffer_side():
    m, k1, k2, k3, D = 1.0, 100.0, 40.0, 30.0, 0.5
    lam = np.linalg.eigvals(linearise(oscillator(m, (k1, k2, k3), (0.0,)), None, np.array([D])))
    k_t = k1 + 2 * k2 * D + 3 * k3 * D**2  # +D is the stiffer side for k2 > 0
    np.testing.assert_allclose(np.abs(lam.imag), math.sqrt(k_t / m), rtol=1e-12)


def test_linearise_three_mass_chain_rest_matches_finite_difference_of_forces():
    from ridetherm.chain import damper_force, spring_force

    p = paper_chain(MASSES["ice"]).pack()
    n = 3

    def rhs(y):
        q, v = y[:n], y[n:]
        D, V = np.diff(np.r_[0.0, q]), np.diff(np.r_[0.0, v])
        F = spring_force(D, p.spring) + damper_force(V, p.damper)
        acc = (np.r_[F[1:], 0.0] - F) / p.masses
        return np.r_[v, acc]

    eps = 1e-9
    J = np.column_stack([(rhs(eps * e) - rhs(-eps * e)) / (2 * eps) for e in np.eye(2 * n)])
    np.testing.assert_allclose(linearise(p), J, rtol=1e-6, atol=1e-6)


# --- RK4 stability region ---------------------------------------------------------------------


def test_rk4_real_axis_limit():
    assert rk4_max_step(np.array([-1.0])) == pytest.approx(2.785293563405, rel=1e-9)
    assert abs(rk4_stability_function(-2.785293563405)) == pytest.approx(1.0, abs=1e-9)


def test_rk4_imaginary_axis_limit_is_2_sqrt_2():
    assert rk4_max_step(np.array([1j, -1j])) == pytest.approx(2 * math.sqrt(2), rel=1e-9)


def test_rk4_max_step_scales_with_inverse_eigenvalue_and_ignores_zero():
    lam = np.array([0.0, -1000.0, -10 + 50j])
    assert rk4_max_step(lam) == pytest.approx(2.785293563405 / 1000, rel=1e-9)
    assert rk4_max_step(np.array([0.0])) == math.inf


# --- the pre-check on the paper's vehicles ----------------------------------------------------


@pytest.mark.parametrize("kind", ["ice", "em"])
def test_paper_settings_accepted_with_resolution_warning(kind):
    report = precheck(paper_case(kind), Solver(dt=1e-3, substeps=1))
    assert report.ok
    assert report.h == 1e-3
    assert report.h_max_bound > 2e-3  # margin, not a borderline pass
    assert report.h_max_rest > report.h_max_bound
    assert report.samples_per_period_output == pytest.approx(2.0)
    assert report.samples_per_period_internal == pytest.approx(2.0)
    (msg,) = report.warnings
    assert "road.f_max = 500 Hz has 2 samples per period" in msg
    assert "solver.substeps to >= 2" in msg


def test_resolution_warning_is_on_internal_step_and_goes_with_substeps():
    report = precheck(paper_case("ice"), Solver(dt=1e-3, substeps=2))
    assert report.ok and report.warnings == []
    assert report.samples_per_period_output == pytest.approx(2.0)
    assert report.samples_per_period_internal == pytest.approx(4.0)


def test_bound_linearisation_stiffer_than_rest():
    # the quadratic dampers raise the fastest decay rate with the expected rate bound
    r = precheck(paper_case("ice"), Solver(dt=1e-3))
    assert np.max(np.abs(r.eigenvalues_bound)) > 3 * np.max(np.abs(r.eigenvalues_rest))
    vel, _ = response_bounds(paper_chain(MASSES["ice"]), PAPER_ROAD, FORCES["ice"])
    np.testing.assert_array_equal(vel, r.velocity_scale)
    assert 2.7 < vel[1] < 10.0  # simulated peak suspension rate ≈ 2.7 m/s


# --- refusal ----------------------------------------------------------------------------------

# the paper's ICE vehicle at dt = 10 ms: the road is cut at the Nyquist frequency 50 Hz
COARSE = Solver(dt=1e-2, steps=2000)
COARSE_CASE = paper_case("ice", paper_road(speed=20, A0=2e-2, B0=4e-5, f_max=50.0))


def test_coarse_step_refused_with_safe_step_and_substeps():
    h_max = precheck(COARSE_CASE, COARSE, unsafe=True).h_max
    k = math.ceil(COARSE.dt / h_max)
    with pytest.raises(InputError) as err:
        precheck(COARSE_CASE, COARSE)
    assert err.value.field == "solver.dt"
    assert err.value.value == COARSE.dt
    assert f"<= {h_max:.3g} s" in err.value.allowed
    assert f"solver.substeps >= {k}" in err.value.fix
    assert "--unsafe" in err.value.fix


def test_unsafe_returns_report_with_warning():
    report = precheck(COARSE_CASE, COARSE, unsafe=True)
    assert not report.ok
    assert report.h > report.h_max
    assert any("--unsafe" in w for w in report.warnings)


def test_refused_step_really_diverges_and_suggested_substeps_run():
    result = simulate(COARSE_CASE, COARSE, store=False)
    assert not result.success[0]
    assert "diverged" in result.messages[0]
    k = math.ceil(COARSE.dt / precheck(COARSE_CASE, COARSE, unsafe=True).h_max)
    safe = Solver(dt=COARSE.dt, steps=COARSE.steps, substeps=k)
    assert precheck(COARSE_CASE, safe).ok
    assert simulate(COARSE_CASE, safe, store=False).success[0]
