"""A vehicle at a glance, for a design review and for ``ridetherm check``: its masses and
inertias, geometry, static loads, and its modes with their damping ratios at rest and at the
operating point.

Everything here comes from the scenario and the vehicle linearised about static equilibrium —
no time integration: the masses as the scenario gives them, the static loads of
:func:`ridetherm.model.statics.static_loads` (``K q_s = −g M_heave``), the modes of
:func:`ridetherm.model.modal.modes` on the tangent vehicle at rest and on the statistically
linearised one under the scenario's own road and powertrain
(:func:`ridetherm.solve.stability.equivalent_vehicle`, Caughey 1963). The linearisation is its
only iteration; the stability pre-check makes the same one, and passes it on
(``operating=``, as ``ridetherm check`` does) so that it is made once.

>>> from ridetherm.io.scenario import paper_scenario
>>> from ridetherm.studies.build import build
>>> s = paper_scenario("ice")
>>> ov = vehicle_overview(s, build(s)[0])
>>> round(ov.total_mass, 1), ov.modes[0].state
(2055.0, 'at rest')
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..io.scenario import Scenario
from ..model.linear import LinearVehicle, linear_vehicle
from ..model.modal import Modes, modes
from ..model.statics import static_loads
from ..solve.engine import Case
from ..solve.stability import equivalent_vehicle

__all__ = ["ModeRow", "VehicleOverview", "vehicle_overview"]


@dataclass(frozen=True)
class ModeRow:
    """One mode of the linearised vehicle.

    Attributes
    ----------
    state : {"at rest", "operating point"}
    number : int
        1-based, in ascending natural frequency.
    f_n : float
        Natural frequency ``|λ| / 2π`` [Hz].
    zeta : float
        Damping ratio ``−Re λ / |λ|`` [-] (1 for an overdamped, real eigenvalue).
    dominant : str
        DOF with the largest share of the mode's kinetic energy.
    share : str
        DOFs with at least 5 % of it, e.g. ``"body 89 %, pitch 9 %"``.
    """

    state: str
    number: int
    f_n: float
    zeta: float
    dominant: str
    share: str


@dataclass(frozen=True)
class VehicleOverview:
    """Masses, geometry, static loads and modes of a scenario's vehicle.

    Attributes
    ----------
    name : str
        The scenario's name.
    kind : str
        ``vehicle.kind`` (``"paper"``, ``"quarter"``, ``"half"``, ``"full"``, …).
    inertias : tuple of (str, str, float, str)
        Per DOF: name, kind (heave, pitch, roll), mass [kg] or moment of inertia [kg m²],
        unit.
    total_mass : float
        Sum of the heave DOFs' masses [kg] (the weight the tyres carry, over g).
    unsprung_mass : float
        Mass of the DOFs the tyres stand on [kg].
    geometry : tuple of (str, float, str)
        Lengths of the vehicle section as the scenario has them (``a``, ``b``, tracks, mount
        positions) and the wheelbase (the rearmost contact's distance behind the front axle)
        [m]; empty for a vehicle without lengths (a chain).
    static_load : tuple of (str, str, float)
        Per element: name, kind, static compressive load under gravity [N].
    front_share : float or None
        Share of the weight on the front axle's tyres [-]; None for a single contact.
    modes : tuple of ModeRow
        At rest, then at the operating point.
    """

    name: str
    kind: str
    inertias: tuple[tuple[str, str, float, str], ...]
    total_mass: float
    unsprung_mass: float
    geometry: tuple[tuple[str, float, str], ...]
    static_load: tuple[tuple[str, str, float], ...]
    front_share: float | None
    modes: tuple[ModeRow, ...]

    def body_modes(self, state: str = "at rest") -> tuple[ModeRow, ...]:
        """The ride modes: modes whose dominant DOF carries no tyre, at ``state``."""
        wheels = {n for n, k, _, _ in self.inertias if k == "wheel"}
        return tuple(m for m in self.modes if m.state == state and m.dominant not in wheels)


def _rows(state: str, m: Modes) -> list[ModeRow]:
    return [
        ModeRow(
            state,
            int(r["mode"]),  # type: ignore[call-overload]
            float(r["f_n [Hz]"]),  # type: ignore[arg-type]
            float(r["zeta [-]"]),  # type: ignore[arg-type]
            str(r["dominant DOF"]),
            str(r["energy share"]),
        )
        for r in m.rows()
    ]


def _lengths(s: Scenario) -> list[tuple[str, float, str]]:
    """Every length [m] of the vehicle section, by its path (``a``, ``front.track``, …)."""
    out: list[tuple[str, float, str]] = []

    def walk(model: object, prefix: str) -> None:
        fields = getattr(type(model), "model_fields", {})
        for name, info in fields.items():
            value = getattr(model, name)
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            if extra.get("unit") == "m" and isinstance(value, int | float):
                out.append((f"{prefix}{name}", float(value), "m"))
            elif hasattr(type(value), "model_fields"):
                walk(value, f"{prefix}{name}.")
            elif isinstance(value, list):
                for i, item in enumerate(value):
                    if hasattr(type(item), "model_fields"):
                        walk(item, f"{prefix}{name}[{i}].")

    walk(s.vehicle, "vehicle.")
    return out


def vehicle_overview(
    s: Scenario, case: Case, *, max_iter: int = 500, operating: LinearVehicle | None = None
) -> VehicleOverview:
    """The vehicle of a scenario at a glance: masses, geometry, static loads, modes.

    Parameters
    ----------
    s : Scenario
        For the name and the lengths of the vehicle section.
    case : Case
        The scenario built (:func:`ridetherm.studies.build.build`): the vehicle, and the
        road and powertrain the operating point is linearised under.
    max_iter : int
        Iteration limit of the statistical linearisation. Default 500 (that of
        :func:`ridetherm.model.equivalent.equivalent_linear`).
    operating : LinearVehicle, optional
        The vehicle already linearised at the operating point, e.g. by the stability
        pre-check (:attr:`ridetherm.solve.stability.PrecheckReport.equivalent`, the same
        linearisation with ``max_iter = 500``): used as it is instead of linearising again.

    Returns
    -------
    VehicleOverview

    Raises
    ------
    InputError
        A DOF no linear spring holds at rest (no static equilibrium, a rigid-body mode).
    SimulationError
        The statistical linearisation does not converge.
    """
    v = case.vehicle
    tyres = list(v.road_elements)
    wheel_dofs = {
        d
        for e in tyres
        for d, c in v.elements[e].connects
        if c != 0 and v.dofs[v.dof_names.index(d)].kind == "heave"
    }
    inertias = tuple(
        (
            d.name,
            "wheel" if d.name in wheel_dofs else d.kind,
            d.inertia,
            "kg" if d.kind == "heave" else "kg m²",
        )
        for d in v.dofs
    )
    total = float(sum(d.inertia for d in v.dofs if d.kind == "heave"))
    unsprung = float(sum(d.inertia for d in v.dofs if d.name in wheel_dofs))
    loads = static_loads(v)
    load_rows = tuple(
        (el.name, el.kind, float(loads[e]))
        for e, el in enumerate(v.elements)
        if el.kind != "other" or el.spring.rest_tangent() > 0
    )
    behind = np.array([v.elements[e].road.behind for e in tyres])  # type: ignore[union-attr]
    front_share = None
    if len(tyres) > 1 and np.any(behind > 0):
        tyre_load = loads[tyres]
        front_share = float(tyre_load[behind == 0].sum() / tyre_load.sum())
    geometry = _lengths(s)
    if len(tyres) > 1 and np.any(behind > 0):
        geometry.append(("wheelbase (derived)", float(behind.max()), "m"))
    rest = linear_vehicle(v)
    op = equivalent_vehicle(case, rest, max_iter=max_iter) if operating is None else operating
    rows = _rows("at rest", modes(rest)) + _rows("operating point", modes(op))
    return VehicleOverview(
        name=s.name,
        kind=str(getattr(s.vehicle, "kind", "")),
        inertias=inertias,
        total_mass=total,
        unsprung_mass=unsprung,
        geometry=tuple(geometry),
        static_load=load_rows,
        front_share=front_share,
        modes=tuple(rows),
    )
