"""Exceptions raised at the package boundary.

Every error a user can cause names the field, the value, the allowed range and the fix, so
that the command-line tool can print it as a single line (exit code 2). Failures of a run
that was set up correctly (divergence) are :class:`SimulationError` (exit code 1).
"""

from __future__ import annotations

__all__ = ["InputError", "RidethermError", "SimulationError"]


class RidethermError(Exception):
    """Base class of every error ridetherm raises on purpose."""


class InputError(RidethermError, ValueError):
    """A value given by the user is outside what the model accepts.

    Parameters
    ----------
    field : str
        Dotted name of the offending field, e.g. ``"vehicle.m1"`` or ``"solver.dt"``.
    value : object
        The value that was given.
    allowed : str
        The allowed range or set, in words, e.g. ``"> 0 kg"``.
    fix : str, optional
        What the user should do instead.
    """

    def __init__(self, field: str, value: object, allowed: str, fix: str = "") -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.fix = fix
        msg = f"{field} = {value!r} is not allowed: must be {allowed}"
        if fix:
            msg += f"; {fix}"
        # one line, always: a key or message with control characters is shown escaped
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in msg))


class SimulationError(RidethermError, RuntimeError):
    """A run stopped because its state left the finite or physical range.

    Parameters
    ----------
    message : str
        What happened, including when (time [s]), where (element) and which run.
    """
