"""Trade-off and weighting figures: they draw the data they are given."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ridetherm.analysis.ride import weighting
from ridetherm.present.plots_ride import plot_carpet, plot_pareto, plot_weighting
from ridetherm.studies.tradeoff import non_dominated


def test_weighting_figure_draws_the_weighting_magnitudes():
    f = np.logspace(-1, 2, 50)
    fig = plot_weighting(("k", "d"), f)
    assert isinstance(fig, Figure)
    lines = fig.axes[0].get_lines()
    np.testing.assert_allclose(lines[0].get_ydata(), weighting("k").magnitude(f))
    np.testing.assert_allclose(lines[1].get_ydata(), weighting("d").magnitude(f))


def test_pareto_figure_draws_the_front_in_order_of_the_first_objective():
    rng = np.random.default_rng(0)
    y = rng.uniform(0, 1, (200, 2))
    front = non_dominated(y)
    fig = plot_pareto(y, front, ("heat [W]", "a_w [m/s²]"))
    line = fig.axes[0].get_lines()[0]
    order = front[np.argsort(y[front, 0])]
    np.testing.assert_array_equal(line.get_xdata(), y[order, 0])
    np.testing.assert_array_equal(line.get_ydata(), y[order, 1])
    assert np.all(np.diff(line.get_ydata()) < 0)  # a front of two minimised objectives falls


def test_carpet_figure_has_one_line_per_parameter_level():
    p1, p2 = np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0])
    x = p1[:, None] + 0.1 * p2[None, :]
    y = p1[:, None] * p2[None, :]
    fig = plot_carpet(x, y, p1, p2, ("c [N s/m]", "k [N/m]"), ("a_w [m/s²]", "DLC [-]"))
    drawn = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata())]
    assert len(drawn) == p1.size + p2.size
    np.testing.assert_array_equal(drawn[0].get_ydata(), y[0])
    np.testing.assert_array_equal(drawn[p1.size].get_ydata(), y[:, 0])


def test_a_carpet_of_a_fine_grid_draws_eleven_lines_a_parameter_and_says_so():
    p1, p2 = np.linspace(1.0, 4.0, 30), np.linspace(10.0, 20.0, 25)
    x = p1[:, None] + 0.1 * p2[None, :]
    y = p1[:, None] * p2[None, :]
    fig = plot_carpet(x, y, p1, p2, ("c [N s/m]", "k [N/m]"), ("a_w [m/s²]", "DLC [-]"))
    drawn = [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata())]
    assert len(drawn) == 11 + 11
    # the first and the last level of each parameter are among them
    np.testing.assert_array_equal(drawn[0].get_ydata(), y[0])
    np.testing.assert_array_equal(drawn[10].get_ydata(), y[-1])
    np.testing.assert_array_equal(drawn[11].get_ydata(), y[:, 0])
    np.testing.assert_array_equal(drawn[21].get_ydata(), y[:, -1])
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["constant c [N s/m] (11 of 30 levels)", "constant k [N/m] (11 of 25 levels)"]
