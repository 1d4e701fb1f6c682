"""Figures of the comfort / road-holding / heat trade-off and of the ISO 2631-1 weightings.

They take data and an optional axis and return the figure; they never show or save.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..analysis.ride import weighting
from ..errors import InputError

__all__ = ["plot_carpet", "plot_pareto", "plot_weighting"]


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6.0, 4.0)) -> tuple[Figure, Axes]:
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig, fig.add_subplot()
    return ax.get_figure(), ax


def plot_weighting(
    names: Sequence[str] = ("k", "d"), f: np.ndarray | None = None, *, ax: Axes | None = None
) -> Figure:
    """Magnitude of the ISO 2631-1:1997 frequency weightings over frequency (log-log).

    Parameters
    ----------
    names : sequence of {"k", "d"}
        Weightings to draw. Default both.
    f : ndarray, optional
        Frequencies [Hz], > 0. Default 0.1-400 Hz (the range of the standard's Table 3).
    ax : matplotlib Axes, optional
        Draw into this axis; default a new figure.

    Returns
    -------
    Figure
    """
    freq = np.logspace(-1, np.log10(400.0), 400) if f is None else np.asarray(f, dtype=float)
    if freq.ndim != 1 or freq.size < 2 or np.any(~np.isfinite(freq)) or np.any(freq <= 0):
        raise InputError("f", f, "at least two finite frequencies > 0 Hz", "")
    fig, ax = _axes(ax)
    for name in names:
        ax.loglog(freq, weighting(name).magnitude(freq), label=f"$W_{name}$")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("weighting factor [-]")
    ax.set_title("ISO 2631-1 frequency weightings", fontsize="medium")
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    return fig


def plot_pareto(
    objectives: np.ndarray,
    front: np.ndarray,
    labels: tuple[str, str],
    *,
    feasible: np.ndarray | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Designs in two objectives with their non-dominated set drawn as a line.

    Parameters
    ----------
    objectives : ndarray, shape (N, 2)
        Two metrics per design (e.g. damper heat [W] and a_w [m/s²]).
    front : ndarray of int
        Indices of the non-dominated designs
        (:func:`ridetherm.studies.tradeoff.non_dominated`).
    labels : (str, str)
        Axis labels with units, e.g. ``("damper heat [W]", "a_w [m/s²]")``.
    feasible : ndarray of bool, shape (N,), optional
        Infeasible designs are drawn as faint crosses. Default all feasible.
    ax : matplotlib Axes, optional
        Draw into this axis; default a new figure.

    Returns
    -------
    Figure
    """
    y = np.asarray(objectives, dtype=float)
    if y.ndim != 2 or y.shape[1] != 2:
        raise InputError("objectives.shape", y.shape, "(N, 2)", "plot two objectives at a time")
    idx = np.asarray(front, dtype=int)
    ok = np.ones(y.shape[0], dtype=bool) if feasible is None else np.asarray(feasible, bool)
    fig, ax = _axes(ax)
    ax.scatter(y[ok, 0], y[ok, 1], s=6, color="0.6", label="designs", zorder=1)
    if np.any(~ok):
        ax.scatter(y[~ok, 0], y[~ok, 1], s=6, marker="x", color="0.85", label="infeasible")
    order = idx[np.argsort(y[idx, 0], kind="stable")]
    ax.plot(
        y[order, 0], y[order, 1], "o-", ms=3.5, lw=1.2, color="C3", label="non-dominated", zorder=2
    )
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(True, lw=0.3)
    ax.legend()
    return fig


def _spread(n: int, most: int) -> np.ndarray:
    """At most ``most`` of the indices ``0 … n − 1``, evenly spread, first and last kept."""
    return np.unique(np.linspace(0, n - 1, min(n, max(2, most))).round().astype(int))


def plot_carpet(
    x: np.ndarray,
    y: np.ndarray,
    p1: np.ndarray,
    p2: np.ndarray,
    names: tuple[str, str],
    labels: tuple[str, str],
    *,
    max_lines: int = 11,
    ax: Axes | None = None,
) -> Figure:
    """Carpet plot: two metrics over a two-parameter grid, lines of constant parameter.

    The classic picture of the ride trade-off (e.g. a_w against DLC over a grid of damper
    coefficient and spring stiffness): one line per level of each parameter, labelled at
    its end — of at most ``max_lines`` levels of each, evenly spread from the first to the
    last (a carpet of a hundred lines a parameter is a grey area, and its labels overlap).

    Parameters
    ----------
    x, y : ndarray, shape (n1, n2)
        The two metrics at each grid point (``x[i, j]`` at ``p1[i]``, ``p2[j]``); a
        :func:`ridetherm.studies.tradeoff.grid` result reshaped to ``(n1, n2)``.
    p1, p2 : ndarray, shapes (n1,), (n2,)
        Parameter levels (for the line labels).
    names : (str, str)
        Parameter names with units, e.g. ``("c_s [N s/m]", "k_s [N/m]")``.
    labels : (str, str)
        Axis labels of ``x`` and ``y`` with units.
    max_lines : int
        Lines drawn of each parameter at most (default 11: a line every tenth of the range);
        the legend says when levels are left out.
    ax : matplotlib Axes, optional
        Draw into this axis; default a new figure.

    Returns
    -------
    Figure
    """
    X, Y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    a, b = np.asarray(p1, dtype=float).reshape(-1), np.asarray(p2, dtype=float).reshape(-1)
    if X.shape != Y.shape or X.shape != (a.size, b.size):
        raise InputError(
            "x, y shapes", (X.shape, Y.shape), f"both ({a.size}, {b.size}) = (len p1, len p2)", ""
        )
    fig, ax = _axes(ax)
    shown = [_spread(a.size, max_lines), _spread(b.size, max_lines)]
    for i in shown[0]:
        ax.plot(X[i], Y[i], "-", color="C0", lw=1.0)
        ax.annotate(f"{a[i]:.3g}", (X[i, -1], Y[i, -1]), fontsize="x-small", color="C0")
    for j in shown[1]:
        ax.plot(X[:, j], Y[:, j], "--", color="C1", lw=1.0)
        ax.annotate(f"{b[j]:.3g}", (X[-1, j], Y[-1, j]), fontsize="x-small", color="C1")
    for k, (style, color) in enumerate((("-", "C0"), ("--", "C1"))):
        n = (a, b)[k].size
        some = f" ({len(shown[k])} of {n} levels)" if len(shown[k]) < n else ""
        ax.plot([], [], style, color=color, label=f"constant {names[k]}{some}")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(True, lw=0.3)
    ax.legend(fontsize="small")
    return fig
