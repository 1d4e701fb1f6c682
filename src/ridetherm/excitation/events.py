"""Single road events — step, half-round, pothole, speed hump — on one or both tracks of any
road, with the tyre's envelope.

Each event is a shape ``z(s)`` [m] of the distance ``s`` [m] from its start with a closed-form
antiderivative, so its envelope, the moving average of length ``b`` (ASTM E1926's 250 mm for
IRI; the simplest accepted model of a tyre's enveloping of short obstacles), is exact::

    z̄(x) = (Z(x + b/2) − Z(x − b/2)) / b,      z̄'(x) = (z(x + b/2) − z(x − b/2)) / b

with ``Z' = z``. A step becomes a ramp over ``b``; the other shapes lose their corners.

Shapes (distance ``s`` from the event's start ``at``):

* ``step``: ``H`` for ``s ≥ 0``.
* ``half-round``: ``√(R² − (s − R)²)`` over ``0 ≤ s ≤ 2R`` (a half cylinder of radius ``R``).
* ``pothole``: ``−D`` over ``0 ≤ s ≤ L`` (a rectangular hole; the tyre bridges what the
  envelope does not reach).
* ``hump``: ``H (1 − cos 2π s/L) / 2`` over ``0 ≤ s ≤ L`` (a sinusoidal hump).

The wheels meet an event ``at`` metres after the front axle's position at ``t = 0``: the front
wheel at ``t = at/v``, a wheel ``x`` behind it ``x/v`` later.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .harmonic import HarmonicSeries
from .profile import OnBase, SampledProfile, SampledSignal

__all__ = ["EVENT_KINDS", "EventTrack", "RoadEvent", "event_shape"]

EVENT_KINDS = ("step", "half-round", "pothole", "hump")


@dataclass(frozen=True)
class RoadEvent:
    """One event: ``kind``, its start ``at`` [m], ``height`` [m] (a step's rise, a hump's or
    half-round's height — the radius —, a pothole's depth) and ``length`` [m] (a pothole's or
    hump's; a half-round's is ``2R``; unused for a step)."""

    kind: str
    at: float
    height: float
    length: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in EVENT_KINDS:
            raise InputError("road.events.kind", self.kind, ", ".join(EVENT_KINDS))
        if self.kind in ("pothole", "hump") and not self.length > 0:
            raise InputError("road.events.length", self.length, f"> 0 m for a {self.kind}")
        if self.kind in ("half-round", "pothole", "hump") and not self.height > 0:
            raise InputError("road.events.height", self.height, f"> 0 m for a {self.kind}")

    @property
    def extent(self) -> float:
        """Length of road the event covers [m] (0 for a step)."""
        return 2.0 * self.height if self.kind == "half-round" else self.length


def event_shape(e: RoadEvent, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``z(s)`` [m], its antiderivative ``Z(s) = ∫_0^s z`` [m²] and its slope ``z'(s)`` [-]
    at distances ``s`` [m] from the event's start (all 0 before it; a jump's slope is left
    out: an event without envelope is a discontinuity the tyre does not ride)."""
    s = np.asarray(s, dtype=float)
    z = np.zeros_like(s)
    Z = np.zeros_like(s)
    dz = np.zeros_like(s)
    H, L = e.height, e.length
    on = s >= 0
    if e.kind == "step":
        z[on] = H
        Z[on] = H * s[on]
        return z, Z, dz
    if e.kind == "pothole":
        inside = on & (s <= L)
        z[inside] = -H
        Z[on] = -H * np.minimum(s[on], L)
        return z, Z, dz
    if e.kind == "hump":
        w = 2.0 * np.pi / L
        sc = np.minimum(s[on], L)
        inside = on & (s <= L)
        z[inside] = 0.5 * H * (1.0 - np.cos(w * s[inside]))
        dz[inside] = 0.5 * H * w * np.sin(w * s[inside])
        Z[on] = 0.5 * H * (sc - np.sin(w * sc) / w)
        return z, Z, dz
    # half-round of radius R = H over [0, 2R]: with u = s − R, ∫ √(R² − u²) du
    R = H
    sc = np.clip(s[on], 0.0, 2.0 * R)
    u = sc - R
    root = np.sqrt(np.maximum(R * R - u * u, 0.0))
    inside = s[on] <= 2.0 * R
    z[on] = np.where(inside, root, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        dz[on] = np.where(inside & (root > 0), -u / np.where(root > 0, root, 1.0), 0.0)
    Z[on] = 0.5 * (u * root + R * R * np.arcsin(np.clip(u / R, -1.0, 1.0))) + 0.25 * np.pi * R * R
    return z, Z, dz


@dataclass(frozen=True, eq=False)
class EventTrack(OnBase):
    """A track of any road with events on it: ``u(t) = base(t) + Σ z̄_i(v (t − delay))``.

    As a :class:`HarmonicSeries` it is the base road's lines (:class:`OnBase`); its values are
    the base's plus the enveloped events'.
    """

    events: tuple[RoadEvent, ...] = ()
    envelope: float | None = 0.25
    speed: float = 1.0
    delay: float = 0.0

    @classmethod
    def on(
        cls,
        base: HarmonicSeries,
        events: tuple[RoadEvent, ...],
        *,
        speed: float,
        envelope: float | None,
    ) -> EventTrack:
        """``base`` with ``events``, ``envelope`` the moving-average length [m] (None: the
        shapes as they are)."""
        if envelope is not None and not (np.isfinite(envelope) and envelope > 0):
            raise InputError("road.envelope_length", envelope, "a length > 0 m")
        return cls(
            base.frequencies,
            base.amplitudes,
            base.phases,
            base=base,
            events=tuple(events),
            envelope=envelope,
            speed=float(speed),
        )

    def measured(self) -> SampledProfile | None:
        return self.base.measured() if isinstance(self.base, SampledSignal) else None

    def led(self, lead: float) -> EventTrack:
        if not isinstance(self.base, SampledSignal):
            return self
        return replace(self, base=self.base.led(lead))

    def delayed(self, tau: float) -> EventTrack:
        if tau == 0.0:
            return self
        b = self.base.delayed(tau)
        return replace(self, base=b, phases=b.phases, delay=self.delay + float(tau))

    def profile(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The events' enveloped height [m] and slope [-] at front-axle distances ``x`` [m]."""
        z = np.zeros_like(x)
        dz = np.zeros_like(x)
        b = self.envelope
        for e in self.events:
            if b is None:
                zi, _, di = event_shape(e, x - e.at)
                z += zi
                dz += di
                continue
            zp, Zp, _ = event_shape(e, x - e.at + 0.5 * b)
            zm, Zm, _ = event_shape(e, x - e.at - 0.5 * b)
            z += (Zp - Zm) / b
            dz += (zp - zm) / b
        return z, dz

    def transient(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The events' height [m] and its rate [m/s] at times ``t`` [s]."""
        z, dz = self.profile(self.speed * (t - self.delay))
        return z, self.speed * dz
