"""Studies: one or more scenarios on one time grid, the paper's study, convergence checks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .errors import InputError
from .integrate import solve_adaptive
from .presets import TABLE3
from .scenario import Scenario, analysis_settings, build, paper_scenario
from .simulate import BatchResult, Case, Solver, ratio, simulate
from .spectral import CoherenceResult, coherence_analysis
from .stability import PrecheckReport, precheck
from .thermal import summary_rows

__all__ = [
    "Study",
    "adaptive_check",
    "coherence",
    "paper_study",
    "run_scenarios",
    "step_check",
]


@dataclass(frozen=True)
class Study:
    """Scenarios simulated together (one batch) on one time grid.

    Attributes
    ----------
    scenarios : tuple of Scenario
    cases : tuple of Case
    solver : Solver
    result : BatchResult
        Run ``b`` belongs to ``scenarios[b]``.
    prechecks : tuple of PrecheckReport
        Stability pre-check of each run (warnings included).
    """

    scenarios: tuple[Scenario, ...]
    cases: tuple[Case, ...]
    solver: Solver
    result: BatchResult
    prechecks: tuple[PrecheckReport, ...] = ()

    @property
    def warnings(self) -> list[str]:
        """Pre-check warnings of all runs, each prefixed with its scenario name, no repeats."""
        out: list[str] = []
        for s, p in zip(self.scenarios, self.prechecks, strict=False):
            for w in p.warnings:
                line = f"{s.name}: {w}"
                if line not in out:
                    out.append(line)
        return out

    @property
    def labels(self) -> list[str]:
        """Powertrain label of each run (``"ice"``, ``"em"``, …)."""
        return [s.label for s in self.scenarios]


def run_scenarios(
    scenarios: Sequence[Scenario],
    *,
    store: bool = True,
    progress: Callable[[int, int], None] | None = None,
    unsafe: bool = False,
) -> Study:
    """Validate, pre-check, build and simulate scenarios that share one solver grid.

    Parameters
    ----------
    unsafe : bool
        Run even when the stability pre-check refuses the step (it then only warns).
    """
    built = [build(s) for s in scenarios]
    checks = tuple(precheck(c, sv, unsafe=unsafe) for c, sv in built)
    solver = built[0][1]
    for s, (_, sv) in zip(scenarios, built, strict=True):
        if sv != solver:
            raise InputError(
                f"{s.name}: solver", sv, f"the same solver settings as {scenarios[0].name}"
            )
    cases = tuple(c for c, _ in built)
    result = simulate(cases, solver, store=store, progress=progress)
    return Study(tuple(scenarios), cases, solver, result, checks)


#: Names of the inputs in tables and figures (``analysis.input_order`` vocabulary).
INPUT_SIGNALS = {"force": "f_in", "road": "q0"}


def coherence(study: Study) -> list[CoherenceResult]:
    """Ordinary, partial and multiple coherence of each run (SPEC §6, paper Figs. 5–11).

    Inputs: the powertrain force ``F_in`` and the road ``q0`` in the scenario's
    ``analysis.input_order`` (conditioning order, x1 first); outputs: the dissipated power of
    each element. Welch settings and the frequency band come from ``scenario.analysis``.
    """
    r = study.result
    if r.power is None:
        raise InputError("store", False, "True", "simulate with histories to analyse spectra")
    out = []
    for b, s in enumerate(study.scenarios):
        a = analysis_settings(s)
        inputs = np.stack([getattr(r, INPUT_SIGNALS[k])[b] for k in a["input_order"]])
        out.append(
            coherence_analysis(
                inputs, r.power[b].T, 1.0 / study.solver.dt,
                input_names=tuple(a["input_order"]), output_names=r.element_names,
                window=a["window"], nperseg=a["nperseg"], noverlap=a["noverlap"],
                f_range=a["f_range"],
            )
        )  # fmt: skip
    return out


def paper_study(**kw) -> Study:
    """The paper's ICE and EM vehicles with the built-in defaults (Table 3)."""
    return run_scenarios([paper_scenario("ice"), paper_scenario("em")], **kw)


def paper_table3(study: Study) -> list[dict[str, object]]:
    """Our RMS beside the paper's Table 3, with ratios, one row per powertrain and element.

    The rows of :func:`ridetherm.thermal.summary_rows` plus ``paper_rms_W`` and
    ``ratio_to_paper`` (empty where the paper has no value or the run failed).
    """
    rows = summary_rows(study.result, study.labels)
    for row in rows:
        paper = TABLE3.get(str(row["powertrain"]), {}).get(str(row["element"]))
        ok = row["status"] == "ok"
        row["paper_rms_W"] = paper if paper is not None else ""
        row["ratio_to_paper"] = float(row["rms_W"]) / paper if ok and paper else ""
    return rows


