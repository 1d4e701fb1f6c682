"""``ridetherm coherence``: the frequency-domain analysis of one scenario — ordinary,
partial and multiple coherence.
"""

from __future__ import annotations

from typing import Annotated

import typer
from rich.text import Text

from .common import (
    MemoryOpt,
    OutOpt,
    OverwriteAnyOpt,
    OverwriteOpt,
    ScenarioArg,
    UnsafeOpt,
    claim_out,
    out,
    sizes,
    styled,
    warn,
)
from .outputs import coherence_outputs, write_inputs, write_results

__all__ = ["coherence_cmd"]


def coherence_cmd(
    scenario: ScenarioArg,
    folder: OutOpt = None,
    overwrite: OverwriteOpt = False,
    overwrite_any: OverwriteAnyOpt = False,
    plots: Annotated[bool, typer.Option(help="Write the coherence figures.")] = True,
    unsafe: UnsafeOpt = False,
    memory_budget: MemoryOpt = None,
) -> None:
    """Frequency-domain analysis of one scenario: ordinary, partial, multiple coherence.

    Inputs are the powertrain force and the road (in the scenario's analysis.input_order),
    outputs the dissipated power of each element. Writes coherence.csv (one row per
    frequency and curve), results.nc and the figures. The Welch settings come from the
    scenario's analysis table and are checked against the record before anything runs:
    nperseg must leave at least 3 segments.
    """
    from ..io.scenario import load_scenario
    from ..solve.resources import check_needs, history_needs
    from ..studies.compare import check_welch
    from ..studies.run import run_scenarios

    s = load_scenario(scenario)
    check_welch(s)  # refuse Welch settings the record cannot carry before the run
    check_needs(
        history_needs(
            1, s.solver.steps, s.solver.substeps, *sizes(s), coherence=True, figures=plots
        ),
        memory_budget,
    )
    with claim_out(folder, "coherence", overwrite=overwrite, overwrite_any=overwrite_any) as dest:
        study = run_scenarios([s], unsafe=unsafe)
        for w in study.warnings:
            warn(w)
        study.raise_on_failure()
        results = coherence_outputs(study, dest)
        write_inputs(dest, study.scenarios)
        write_results(dest, study, coherence=results)
        if plots:
            from ..present.figures import study_figures

            for f in study_figures(study, results, time_histories=False):
                dest.write(f.filename, f.png)
        out.print(Text.assemble("Results written to ", styled(str(dest.path), "bold")))
