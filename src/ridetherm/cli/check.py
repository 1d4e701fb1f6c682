"""``ridetherm check``: a scenario validated and described in a moment, nothing written.

What a run would refuse, ``check`` refuses with the same one line (exit 2); what a run would
warn about, ``check`` prints, with the warnings on values that look like a unit slip. Beside
them: the vehicle at a glance (masses, geometry, static loads), its modes with their damping
ratios at rest and at the operating point, and the stability pre-check of the time step. No
kernel is compiled, no output folder claimed, no file written.
"""

from __future__ import annotations

from rich.text import Text

from .common import ScenarioArg, fmt, out, styled, table, warn

__all__ = ["check_cmd", "zeta_text"]


def zeta_text(z: float) -> str:
    """A damping ratio in three decimals, never ``-0.000``."""
    return f"{0.0 if abs(z) < 5e-4 else z:.3f}"


def check_cmd(scenario: ScenarioArg) -> None:
    """Validate a scenario and describe its vehicle, in a moment; writes nothing.

    Prints the vehicle summary (masses, geometry, static loads), its modes with their
    damping ratios at rest and at the operating point, the stability pre-check of the time
    step, and warnings on values that look like a unit slip (a speed of 100 written without a
    unit runs at 100 m/s). Exit code 2 and one line naming the field where a run would refuse
    the scenario; 0 otherwise, warnings included.
    """
    from ..errors import InputError
    from ..io.scenario import load_scenario
    from ..solve.stability import precheck
    from ..studies.build import build, step_note
    from ..studies.overview import vehicle_overview
    from ..studies.plausible import input_warnings, mode_warnings

    s = load_scenario(scenario)
    case, solver = build(s)
    try:
        rep = precheck(case, solver)
    except InputError:
        # a value that looks like a unit slip (a speed of 100 meant as km/h runs at 360 km/h)
        # is often why the step is refused: said before the refusal
        for w in input_warnings(s, case.vehicle):
            warn(w)
        raise
    note = step_note(s, case)
    ov = vehicle_overview(s, case, operating=rep.equivalent)  # linearised once
    out.print(
        Text.assemble(
            styled("valid: ", "green"),
            styled(s.name, "bold"),
            f" ({s.vehicle.kind} vehicle, {s.road.kind} road at {fmt(s.road.speed)} m/s = "
            f"{fmt(s.road.speed * 3.6)} km/h, powertrain {s.powertrain.kind}; "
            f"{s.solver.steps:,} steps of {fmt(s.solver.dt * 1e3)} ms)",
        )
    )
    rows = [(n, k, fmt(m), u) for n, k, m, u in ov.inertias]
    rows.append(("total (heave DOFs)", "", fmt(ov.total_mass), "kg"))
    if ov.unsprung_mass:
        rows.append(("unsprung (the tyres' DOFs)", "", fmt(ov.unsprung_mass), "kg"))
    out.print(table(f"{s.name} — masses and inertias", ("DOF", "kind", "value", "unit"), rows))
    if ov.geometry:
        out.print(
            table(
                f"{s.name} — geometry",
                ("length", "value [m]"),
                [(n, fmt(x)) for n, x, _ in ov.geometry],
                right=("value [m]",),
            )
        )
    title = f"{s.name} — static loads under gravity (9.80665 m/s², vehicle linearised at rest)"
    if ov.front_share is not None:
        title += f"; front axle {100 * ov.front_share:.1f} % of the weight"
    out.print(
        table(
            title,
            ("element", "kind", "load [N]"),
            [(n, k, fmt(x)) for n, k, x in ov.static_load],
            right=("load [N]",),
        )
    )
    rest = [m for m in ov.modes if m.state == "at rest"]
    op = {m.number: m for m in ov.modes if m.state == "operating point"}
    cols = ("mode", "f_n [Hz]", "ζ [-]", "f_n operating [Hz]", "ζ operating [-]", "energy share")
    out.print(
        table(
            f"{s.name} — modes at rest and at the operating point (statistical linearisation "
            "under the scenario's road and powertrain)",
            cols,
            [
                (
                    str(m.number),
                    fmt(m.f_n),
                    zeta_text(m.zeta),
                    fmt(op[m.number].f_n) if m.number in op else "—",
                    zeta_text(op[m.number].zeta) if m.number in op else "—",
                    m.share,
                )
                for m in rest
            ],
            right=cols[1:5],
        )
    )
    spp = rep.samples_per_period_internal
    out.print(
        Text(
            f"Stability pre-check: internal step {fmt(rep.h * 1e3)} ms within the limit "
            f"{fmt(rep.h_max * 1e3)} ms (RK4 stability from rest to the expected response "
            f"bound, with a safety factor); highest excitation {fmt(rep.f_max)} Hz, "
            + (f"{fmt(spp)} samples per period." if spp != float("inf") else "no excitation.")
        )
    )
    if note is not None:
        out.print(Text(note[0].upper() + note[1:] + "."))
    wheels = [n for n, k, _, _ in ov.inertias if k == "wheel"]
    found = [*rep.warnings, *input_warnings(s, case.vehicle), *mode_warnings(ov.modes, wheels)]
    for w in found:
        warn(w)
    out.print(
        styled(
            f"{len(found)} warning{'s' if len(found) != 1 else ''}; nothing written."
            if found
            else "No warnings; nothing written.",
            "dim",
        )
    )
