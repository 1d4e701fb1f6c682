"""The figures of a study, rendered once: saved as PNG files by the CLI, embedded by the report.

Which figures a study has, their file names and captions (with the paper's figure numbers when
the study is the paper's ICE + EM pair) live here; how each is drawn lives in
:mod:`ridetherm.present.plots`. Each figure has one caption, which says what is drawn, how the
masked coherence bins are shown and which frequency band the axis covers; the figures carry
no title of their own.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from ..analysis.spectral import CoherenceResult
from ..solve.engine import Case
from ..studies.run import Study
from .plots import (
    plot_comparison,
    plot_multiple_coherence,
    plot_ordinary_coherence,
    plot_partial_coherence,
    plot_partial_coherence_group,
    plot_power_overview,
)
from .plots.sweep import kind_groups
from .plots.time import LONG_RECORD, windows

__all__ = [
    "PAPER_FIGS",
    "StudyFigure",
    "coherence_band",
    "excited_band",
    "is_paper_study",
    "render",
    "study_figures",
]

#: Paper figure numbers of the partial-coherence plots, by (element, powertrain).
PAPER_FIGS = {
    ("tyre", "ice"): 6,
    ("tyre", "em"): 7,
    ("suspension", "ice"): 8,
    ("suspension", "em"): 9,
    ("mount", "ice"): 10,
    ("mount", "em"): 11,
}

#: Margin around the excited band on the coherence figures' frequency axis [-] (assumption: a
#: quarter on each side shows the band's edges without empty decades).
BAND_MARGIN = 1.25


@dataclass(frozen=True)
class StudyFigure:
    """One rendered figure.

    Attributes
    ----------
    id : str
        Anchor in the report, e.g. ``"fig3"``.
    filename : str
        PNG file name in the output folder.
    caption : str
        The figure's one caption (shown under it in the report).
    png : bytes
        The rendered image.
    """

    id: str
    filename: str
    caption: str
    png: bytes


def is_paper_study(study: Study) -> bool:
    """Both of the paper's vehicles present: figures carry the paper's numbers.

    Parameters
    ----------
    study : Study
    """
    from ..io.scenario import is_paper

    return {s.powertrain.kind for s in study.scenarios if is_paper(s)} >= {"ice", "em"}


def render(fig: Figure, dpi: int = 100) -> bytes:
    """A figure as PNG bytes.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    dpi : int
        Resolution [dots per inch]; 100 makes a 9-inch figure 900 pixels wide.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def excited_band(case: Case) -> tuple[float, float] | None:
    """Lowest and highest frequency [Hz] at which road or powertrain put power into a run:
    the harmonics with a non-zero amplitude (None without any).

    Parameters
    ----------
    case : Case
        The run's vehicle and excitations.
    """
    f = [
        s.frequencies[(s.amplitudes != 0) & (s.frequencies > 0)]
        for s in (*case.roads, *case.forces)
    ]
    f = np.concatenate(f) if f else np.zeros(0)
    return (float(f.min()), float(f.max())) if f.size else None


def coherence_band(case: Case, result: CoherenceResult) -> tuple[float, float]:
    """The frequency axis of a run's coherence figures [Hz]: the excited band widened by
    :data:`BAND_MARGIN`, within the analysis band.

    Parameters
    ----------
    case : Case
        The run's vehicle and excitations.
    result : CoherenceResult
        The run's coherence (its frequencies are the analysis band).
    """
    f = result.frequencies
    band = excited_band(case)
    if band is None:
        return float(f[0]), float(f[-1])
    lo, hi = max(float(f[0]), band[0] / BAND_MARGIN), min(float(f[-1]), band[1] * BAND_MARGIN)
    return (lo, hi) if hi > lo else (float(f[0]), float(f[-1]))


def _cap(text: str) -> str:
    return text[0].upper() + text[1:]


def _band_text(case: Case, band: tuple[float, float]) -> str:
    parts = []
    for what, series in (("road", case.roads), ("powertrain", case.forces)):
        f = (
            np.concatenate(
                [s.frequencies[(s.amplitudes != 0) & (s.frequencies > 0)] for s in series]
            )
            if series
            else np.zeros(0)
        )
        if f.size:
            parts.append(
                f"{what} {f.min():.3g}–{f.max():.3g} Hz"
                if f.size > 1 and f.max() > f.min()
                else f"{what} {f.min():.3g} Hz"
            )
    return (
        f"Frequency axis {band[0]:.3g}–{band[1]:.3g} Hz: the excited band "
        f"({', '.join(parts) or 'none'}) within the analysis band."
    )


