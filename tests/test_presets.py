"""Presets against the paper's tables, and its conceptual-design relations (paper §1.3, §2)."""

import numpy as np
import pytest

from ridetherm.errors import InputError
from ridetherm.excitation import em_force
from ridetherm.presets import (
    MASSES,
    TABLE2,
    estimate_em_peak_radial_force,
    estimate_ev_sprung_mass,
    estimate_powertrain_mass,
    estimate_total_mass,
    paper_chain,
)


def test_paper_chain_carries_tables_1_and_2():
    p = paper_chain(MASSES["em"]).pack()
    assert tuple(p.masses) == (90.0, 2150.0, 75.0)  # Table 1, EM
    x = {k: v.value for k, v in TABLE2.items()}
    assert tuple(p.spring[0]) == (x["x1"], x["x2"], x["x3"])
    assert tuple(p.spring[1]) == (x["x4"], 0.0, x["x5"])
    assert tuple(p.spring[2]) == (x["x6"], 0.0, x["x7"])
    assert tuple(p.damper[:, 0]) == (x["x8"], x["x9"], x["x11"])
    assert tuple(p.damper[1:, 1]) == (x["x10"], x["x12"])
    assert p.forced == 2


def test_paper_masses_fit_the_papers_own_estimators():
    """Table 1 against §2's relations, for the 150 kW powertrains of §2."""
    lo, hi = estimate_powertrain_mass(150.0, "ice")
    assert (lo, hi) == pytest.approx((250.0, 500.0)) and lo <= MASSES["ice"][2] <= hi
    lo, hi = estimate_powertrain_mass(150.0, "em")
    assert (lo, hi) == pytest.approx((50.0, 100.0)) and lo <= MASSES["em"][2] <= hi
    lo, hi = estimate_ev_sprung_mass(MASSES["ice"][1])
    assert (lo, hi) == pytest.approx((2080.0, 2240.0)) and lo <= MASSES["em"][1] <= hi
    lo, hi = estimate_total_mass(MASSES["ice"][2], "ice")
    assert (lo, hi) == pytest.approx((1500.0, 375 / 0.18))
    assert lo <= sum(MASSES["ice"]) <= hi  # ≈2 t, "a vehicle of approximately 2 t" (§1)


def test_em_force_of_the_paper_is_below_its_own_empirical_range():
    """§1.3: peak radial force 0.5–2 % of the motor's weight; the §2 set gives less."""
    f = em_force(rpm=1500.0)
    t = np.linspace(0.0, 0.04, 4001)  # one shaft revolution
    peak = np.abs(f(t)[0]).max()
    lo, _ = estimate_em_peak_radial_force(MASSES["em"][2])
    assert peak < lo  # ≈2.9 N against 3.7–14.7 N: recorded, not hidden


@pytest.mark.parametrize(
    "call",
    [
        lambda: estimate_powertrain_mass(0.0, "ice"),
        lambda: estimate_powertrain_mass(100.0, "diesel"),
        lambda: estimate_total_mass(-1.0, "em"),
        lambda: estimate_ev_sprung_mass(0.0),
        lambda: estimate_em_peak_radial_force(0.0),
    ],
)
def test_estimators_refuse_bad_input(call):
    with pytest.raises(InputError):
        call()
