"""Dissipated power, its statistics and the energy balance (paper §1.5, eq. 9; SPEC §5).

The compiled kernel accumulates these inside the RK4 step; the functions here are the NumPy
definitions the tests compare it with, and the tidy table every command writes.
"""

from __future__ import annotations

import numpy as np

from .chain import damper_force
from .simulate import BatchResult

__all__ = ["SUMMARY_COLUMNS", "dissipated_power", "summary_rows"]

#: Columns of ``summary.csv`` / ``table3.csv`` (stable: other programs read them).
SUMMARY_COLUMNS = ("powertrain", "element", "rms_W", "mean_W", "energy_J")


def dissipated_power(v: np.ndarray, q0_dot: np.ndarray, damper: np.ndarray) -> np.ndarray:
    """``P_i = F_damp,i(Ḋ_i) · Ḋ_i`` [W] (eq. 9), never negative.

    Parameters
    ----------
    v : ndarray, shape (..., T, n)
        Mass velocities [m/s].
    q0_dot : ndarray, shape (..., T)
        Road rate under the tyre [m/s].
    damper : ndarray, shape (..., n, n_damper)
        Damper coefficients (see :class:`ridetherm.chain.PackedChain`).
    """
    lower = np.concatenate([q0_dot[..., None], v[..., :-1]], axis=-1)
    V = v - lower
    return damper_force(V, damper[..., None, :, :]) * V


def summary_rows(result: BatchResult, labels: list[str]) -> list[dict[str, object]]:
    """One row per run and element: ``powertrain, element, rms_W, mean_W, energy_J, status``.

    Failed runs get empty values (never NaN as data) and their message in ``status``.
    """
    rows: list[dict[str, object]] = []
    for b, label in enumerate(labels):
        for i, el in enumerate(result.element_names):
            ok = bool(result.success[b])
            rows.append(
                {
                    "powertrain": label,
                    "element": el,
                    "rms_W": float(result.rms[b, i]) if ok else "",
                    "mean_W": float(result.mean[b, i]) if ok else "",
                    "energy_J": float(result.energy[b, i]) if ok else "",
                    "status": "ok" if ok else result.messages[b],
                }
            )
    return rows
