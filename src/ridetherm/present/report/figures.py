"""The figures of a report: those of the saved study, a Monte Carlo study's distributions or a
sweep's lines and maps, rendered once (the command that writes the report saves the same
images as PNG files beside it)."""

from __future__ import annotations

from ...studies.compare import comparison
from ..figures import StudyFigure, render, study_figures
from ..plots.sweep import plot_distribution, plot_sweep
from .load import ReportData

__all__ = ["report_figures"]


def report_figures(data: ReportData, *, dpi: int = 100) -> list[StudyFigure]:
    """The figures of a report: those of the saved study, the Monte Carlo distributions or
    the sweep's lines and maps.

    Parameters
    ----------
    data : ReportData
        What the report shows.
    dpi : int
        Resolution of the PNGs [dots per inch].
    """
    if data.study is not None:
        comp = comparison(data.study) if len(data.study.results) > 1 else None
        return study_figures(
            data.study,
            data.coherence,
            comparison=comp,
            dpi=dpi,
            time_histories=data.histories == "stored",
        )
    figs = []
    if data.montecarlo is not None:
        mc = data.montecarlo
        for q, what in (("rms", "RMS power"),):  # the mean power is in the tables
            cap = (
                f"Distribution of the {what} over the {int(mc.success.sum()):,} successful "
                f"road realisations of {mc.scenario.name} (seed {mc.seed}), one panel per "
                "element kind: an outline histogram of each element on the panel's bins and, "
                "dotted in its colour, the scenario's own road "
                f"(road.seed = {mc.scenario.road.seed}) with its percentile in the legend"
                + (
                    "; dashed, the paper's Table 3 value with its percentile"
                    if q == "rms" and mc.paper_values()
                    else ""
                )
                + ". The 95 % intervals are in the Monte Carlo tables."
            )
            figs.append(
                StudyFigure(
                    f"montecarlo-{q}",
                    f"montecarlo_{q}.png",
                    cap,
                    render(plot_distribution(mc, quantity=q), dpi),
                )
            )
    if data.sweep is not None:
        r = data.sweep
        how = (
            "a line per element of the kind; failed runs are gaps"
            if len(r.fields) == 1
            else "a map of the kind's total (sum over its elements); failed runs are blank"
        )
        cap = (
            f"Mean dissipated power of {r.scenario.name} over {' × '.join(r.fields)}, one "
            f"panel per element kind: {how}. A logarithmic scale where the values span "
            "decades, else linear from zero."
        )
        figs.append(StudyFigure("sweep", "sweep.png", cap, render(plot_sweep(r), dpi)))
    if data.sensitivity is not None:
        from .sensitivity import sensitivity_figures

        figs += sensitivity_figures(data.sensitivity, dpi=dpi)
    return figs