def _mask_text(
    res: CoherenceResult, band: tuple[float, float], counts: Sequence[tuple[str, np.ndarray]]
) -> str:
    """Caption text on the masked bins; each mask of shape (F,) or (F, m) (then the range of
    the m curves' counts is given)."""
    inb = (res.frequencies >= band[0]) & (res.frequencies <= band[1])
    n = int(inb.sum())
    parts = []
    for name, m in counts:
        c = np.sum(np.asarray(m).reshape(m.shape[0], -1) & inb[:, None], axis=0)
        parts.append(f"{name} {c.min()}" if c.min() == c.max() else f"{name} {c.min()}–{c.max()}")
    return (
        "Curves are drawn only in frequency bins where their signals have power "
        f"(auto-spectrum above {res.power_floor:g} of its maximum); masked bins are gaps, "
        "and valid bins between masked ones (all of them where a curve has few) are dots. Valid "
        "bins of the "
        f"{n} on the axis: {', '.join(parts)}."
    )


def _significance(res: CoherenceResult, level: float) -> str:
    return (
        f"n_d = {res.n_averages} Welch segments; dashed: the level two independent "
        f"signals exceed with probability α = {100 * res.alpha:g} % (γ² = {level:.3f})."
    )


def study_figures(
    study: Study,
    coherence: Sequence[CoherenceResult] | None = None,
    *,
    comparison=None,
    dpi: int = 100,
    time_histories: bool = True,
) -> list[StudyFigure]:
    """Render the figures of a study.

    Parameters
    ----------
    study : Study
        With stored histories (for the time figures).
    coherence : sequence of CoherenceResult, optional
        One per run (:func:`ridetherm.studies.run.coherence`); without it no spectral figures.
    comparison : Comparison, optional
        :func:`ridetherm.studies.compare.comparison` of a study of several runs: a bar chart
        of each scenario's heat per element or kind.
    dpi : int
        Resolution of the PNGs [dots per inch]; 100 makes a figure 900 pixels wide.
    time_histories : bool
        Include the power time histories (paper Fig. 3 and one figure per run).

    Returns
    -------
    list of StudyFigure
        The comparison, Fig. 3 (power in the mount, EM run of the paper study), the power of
        every element per run (one row per element kind), Fig. 5 (ordinary coherence of the
        inputs), Figs. 6–11 (partial coherence of each input with each element's power; a
        full car's elements of one kind share a figure) and the multiple coherence per run.
    """
    names = study.names
    paper = is_paper_study(study)
    kinds = {n: s.powertrain.kind for n, s in zip(names, study.scenarios, strict=True)}
    out: list[StudyFigure] = []
    if comparison is not None and len(names) > 1:
        fig = Figure(figsize=(9.0, 5.6), layout="constrained")
        axes = fig.subplots(2, 1)
        for ax, q in zip(axes, ("rms", "mean"), strict=True):
            plot_comparison(
                comparison.names, comparison.groups, getattr(comparison, q), quantity=q, ax=ax
            )
        what = (
            "element"
            if comparison.basis == "element"
            else ("element kind (the total over the vehicle's elements of that kind)")
        )
        cap = (
            f"RMS (top) and mean (bottom) dissipated power per {what} of "
            f"{', '.join(names)}, as ratios to {names[0]} (the values are in the tables); "
            "'none': the vehicle has no such element."
        )
        roads = {s.name: s.road for s in study.scenarios}
        if len({r.model_dump_json() for r in roads.values()}) > 1:
            cap += (
                " The vehicles ran on different roads: "
                + "; ".join(f"{n}: {_road_text(r)}" for n, r in roads.items())
                + "."
            )
        out.append(StudyFigure("comparison", "comparison.png", cap, render(fig, dpi)))
    if time_histories and all(r.power is not None for r in study.results):
        for lab, r, c in zip(names, study.results, study.cases, strict=True):
            ks = c.vehicle.element_kinds
            w, z = windows(r.t)
            long = r.t.size > LONG_RECORD
            how = (
                f"left, the running RMS over {w:.3g} s windows across the whole "
                f"{r.t[-1]:.3g} s record; right, the last {z:.3g} s sample by sample"
                if long
                else "every output sample"
            )
            if paper and kinds[lab] == "em" and "mount" in r.element_names:
                cap = _cap(
                    f"Fig. 3 — thermal power in the powertrain mount, {lab}: {how}; "
                    "the axis starts at zero."
                )
                fig = plot_power_overview(r, ks, elements=[r.element_names.index("mount")])
                out.append(StudyFigure("fig3", "fig3_em_mount_power.png", cap, render(fig, dpi)))
            cap = (
                f"Dissipated power of every element of {lab}, one row per element kind: "
                f"{how}. The legend gives each element's RMS over the record; axes start "
                "at zero."
            )
            fig = plot_power_overview(r, ks)
            out.append(StudyFigure(f"power-{lab}", f"power_{lab}.png", cap, render(fig, dpi)))
    if not coherence:
        return out
    bands = [coherence_band(c, res) for c, res in zip(study.cases, coherence, strict=True)]
    two = [b for b, res in enumerate(coherence) if len(res.input_names) >= 2]
    if two:
        lo = min(bands[b][0] for b in two)
        hi = max(bands[b][1] for b in two)
        fig = None
        counts = []
        for j, b in enumerate(two):
            res = coherence[b]
            fig = plot_ordinary_coherence(
                res,
                ax=None if fig is None else fig.axes[0],
                label=names[b],
                band=(lo, hi),
                color=f"C{j}",
            )
            counts.append((names[b], res.mask_ordinary_inputs[:, 0, 1]))
        res0 = coherence[two[0]]
        cap = _cap(
            f"{'Fig. 5 — ' if paper else ''}ordinary coherence of the inputs "
            f"{res0.input_names[0]} and {res0.input_names[1]}, "
            + ", ".join(names[b] for b in two)
            + ". "
            + _significance(res0, res0.significance)
            + " "
            + _mask_text(res0, (lo, hi), counts)
            + " "
            + _band_text(study.cases[two[0]], (lo, hi))
        )
        name = "fig5_input_coherence.png" if paper else "input_coherence.png"
        out.append(StudyFigure("fig5", name, cap, render(fig, dpi)))
    for b, (res, lab, case) in enumerate(zip(coherence, names, study.cases, strict=True)):
        band = bands[b]
        el_kinds = case.vehicle.element_kinds
        for kind, members in kind_groups(el_kinds):
            outs = [res.output_names[i] for i in members]
            counts = [
                (f"input {x}", res.mask_partial[:, i, members])
                for i, x in enumerate(res.input_names)
            ]
            if len(members) == 1:
                el = outs[0]
                num = PAPER_FIGS.get((el, kinds[lab])) if paper else None
                fig = plot_partial_coherence(res, el, band=band)
                what = f"partial coherence of each input with the power of {el}, {lab}"
                fname = (
                    f"fig{num}_partial_{el}_{kinds[lab]}.png" if num else f"partial_{el}_{lab}.png"
                )
                fid = f"fig-{el}-{lab}"
            else:
                num = None
                fig = plot_partial_coherence_group(res, outs, band=band)
                what = (
                    f"partial coherence of each input with the power of the {len(outs)} "
                    f"{kind} elements of {lab} (one panel per input)"
                )
                fname, fid = f"partial_{kind}_{lab}.png", f"fig-{kind}-{lab}"
            cap = _cap(
                (f"Fig. {num} — " if num else "") + what + ", each input conditioned on "
                "the other. "
                + _significance(res, res.significance_partial)
                + " "
                + _mask_text(res, band, counts)
                + " "
                + _band_text(case, band)
            )
            out.append(StudyFigure(fid, fname, cap, render(fig, dpi)))
        groups = kind_groups(el_kinds)
        if len(res.output_names) > 4:
            fig = Figure(figsize=(9.0, 2.6 * len(groups)), layout="constrained")
            axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
            inputs = ", ".join(res.input_names)
            for ax, (kind, members) in zip(axes, groups, strict=True):
                plot_multiple_coherence(
                    res,
                    ax=ax,
                    outputs=[res.output_names[i] for i in members],
                    band=band,
                    ylabel=f"{kind}: γ²(y : {inputs})",
                )
                if ax is not axes[-1]:
                    ax.set_xlabel("")
        else:
            fig = plot_multiple_coherence(res, band=band)
        counts = [(kind, res.mask_multiple[:, members]) for kind, members in groups]
        cap = (
            f"Multiple coherence of each element's power with all inputs together, {lab}. "
            + _significance(res, res.significance_multiple)
            + " "
            + _mask_text(res, band, counts)
            + " "
            + _band_text(case, band)
        )
        out.append(StudyFigure(f"multiple-{lab}", f"multiple_{lab}.png", cap, render(fig, dpi)))
    return out


def _road_text(road: object) -> str:
    """A road in a few words: its kind, class and speed."""
    kind = getattr(road, "kind", "")
    klass = getattr(road, "road_class", None)
    speed = float(getattr(road, "speed", float("nan")))
    return (
        f"{kind}{' class ' + str(klass) if klass else ''} at {speed * 3.6:.4g} km/h, "
        f"seed {getattr(road, 'seed', '—')}"
    )