def paper_claims(study: Study) -> list[tuple[str, bool]]:
    """The paper's qualitative claims (SPEC §7) evaluated on our results."""
    lab = study.labels
    rms = study.result.rms
    el = study.result.element_names
    out = []
    for p in ("ice", "em"):
        if p in lab:
            b = lab.index(p)
            t, s, m = (rms[b, el.index(x)] for x in ("tyre", "suspension", "mount"))
            out.append((f"{p.upper()}: tyre > suspension > mount", bool(t > s > m)))
    if "ice" in lab and "em" in lab:
        bi, be = lab.index("ice"), lab.index("em")
        for name, sign in (("tyre", ">"), ("suspension", "<"), ("mount", "<")):
            i = el.index(name)
            ok = rms[be, i] > rms[bi, i] if sign == ">" else rms[be, i] < rms[bi, i]
            out.append((f"EM {name} {sign} ICE {name}", bool(ok)))
    return out


@dataclass(frozen=True)
class StepCheck:
    """How far results move when the internal step is refined (SPEC §4).

    Attributes
    ----------
    factors : tuple of int
        Sub-step factors compared, e.g. (1, 2): the step and its half.
    rms : ndarray, shape (len(factors), B, n)
        RMS power [W] at each step (same output samples).
    energy : ndarray, shape (len(factors), B, n)
        Dissipated energy [J] at each step.
    rel_residual : ndarray, shape (len(factors), B)
    """

    factors: tuple[int, ...]
    rms: np.ndarray
    energy: np.ndarray
    rel_residual: np.ndarray

    def rms_change(self) -> np.ndarray:
        """Relative change of the RMS from the first to the last factor, shape (B, n).

        NaN where the RMS is zero (an element without damping): shown as "—".
        """
        return ratio(self.rms[-1], self.rms[0]) - 1.0

    def energy_change(self) -> np.ndarray:
        """Relative change of the dissipated energy, as :meth:`rms_change`."""
        return ratio(self.energy[-1], self.energy[0]) - 1.0


def step_check(study: Study, factors: Sequence[int] = (1, 2)) -> StepCheck:
    """Rerun a study with ``substeps × f`` for each factor (same output grid, summaries only)."""
    rms, energy, res = [], [], []
    for f in factors:
        sv = replace(study.solver, substeps=study.solver.substeps * int(f))
        if f == 1:
            r = study.result
        else:
            r = simulate(study.cases, sv, store=False)
            r.raise_on_failure()
        rms.append(r.rms)
        energy.append(r.energy)
        res.append(r.relative_residual)
    return StepCheck(tuple(int(f) for f in factors), np.array(rms), np.array(energy), np.array(res))


def adaptive_check(
    case: Case, solver: Solver, duration: float = 1.0, *, rtol: float = 1e-9, atol: float = 1e-12
) -> tuple[BatchResult, dict[str, np.ndarray]]:
    """Cross-check the fixed-step kernel against ``solve_ivp`` (DOP853) over ``duration`` [s].

    Returns the fixed-step result on the shortened record and the adaptive solver's dissipated
    energy per element [J] (``"energy"``) with its success flag and message.
    """
    steps = max(1, round(duration / solver.dt))
    short = replace(solver, steps=steps)
    fixed = simulate(case, short, store=False)
    p = case.chain.pack()
    t_eval = short.time()

    w_r, a_r, p_r = 2 * np.pi * case.road.frequencies, case.road.amplitudes, case.road.phases
    w_f, a_f, p_f = 2 * np.pi * case.force.frequencies, case.force.amplitudes, case.force.phases

    def road(t):  # the exact sums of eq. 6 and its derivative (no interpolation)
        arg = w_r * t + p_r
        return float(np.sin(arg) @ a_r), float(np.cos(arg) @ (a_r * w_r))

    def force(t):
        return float(np.sin(w_f * t + p_f) @ a_f)

    f_top = max(case.road.f_max, case.force.f_max, 1.0)
    _, _, acc, ok, msg = solve_adaptive(
        p.masses, p.spring, p.damper, p.forced, road, force, t_eval,
        rtol=rtol, atol=atol, max_step=0.25 / f_top,
    )  # fmt: skip
    return fixed, {"energy": acc[-1, 1:], "work_in": acc[-1, 0], "success": ok, "message": msg}
