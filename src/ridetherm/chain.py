"""Lumped-mass chain: element laws, masses, forces and the equations of motion (SPEC §2).

The vehicle is a vertical chain ``road → element 0 → mass 0 → element 1 → mass 1 → …``.
Element ``i`` joins mass ``i-1`` (the road for ``i = 0``) to mass ``i``; its deformation and
deformation rate are (paper eq. 1)::

    D_i = q_i - q_{i-1}        Ḋ_i = q̇_i - q̇_{i-1}        (q_{-1} = q0, the road)

Its force is a spring polynomial plus a damper law (paper eq. 2, corrected, SPEC §2)::

    F_i = Σ_p k_{i,p} D_i^p  +  Σ_p c_{i,p} Ḋ_i |Ḋ_i|^(p-1)        p = 1, 2, …

so ``c_{i,1}`` is a linear damper [N s/m] and ``c_{i,2}`` the quadratic-sign damper
``c Ḋ² sgn(Ḋ)`` [N s²/m²]. Newton's law for mass ``j`` (paper eq. 3)::

    m_j q̈_j = F_{j+1} - F_j  (+ F_in on the forced mass),    F_N = 0 above the top mass.

A 2-mass quarter car and the paper's 3-mass model are the same code. The functions here are
the NumPy definition of the physics; the compiled kernel in :mod:`ridetherm.integrate` is
tested equal to them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = [
    "Chain",
    "DamperLaw",
    "Element",
    "PackedChain",
    "SpringLaw",
    "damper_force",
    "element_energy",
    "spring_force",
]


def _check_finite(name: str, values: tuple[float, ...]) -> None:
    for k, v in enumerate(values):
        if not np.isfinite(v):
            raise InputError(f"{name}[{k}]", v, "a finite number", "replace NaN/inf by a value")


@dataclass(frozen=True)
class SpringLaw:
    """Polynomial spring ``F = Σ_p k_p D^p`` for ``p = 1 … len(coefficients)``.

    Parameters
    ----------
    coefficients : tuple of float
        ``k_1`` [N/m], ``k_2`` [N/m²], ``k_3`` [N/m³], … Any may be zero.
    """

    coefficients: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "coefficients", tuple(float(c) for c in self.coefficients))
        _check_finite("spring", self.coefficients)


@dataclass(frozen=True)
class DamperLaw:
    """Damper ``F = Σ_p c_p Ḋ |Ḋ|^(p-1)`` for ``p = 1 … len(coefficients)``.

    Parameters
    ----------
    coefficients : tuple of float
        ``c_1`` [N s/m] (linear), ``c_2`` [N s²/m²] (quadratic with sign, ``c Ḋ² sgn Ḋ``), …
        All must be ≥ 0 so that the dissipated power ``F_damp Ḋ`` is never negative.
    """

    coefficients: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "coefficients", tuple(float(c) for c in self.coefficients))
        _check_finite("damper", self.coefficients)
        for k, c in enumerate(self.coefficients):
            if c < 0:
                raise InputError(
                    f"damper[{k}]", c, ">= 0", "a negative damper would generate energy"
                )


@dataclass(frozen=True)
class Element:
    """One elastic–damping element of the chain.

    Parameters
    ----------
    name : str
        Label used in tables, e.g. ``"tyre"``.
    spring : SpringLaw
    damper : DamperLaw
    """

    name: str
    spring: SpringLaw
    damper: DamperLaw


@dataclass(frozen=True)
class PackedChain:
    """The chain as flat arrays for the integrator (built once, before the loop).

    Attributes
    ----------
    masses : ndarray, shape (n,)
        [kg]
    spring : ndarray, shape (n, n_spring)
        ``spring[i, p-1] = k_{i,p}``, zero-padded.
    damper : ndarray, shape (n, n_damper)
        ``damper[i, p-1] = c_{i,p}``, zero-padded.
    forced : int
        Index of the mass the powertrain force ``F_in`` acts on.
    """

    masses: np.ndarray
    spring: np.ndarray
    damper: np.ndarray
    forced: int


@dataclass(frozen=True)
class Chain:
    """A vertical chain of masses joined by elements, driven by the road at its base.

    Parameters
    ----------
    masses : tuple of float
        ``m_0 … m_{n-1}`` [kg], from the road upwards; all > 0.
    elements : tuple of Element
        ``n`` elements; element ``i`` sits below mass ``i``.
    mass_names : tuple of str
        Labels of the masses.
    forced : int, optional
        Index of the mass that carries the powertrain force ``F_in``. Default: the top mass
        (the powertrain in the paper's model, eq. 3).
    """

    masses: tuple[float, ...]
    elements: tuple[Element, ...]
    mass_names: tuple[str, ...] = ()
    forced: int = -1
    _packed: PackedChain = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        masses = tuple(float(m) for m in self.masses)
        object.__setattr__(self, "masses", masses)
        object.__setattr__(self, "elements", tuple(self.elements))
        n = len(masses)
        if n == 0:
            raise InputError("vehicle.masses", masses, "at least one mass", "add a mass")
        for j, m in enumerate(masses):
            if not (np.isfinite(m) and m > 0):
                raise InputError(f"vehicle.masses[{j}]", m, "a finite mass > 0 kg")
        if len(self.elements) != n:
            raise InputError("vehicle.elements", len(self.elements), f"exactly {n} (one per mass)")
        names = tuple(self.mass_names) or tuple(f"m{j + 1}" for j in range(n))
        if len(names) != n:
            raise InputError("vehicle.mass_names", list(names), f"{n} names (one per mass) or none")
        element_names = [e.name for e in self.elements]
        for what, labels in (
            ("vehicle.mass_names", names),
            ("vehicle.elements.name", element_names),
        ):
            dup = sorted({x for x in labels if list(labels).count(x) > 1})
            if dup:
                raise InputError(what, dup[0], "unique names", "give every one its own name")
        object.__setattr__(self, "mass_names", names)
        forced = self.forced if self.forced >= 0 else n + self.forced
        if not 0 <= forced < n:
            raise InputError("vehicle.forced", self.forced, f"a mass index in [0, {n - 1}]")
        object.__setattr__(self, "forced", forced)
        ns = max(len(e.spring.coefficients) for e in self.elements) or 1
        nd = max(len(e.damper.coefficients) for e in self.elements) or 1
        spring = np.zeros((n, ns))
        damper = np.zeros((n, nd))
        for i, e in enumerate(self.elements):
            spring[i, : len(e.spring.coefficients)] = e.spring.coefficients
            damper[i, : len(e.damper.coefficients)] = e.damper.coefficients
        packed = PackedChain(np.array(masses), spring, damper, forced)
        for a in (packed.masses, packed.spring, packed.damper):
            a.setflags(write=False)
        object.__setattr__(self, "_packed", packed)

    @property
    def n(self) -> int:
        """Number of masses (= number of elements)."""
        return len(self.masses)

    @property
    def element_names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.elements)

    def pack(self) -> PackedChain:
        """Parameters as flat arrays for the integrators."""
        return self._packed


# --- the physics, once, in NumPy --------------------------------------------------------------


def spring_force(D: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Spring part of eq. 2: ``Σ_p k[..., p-1] D^p`` (Horner), broadcasting over leading axes.

    Parameters
    ----------
    D : ndarray
        Deformation [m], shape (..., n).
    k : ndarray
        Coefficients, shape (..., n, n_spring).
    """
    out = np.zeros(np.broadcast_shapes(D.shape, k.shape[:-1]))
    for p in range(k.shape[-1] - 1, -1, -1):
        out = (out + k[..., p]) * D
    return out


def damper_force(V: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Damping part of eq. 2: ``Σ_p c[..., p-1] V |V|^(p-1)``.

    Parameters
    ----------
    V : ndarray
        Deformation rate Ḋ [m/s], shape (..., n).
    c : ndarray
        Coefficients, shape (..., n, n_damper).
    """
    a = np.abs(V)
    out = np.zeros(np.broadcast_shapes(V.shape, c.shape[:-1]))
    for p in range(c.shape[-1] - 1, -1, -1):
        out = out * a + c[..., p]
    return out * V


def element_energy(D: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Potential energy of the spring, ``V(D) = Σ_p k_p D^(p+1)/(p+1)`` [J] (SPEC §5)."""
    out = np.zeros(np.broadcast_shapes(D.shape, k.shape[:-1]))
    for p in range(k.shape[-1] - 1, -1, -1):
        out = (out + k[..., p] / (p + 2)) * D
    return out * D
