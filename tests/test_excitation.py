"""Excitation synthesis: blocked sums equal direct sums; published laws; ISO variance."""

from __future__ import annotations

import numpy as np
import pytest

from ridetherm.errors import InputError
from ridetherm.excitation import (
    HarmonicSeries,
    em_force,
    ice_force,
    iso8608_psd,
    iso8608_road,
    paper_road,
)


def test_blocked_synthesis_equals_direct_sum():
    road = paper_road(speed=20, A0=2e-2, B0=4e-5, seed=3)
    n, h, t0 = 3001, 5e-4, 1.25
    x, v = road.sample(t0, h, n)
    xd, vd = road(t0 + np.arange(n) * h)
    # Both sums round each argument ω t + φ to one ulp: the bound of their difference is
    # 2 eps Σ |a_k| (ω_k t_max + π) for x, and the same weighted by ω_k for ẋ.
    w = 2 * np.pi * road.frequencies
    arg = w * (t0 + n * h) + np.pi
    eps = np.finfo(float).eps
    np.testing.assert_allclose(x, xd, rtol=0, atol=2 * eps * np.sum(road.amplitudes * arg))
    np.testing.assert_allclose(v, vd, rtol=0, atol=2 * eps * np.sum(road.amplitudes * w * arg))


def test_paper_road_amplitude_law():
    r = paper_road(speed=20, A0=2e-2, B0=4e-5)
    assert r.frequencies[0] == pytest.approx(0.05) and r.frequencies[-1] == pytest.approx(500)
    assert len(r.frequencies) == 83
    np.testing.assert_allclose(r.amplitudes, (2e-2 + 4e-5 * r.frequencies) / 20, rtol=1e-15)
    assert np.all(np.abs(r.phases) <= np.pi)


def test_ice_force_eq4():
    f = ice_force(rpm=1500, reciprocating_mass=1.0, crank_radius=0.0464, rod_ratio=0.3)
    w = 1500 * 2 * np.pi / 60
    t = np.linspace(0, 0.1, 101)
    np.testing.assert_allclose(f(t)[0], 4 * 1.0 * 0.0464 * w**2 * 0.3 * np.cos(2 * w * t),
                               atol=1e-9)  # fmt: skip
    assert f.frequencies[0] == pytest.approx(50.0)
    assert f.amplitudes[0] == pytest.approx(1373.5, rel=1e-3)  # SPEC §3: ≈1.4 kN at 50 Hz


def test_em_force_eq5_and_order_bases():
    w = 1500 * 2 * np.pi / 60
    f = em_force(rpm=1500, power=150e3, k_r=0.1, eps=(0.01, 0.01, 0.01))
    np.testing.assert_allclose(f.frequencies, [25, 50, 75])
    np.testing.assert_allclose(f.amplitudes, 0.1 * 0.01 * 150e3 / w)
    g = em_force(rpm=1500, poles=8, order_basis="electromagnetic")
    np.testing.assert_allclose(g.frequencies, [200, 400, 600])


def test_iso8608_variance_equals_integrated_psd():
    v = 25.0
    road = iso8608_road(road_class="C", speed=v, harmonics=400, f_min=0.5, f_max=40.0, seed=2)
    # integrated PSD over the band the harmonics represent (midpoint edges); for w = 2,
    # G(f) = Gd(n0) n0² v / f², so the integral is Gd(n0) n0² v (1/f_a − 1/f_b)
    f = road.frequencies
    edges = np.concatenate([[f[0]], 0.5 * (f[1:] + f[:-1]), [f[-1]]])
    var_psd = 256e-6 * 0.1**2 * v * (1 / edges[0] - 1 / edges[-1])
    ff = np.geomspace(edges[0], edges[-1], 200_001)
    assert np.trapezoid(iso8608_psd(ff / v, "C") / v, ff) == pytest.approx(var_psd, rel=1e-6)
    var_harm = 0.5 * np.sum(road.amplitudes**2)
    # Σ G(f_k) Δf_k of 400 log-spaced bands against the integral: 6e-5 measured
    assert var_harm == pytest.approx(var_psd, rel=1e-3)
    # and the synthesised profile's variance (long record, random phases average out)
    x, _ = road.sample(0.0, 2e-3, 2_000_000)
    assert np.var(x) == pytest.approx(var_harm, rel=0.05)


@pytest.mark.parametrize(
    "call",
    [
        lambda: paper_road(speed=0.0, A0=1, B0=1),
        lambda: paper_road(speed=20, A0=float("nan"), B0=1),
        lambda: ice_force(rpm=-1),
        lambda: ice_force(rpm=1500, rod_ratio=1.5),
        lambda: em_force(rpm=1500, poles=7),
        lambda: HarmonicSeries([1.0, 2.0], [1.0], [0.0, 0.0]),
        lambda: HarmonicSeries([float("inf")], [1.0], [0.0]),
    ],
)
def test_bad_excitation_parameters_are_refused(call):
    with pytest.raises(InputError):
        call()
