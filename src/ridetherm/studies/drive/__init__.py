"""Element temperatures over a drive: a heat map from short vibration runs, the thermal network
over the cycle, and the direct co-simulation that cross-checks it.

The paper computes the heat power of each damping element at one operating point and names
its temperature as future work (Demić, conclusion). Vibration and heat live on time scales
10⁵ apart (milliseconds against minutes), so the drive is computed quasi-steadily:

1. **Operating points.** The cycle gives the vehicle speed ``v(t)``; the engine speed follows
   the gear schedule (idle at standstill), the motor speed one fixed reduction
   (:mod:`ridetherm.excitation.gears`); the road is the scenario's road law with its speed
   replaced (and its ISO 8608 class per segment of the drive, if given); at standstill there
   is no road input and no rolling resistance. The road laws hold from 0.1 m/s; a cycle's
   speeds between standstill and 0.1 m/s (the regulation cycles have a few) take the heat
   interpolated between the two.
2. **Heat map.** Short runs on the batch engine over a grid of speed × temperature give the
   mean heat power ``P_e(v, T)`` of every element (all elements at temperature ``T``: damper
   coefficients through the fade or oil law, mount stiffness and damping through the WLF
   shift, :mod:`ridetherm.model.properties`). Each run starts at rest, so its first
   ``settle`` seconds are left out: the mean over ``[settle, settle + window]`` is
   ``(E(settle + window) − E(settle)) / window`` with ``E`` the dissipated energy the engine
   integrates inside its RK4 step (two runs of the same excitation, one of them stopped at
   ``settle``). The grid follows the gear changes (the engine speed jumps there), and the map
   is interpolated by monotone cubic (PCHIP) pieces in speed within each gear and in
   temperature. Each operating point's runs meet the road on a stretch of their own (the
   road's phases advanced by the point's index times the run's length): a 32 s mean carries
   the road realisation's error (≈ 1 %, the cross terms of its harmonics the window does not
   average out), which, with every point on the same stretch, repeats at neighbouring speeds
   and adds up along a drive (measured: the EV's mount −3.5 % of its energy against the
   co-simulation over the WLTC's first phase); on stretches of their own the points' errors
   average out along a drive, as the co-simulation's windows tile the road it meets. The
   runs of one point (its temperatures, the path map's states) share its stretch, so that the
   map's change with temperature holds the laws' effect alone.
3. **Path map.** The heat map takes each element's heat with every other element at its
   temperature, but the elements do not share one: a mount in its bay's air ends a WLTC
   ≈ 11 K above the dampers, and its heat with the dampers at its temperature is 6–9 % low
   (their fade changes the body's motion); a tyre's heat depends on its damper's temperature,
   not its own. So a first pass of the thermal network with the heat map gives the
   temperature of every element along the drive; at states along that path (every element
   at its own temperature of the pass, :data:`~.quasi_steady.PATH_STATES` times equally
   spaced, a start with all elements at one temperature taking no run) short runs at the
   map's speed nodes, on the same road as the map's, give the heat ``P_e(v, X_k)``. The
   correction ``D_e(v, k) = P_e(v, X_k) − P_map,e(v, X_k,e)`` (the difference the others'
   own temperatures make at element ``e``'s) is interpolated in speed as the map and linearly
   in time between the states, and the next pass takes each element's heat as
   ``P_map,e(v, T_e) + D_e``: the map carries the heat's change with the element's own current
   temperature, the correction the others' departure from it; along the path it is the heat
   with every element at its own temperature exactly. A third pass, states from the second,
   changes the temperatures by far less (0.04 % of the energy on the WLTC), so two passes
   are the default (:class:`~.heatmap.PathMap`).
4. **Thermal network.** One node per tyre, damper and mount (:mod:`ridetherm.analysis.
   temperature`), ``C dT_e/dt = P_e(v(t), T_e) + P_rr,e(t) − G_e(v)(T_e − T_air,e)``, each
   element with its own temperature; the tyres also take their rolling-resistance heat
   ``P_rr = C_rr F_z v`` (a separate, labelled source: it dominates real tyre heating), with
   ``F_z`` the static load of each tyre from gravity.
5. **Co-simulation (cross-check).** Vibration windows in sequence along the drive: at every
   sample of the cycle a window at that speed, with every element's properties at its own
   current temperature, on the stretch of road the car meets then (the road's phases
   advanced to the sample's time; the windows of consecutive samples tile the road met along
   the drive); temperatures and properties are updated between batches of windows every
   ``cosim.update`` seconds. Every window is *restarted* from rest, its road ``settle``
   seconds earlier (at least :data:`~.cosim.COSIM_SETTLE`), and the settling part is left
   out, as in the map: the batch engine starts each run at rest (it takes no initial
   state), and the vibration forgets its start within a few decay times of its slowest
   mode. A start from rest lacks
   the energy of the steady motion, and the deficit decays as that mode (ζ ≈ 0.12 for a
   body mode above a damper's knee): after the map's 1 s a 1 s window holds 0.1–0.5 % less
   heat than a continuous run over the same road (the realistic cars' dampers at 30 m/s),
   after 2 s within 0.06 %. A 32 s map run dilutes the same deficit 32-fold.

6. **Heat by source.** The heat map's runs repeated with the road alone and with the
   powertrain's orders alone (:class:`~.heatmap.SourceMap`) give each source's share of an
   element's heat at every operating point; the drive splits each element's heat along its
   path by these shares, beside the torque reaction's quasi-static heat, and reports what
   the parts do not add up to (:func:`~.quasi_steady.split_by_source`).

7. **Road events.** Each event of the road is met where the distance travelled reaches its
   ``at``; its heat is the difference of two short runs at that speed and temperature, with
   and without it, and enters every element's node as a jump ``ΔT = E/C``
   (:mod:`.events`).

The co-simulation gives each element its own temperature directly; the path map makes the
quasi-steady drive do the same.

Examples
--------
>>> from ridetherm.io.scenario import parse_scenario
>>> s = parse_scenario({"vehicle": {"kind": "paper", "m1": 45, "m2": 442, "m3": 50,
...     "x1": 2.2e5, "x2": 0, "x3": 0, "x4": 2.83e4, "x5": 0, "x6": 1.26e5, "x7": 0, "x8": 200,
...     "x9": 2000, "x10": 0, "x11": 1000, "x12": 0}, "road": {"kind": "iso8608"},
...     "drive": {"cycle": "constant", "speed": 20, "duration": 60,
...               "map": {"window": 2, "speed_step": 10}}})
>>> r = drive_quasi_steady(setup_drive(s))
>>> r.names, bool(r.history.final[1] > 20.0)
(('tyre', 'suspension', 'mount'), True)
"""

from .cosim import compare_methods, drive_cosim
from .dataset import drive_dataset
from .heatmap import (
    HeatMap,
    PathMap,
    SourceMap,
    build_heat_map,
    build_path_map,
    build_source_map,
    extend_heat_map,
    map_plan,
    map_runs,
)
from .needs import drive_needs
from .quasi_steady import drive_quasi_steady, one_way_history
from .result import DriveResult
from .setup import (
    MAP_SOURCES,
    DriveModel,
    damping_factors,
    mean_heat,
    operating_cases,
    setup_drive,
    shaft_rpm,
    vehicle_at,
)

__all__ = [
    "MAP_SOURCES",
    "DriveModel",
    "DriveResult",
    "HeatMap",
    "PathMap",
    "SourceMap",
    "build_heat_map",
    "build_path_map",
    "build_source_map",
    "compare_methods",
    "damping_factors",
    "drive_cosim",
    "drive_dataset",
    "drive_needs",
    "drive_quasi_steady",
    "extend_heat_map",
    "map_plan",
    "map_runs",
    "mean_heat",
    "one_way_history",
    "operating_cases",
    "setup_drive",
    "shaft_rpm",
    "vehicle_at",
]
