"""The drive unit's torque about its output-shaft axis [N m]: the reaction of its output torque
(road load, torque steps) and the pulsations of its engine or motor orders.

A turning drive unit (:class:`ridetherm.model.builders.DriveUnit`) has a second force input,
``torque``, the moment it reacts about its output shaft. Its parts:

* **Road load.** At a steady speed ``v`` the wheels deliver
  ``T_wheels = r_w (c_rr m g cos α + ½ ρ C_d A v² + m g sin α + m a)``; the unit reacts its
  output torque ``T_wheels / i_out`` (``i_out`` the ratio from its output shaft to the wheels:
  1 for a transverse unit with its final drive inside, the final drive's for a longitudinal
  unit driving a propeller shaft).
* **Torque steps** (tip-in, tip-out, a gear change's torque interruption): the output torque
  moves by ``ΔT`` along a half-cosine ramp of length ``rise`` starting at ``at``
  (:class:`TorqueSteps`). A step excites the unit's rocking on its mounts; a linear mount
  system dissipates ``ΔT² / (2 k_θ)`` of it once it has settled (``k_θ`` the rotational
  stiffness the torque sees), whatever its damping: the check of :mod:`tests`.
* **Engine orders.** A four-stroke engine of ``z`` cylinders fires ``z/2`` times a
  revolution; its block reacts the gas torque's harmonic at that order, taken as
  ``g · T_e`` with ``T_e = T_wheels v / (r_w ω η)`` the mean engine torque by the power
  balance, less the torque of the reciprocating masses at the same order,
  ``z m r² ω² c_k`` (``c_1 = λ/4``, ``c_2 = 1/2``, ``c_3 = 3λ/4``, ``c_4 = λ²/4``: the classic
  series of a slider-crank's inertia torque; 0 at half orders), which grows with speed and
  runs against the gas torque at the firing order of an inline four — so the pulsation falls
  with speed and may pass through zero (the antiphase is the usual simplification; the phase
  of the gas torque's harmonic depends on the combustion). ``g`` is an input
  (:data:`GAS_TORQUE_RATIO`).
* **Motor orders.** A permanent-magnet machine with ``p`` pole pairs has torque ripple at the
  mechanical orders ``6k·p`` and cogging at ``LCM(slots, 2p)``, amplitudes as fractions of the
  load torque (:data:`RIPPLE`, :data:`COGGING`).

The paper's vehicles keep their powertrain as a mass that only heaves (Demić eqs. 4–5 act on it
vertically); none of this applies to them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .harmonic import HarmonicSeries
from .profile import OnBase

__all__ = [
    "COGGING",
    "GAS_TORQUE_RATIO",
    "RIPPLE",
    "TorqueSteps",
    "engine_order_torque",
    "inertia_torque_coefficient",
    "motor_order_torque",
    "road_load_torque",
    "steady_torque",
    "torque_lines",
]

STANDARD_GRAVITY = 9.80665

#: Firing-order gas-torque harmonic of a four-stroke engine as a multiple of its mean torque
#: [-]. Assumption: 2.5, the order of magnitude of the firing-order harmonic of four-stroke
#: petrol fours near full load, whose instantaneous torque swings well below zero between
#: firings; the harmonic coefficients by engine type and mean pressure are tabulated by
#: F. P. Porter, "Harmonic coefficients of engine torque curves", J. Appl. Mech. 10 (1943)
#: A33–A48 — calibrate from them or from an indicator diagram for a given engine.
GAS_TORQUE_RATIO = 2.5

#: Torque ripple of a permanent-magnet traction motor at its 6p mechanical order, a fraction of
#: the load torque [-]. Estimate: 0.03, within the 1–5 % of sinusoidally fed PM machines
#: reviewed by T. M. Jahns and W. L. Soong, "Pulsating torque minimization techniques for
#: permanent magnet AC motor drives — a review", IEEE Trans. Ind. Electron. 43 (1996) 321–330.
RIPPLE = (0.03,)

#: Cogging torque at the order LCM(slots, poles), a fraction of the load torque [-]. Estimate:
#: 0.01, a skewed or slot-pole-optimised design (Jahns & Soong 1996); an unskewed design may
#: reach several per cent.
COGGING = 0.01


def _finite(name: str, value: float, lo: float, hi: float, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InputError(name, value, f"a number from {lo:g} to {hi:g} {unit}".rstrip())
    return v


def road_load_torque(
    speed: float | np.ndarray,
    *,
    mass: float,
    wheel_radius: float,
    c_rr: float = 0.010,
    drag_area: float = 0.65,
    air_density: float = 1.2,
    grade: float = 0.0,
    acceleration: float | np.ndarray = 0.0,
) -> float | np.ndarray:
    """Torque the driven wheels deliver [N m] at ``speed`` [m/s] (a number or an array):
    ``r_w (c_rr m g cos α + ½ ρ C_d A v² + m g sin α + m a)``, ``α = atan(grade)``.

    Parameters
    ----------
    mass : float
        Vehicle mass [kg].
    wheel_radius : float
        Rolling radius [m].
    c_rr, drag_area, air_density : float
        Rolling-resistance coefficient [-], ``C_d A`` [m²], air density [kg/m³].
    grade : float
        Road grade [-] (rise over run).
    acceleration : float or ndarray
        [m/s²].

    >>> round(road_load_torque(20.0, mass=1500.0, wheel_radius=0.3), 1)
    90.9
    """
    a = math.atan(grade)
    g = STANDARD_GRAVITY
    drag = 0.5 * air_density * drag_area * np.square(speed)
    force = c_rr * mass * g * math.cos(a) + drag + mass * g * math.sin(a) + mass * acceleration
    return float(wheel_radius * force) if np.ndim(force) == 0 else wheel_radius * force


def inertia_torque_coefficient(order: float, rod_ratio: float) -> float:
    """``c_k`` of the reciprocating-inertia torque of one cylinder,
    ``T = m r² ω² (c_1 sin θ − c_2 sin 2θ − c_3 sin 3θ − c_4 sin 4θ)``, to second order in
    ``λ = r/l``: ``λ/4, 1/2, 3λ/4, λ²/4`` (0 for other orders)."""
    lam = rod_ratio
    return {1.0: lam / 4, 2.0: 0.5, 3.0: 0.75 * lam, 4.0: lam * lam / 4}.get(float(order), 0.0)


def engine_order_torque(
    *,
    rpm: float,
    mean_torque: float,
    cylinders: int = 4,
    gas_torque_ratio: float = GAS_TORQUE_RATIO,
    reciprocating_mass: float = 0.0,
    crank_radius: float = 0.0464,
    rod_ratio: float = 0.30,
) -> HarmonicSeries:
    """The engine's firing-order torque on its block [N m]: ``cylinders/2`` per revolution
    (four-stroke), amplitude ``|g T_e − z m r² ω² c_k|``.

    >>> s = engine_order_torque(rpm=3000.0, mean_torque=100.0)
    >>> float(s.frequencies[0]), float(s.amplitudes[0])
    (100.0, 250.0)
    """
    if not (isinstance(cylinders, int | np.integer) and 1 <= cylinders <= 16):
        raise InputError("powertrain.cylinders", cylinders, "a whole number from 1 to 16")
    order = cylinders / 2
    w = float(rpm) * 2 * math.pi / 60
    inertia = cylinders * reciprocating_mass * crank_radius**2 * w * w
    amp = abs(
        gas_torque_ratio * abs(mean_torque) - inertia * inertia_torque_coefficient(order, rod_ratio)
    )
    return HarmonicSeries(np.array([order * w / (2 * math.pi)]), np.array([amp]), np.array([0.0]))


def motor_order_torque(
    *,
    rpm: float,
    load_torque: float,
    poles: int = 8,
    slots: int = 48,
    ripple: tuple[float, ...] = RIPPLE,
    cogging: float = COGGING,
) -> HarmonicSeries:
    """A PM motor's torque ripple at the mechanical orders ``6k·p`` (``k = 1 … len(ripple)``)
    and its cogging at ``LCM(slots, poles)`` [N m], fractions of ``|load_torque|``.

    >>> s = motor_order_torque(rpm=6000.0, load_torque=100.0)
    >>> s.frequencies.tolist(), s.amplitudes.tolist()
    ([2400.0, 4800.0], [3.0, 1.0])
    """
    if not (isinstance(poles, int | np.integer) and poles >= 2 and poles % 2 == 0):
        raise InputError("powertrain.poles", poles, "an even whole number >= 2")
    if not (isinstance(slots, int | np.integer) and 1 <= slots <= 1000):
        raise InputError("powertrain.slots", slots, "a whole number from 1 to 1000")
    f_shaft = float(rpm) / 60
    p = poles // 2
    orders = [6 * (k + 1) * p for k in range(len(ripple))] + [math.lcm(slots, poles)]
    amps = [r * abs(load_torque) for r in ripple] + [cogging * abs(load_torque)]
    return HarmonicSeries(
        np.array(orders, dtype=float) * f_shaft, np.array(amps), np.zeros(len(orders))
    )


def steady_torque(torque: float) -> HarmonicSeries:
    """A constant torque [N m] as a line at 0 Hz (``T sin(π/2)``)."""
    return HarmonicSeries(np.array([0.0]), np.array([float(torque)]), np.array([math.pi / 2]))


def torque_lines(*parts: HarmonicSeries) -> HarmonicSeries:
    """The sum of torque parts as one series of lines."""
    lines = [s for s in parts if s.frequencies.size]
    empty = np.zeros(0)
    return HarmonicSeries(
        np.concatenate([empty, *(s.frequencies for s in lines)]),
        np.concatenate([empty, *(s.amplitudes for s in lines)]),
        np.concatenate([empty, *(s.phases for s in lines)]),
    )


@dataclass(frozen=True, eq=False)
class TorqueSteps(OnBase):
    """A torque of lines (``base``) plus steps ``ΔT_i`` ramped as half cosines over ``rise_i``
    from ``at_i`` [s]: ``T(t) = base(t) + Σ ΔT_i s((t − at_i)/rise_i)``,
    ``s(u) = (1 − cos π u)/2`` on ``[0, 1]`` (0 before, 1 after).

    As a :class:`HarmonicSeries` it is its base's lines (:class:`OnBase`).
    """

    base: HarmonicSeries = field(default_factory=lambda: torque_lines())
    at: tuple[float, ...] = ()
    rise: tuple[float, ...] = ()
    delta: tuple[float, ...] = ()

    @classmethod
    def on(cls, base: HarmonicSeries, steps: list[tuple[float, float, float]]) -> HarmonicSeries:
        """``base`` with ``steps`` of ``(at [s], rise [s], ΔT [N m])``; ``base`` itself if
        there are none."""
        if not steps:
            return base
        for i, (at, rise, _) in enumerate(steps):
            _finite(f"powertrain.torque_steps[{i}].at", at, 0.0, 1e7, "s")
            _finite(f"powertrain.torque_steps[{i}].rise", rise, 1e-4, 1e3, "s")
        return cls(
            base.frequencies,
            base.amplitudes,
            base.phases,
            base=base,
            at=tuple(float(s[0]) for s in steps),
            rise=tuple(float(s[1]) for s in steps),
            delta=tuple(float(s[2]) for s in steps),
        )

    def same_as(self, other: object) -> bool:
        """The same torque (steps and lines alike): a batch samples it once for all its runs
        (a study's designs that leave the torque alone share it)."""
        if other is self:
            return True
        if not isinstance(other, TorqueSteps):
            return False
        a, b = self.base, other.base
        return (self.at, self.rise, self.delta) == (other.at, other.rise, other.delta) and all(
            np.array_equal(getattr(a, k), getattr(b, k))
            for k in ("frequencies", "amplitudes", "phases")
        )

    def transient(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The steps' torque [N m] and its rate [N m/s] at times ``t``."""
        T = np.zeros_like(t)
        dT = np.zeros_like(t)
        for at, rise, d in zip(self.at, self.rise, self.delta, strict=True):
            u = np.clip((t - at) / rise, 0.0, 1.0)
            T += d * 0.5 * (1.0 - np.cos(np.pi * u))
            inside = (t > at) & (t < at + rise)
            dT += np.where(inside, d * 0.5 * np.pi / rise * np.sin(np.pi * u), 0.0)
        return T, dT
