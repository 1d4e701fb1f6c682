"""Sums of harmonics, the common form of every excitation (road eq. 6, engine eqs. 4–5).

``x(t) = Σ_k a_k sin(2π f_k t + φ_k)`` and its exact derivative, sampled on a uniform grid.
Evaluating 83 sines at each of 40 001 grid points costs more than the whole ODE, so the sum
is taken in time blocks as one matrix product (angle addition)::

    sin(ω(T_b + τ) + φ) = sin(ωT_b + φ) cos(ωτ) + cos(ωT_b + φ) sin(ωτ)

with a shared basis ``cos(ωτ), sin(ωτ)`` for the ``L`` offsets τ inside a block and per-block
coefficients. The grid time is always ``t_j = t0 + j·h`` (never accumulated), so a long record
has no drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["HarmonicSeries"]

_BLOCK = 256


@dataclass(frozen=True)
class HarmonicSeries:
    """``x(t) = Σ_k amplitudes[k] sin(2π frequencies[k] t + phases[k])``.

    Parameters
    ----------
    frequencies : ndarray, shape (K,)
        [Hz], each ≥ 0.
    amplitudes : ndarray, shape (K,)
        In the unit of the signal ([m] for a road, [N] for a force).
    phases : ndarray, shape (K,)
        [rad].
    """

    frequencies: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray

    def __post_init__(self) -> None:
        arrs = []
        for name in ("frequencies", "amplitudes", "phases"):
            a = np.array(getattr(self, name), dtype=float).reshape(-1)
            if not np.all(np.isfinite(a)):
                k = int(np.flatnonzero(~np.isfinite(a))[0])
                raise InputError(f"{name}[{k}]", float(a[k]), "a finite number")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            arrs.append(a)
        for name, a in (("amplitudes", arrs[1]), ("phases", arrs[2])):
            if len(a) != len(arrs[0]):
                raise InputError(
                    name,
                    f"{len(a)} values",
                    f"one per frequency ({len(arrs[0])} frequencies)",
                )
        if np.any(self.frequencies < 0):
            k = int(np.flatnonzero(self.frequencies < 0)[0])
            raise InputError(f"frequencies[{k}]", float(self.frequencies[k]), ">= 0 Hz")

    @property
    def f_max(self) -> float:
        """Highest frequency with a non-zero amplitude [Hz] (0 if none)."""
        nz = self.amplitudes != 0
        return float(self.frequencies[nz].max()) if nz.any() else 0.0

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Value and time derivative at arbitrary times ``t`` [s] (direct sum; for solvers)."""
        t = np.asarray(t, dtype=float)
        w = 2.0 * np.pi * self.frequencies
        arg = np.multiply.outer(t, w) + self.phases
        return np.sin(arg) @ self.amplitudes, np.cos(arg) @ (self.amplitudes * w)

    def sample(self, t0: float, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Value and derivative at ``t_j = t0 + j h``, ``j = 0 … n-1`` (blocked synthesis).

        Returns
        -------
        x, xdot : ndarray, shape (n,)
        """
        if self.frequencies.size == 0 or not np.any(self.amplitudes):
            return np.zeros(n), np.zeros(n)
        w = 2.0 * np.pi * self.frequencies
        L = min(_BLOCK, n)
        tau = np.arange(L) * h
        c_tau = np.cos(np.multiply.outer(w, tau))  # (K, L)
        s_tau = np.sin(np.multiply.outer(w, tau))
        basis = np.concatenate([c_tau, s_tau], axis=0)  # (2K, L)
        nb = -(-n // L)
        Tb = t0 + np.arange(nb) * (L * h)
        arg = np.multiply.outer(Tb, w) + self.phases  # (nb, K)
        s_b, c_b = np.sin(arg), np.cos(arg)
        a, aw = self.amplitudes, self.amplitudes * w
        # x    = Σ a  [sin(θ_b) cos(ωτ) + cos(θ_b) sin(ωτ)]
        # xdot = Σ aω [cos(θ_b) cos(ωτ) - sin(θ_b) sin(ωτ)]
        coef_x = np.concatenate([s_b * a, c_b * a], axis=1)
        coef_v = np.concatenate([c_b * aw, -s_b * aw], axis=1)
        x = (coef_x @ basis).reshape(-1)[:n]
        v = (coef_v @ basis).reshape(-1)[:n]
        return x, v
