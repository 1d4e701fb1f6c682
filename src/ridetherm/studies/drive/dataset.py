"""A drive as an ``xarray.Dataset`` (``drive.nc``): temperatures, heat by source, the map,
with the scenario's provenance (:func:`drive_dataset`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .result import DriveResult

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["drive_dataset"]


def drive_dataset(result: DriveResult) -> xr.Dataset:
    """A drive as an ``xarray.Dataset`` with dimensions ``time`` and ``element``.

    Variables: ``temperature_C``, ``vibration_W``, ``rolling_W``, ``heat_in_J``,
    ``heat_to_air_J``, ``speed_m_s``, ``shaft_rpm``, ``limit_C`` (NaN: none) and
    ``time_above_limit_s``, and with the split by source ``heat_by_source_J`` (dimensions
    ``source``, ``element``: road, torque reaction, powertrain orders, residual); attributes
    name the scenario, the method and the cycle.
    """
    import xarray as xr

    h = result.history
    dims = ("time", "element")
    ds = xr.Dataset(
        {
            "temperature_C": (
                dims,
                h.temperature,
                {"units": "degC", "long_name": "element temperature"},
            ),
            "vibration_W": (
                dims,
                result.vibration_power,
                {
                    "units": "W",
                    "long_name": "vibration damping heat (paper eq. 9), mean at the operating "
                    "point",
                },
            ),
            "rolling_W": (
                dims,
                result.rolling_power,
                {"units": "W", "long_name": "rolling-resistance heat C_rr F_z v"},
            ),
            "heat_in_J": (dims, h.heat_in, {"units": "J", "long_name": "cumulative heat in"}),
            "heat_to_air_J": (
                dims,
                h.heat_out,
                {"units": "J", "long_name": "cumulative heat to the air"},
            ),
            "speed_m_s": ("time", h.speed, {"units": "m/s", "long_name": "vehicle speed"}),
            "shaft_rpm": (
                "time",
                result.rpm,
                {"units": "rpm", "long_name": "engine or motor speed"},
            ),
            "limit_C": ("element", result.limits, {"units": "degC"}),
            "time_above_limit_s": ("element", result.time_above_limits(), {"units": "s"}),
            "capacity_J_K": ("element", h.capacity, {"units": "J/K"}),
            "air_C": (
                "element",
                h.ambient,
                {"units": "degC", "long_name": "air temperature at the element"},
            ),
        },
        coords={
            "time": ("time", h.time, {"units": "s"}),
            "element": list(result.names),
            "kind": ("element", list(result.kinds)),
        },
        attrs={
            "title": f"ridetherm drive of {result.scenario}",
            "scenario": result.scenario,
            "method": result.method,
            "cycle": result.cycle.name,
            "cycle_source": result.cycle.source,
            "powertrain": result.powertrain,
            "notes": "; ".join(result.notes),
        },
    )
    by = result.source_heat
    if by is not None:
        ds["heat_by_source_J"] = xr.DataArray(
            np.stack([by[0], result.reaction_heat, by[1], by[2]]),
            dims=("source", "element"),
            coords={"source": list(SOURCE_NAMES)},
            attrs={
                "units": "J",
                "long_name": "vibration heat over the drive by source (residual: what the "
                "parts do not add up to)",
            },
        )
    return ds


#: The sources of ``heat_by_source_J``, in its order.
SOURCE_NAMES = ("road", "torque reaction", "powertrain orders", "residual")
