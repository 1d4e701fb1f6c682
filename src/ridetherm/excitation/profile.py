"""Roads given as sampled elevation against distance: a measured profile, an exported road.

A wheel on the profile at speed ``v`` sees ``u(t) = z(x0 + v (t − τ))`` (``τ`` its delay
behind the front axle) and ``u̇ = v z'(·)``. Between the samples ``z`` is the quintic
interpolating spline (``scipy.interpolate.make_interp_spline``, ``k = 5``): the kernel's RK4
takes the road at its stages ``t, t + h/2, t + h`` from the same C⁴ function, value and rate
its exact derivative, so the integrated work of the road ``∫ −F u̇ dt`` is that of one smooth
input and the energy balance still closes at the method's order 4 (a cubic spline, C², has
a rate that is only C¹: a step holding a knot then errs at ``O(h³)`` and the balance drops
to order 3).

>>> import numpy as np
>>> p = SampledProfile.of(np.arange(0.0, 10.0, 0.1), np.zeros(100), speed=10.0)
>>> p.end_time
0.99
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import InputError
from .harmonic import HarmonicSeries
from .harmonic import sample as sample_harmonics

__all__ = [
    "RATE_TAIL",
    "SPLINE_DEGREE",
    "OnBase",
    "SampledProfile",
    "SampledSignal",
    "moving_average",
    "prepared",
    "sample_signals",
]

#: Degree of the interpolating spline: 5 (C⁴), the lowest whose rate is smooth enough for
#: RK4's order 4 when knots fall inside steps (see the module's text).
SPLINE_DEGREE = 5
#: Share of a profile's rate variance allowed above its :attr:`SampledProfile.f_max`
#: (assumption: a thousandth — the DFT of a record that does not repeat leaks about 1e-4 of
#: an exported ISO road's rate up to the spatial Nyquist frequency, which is not road).
RATE_TAIL = 1e-3
#: Most lines of a profile's spectrum as lines (:attr:`SampledProfile.frequencies`).
_MAX_LINES = 2048


def moving_average(z: np.ndarray, dx: float, length: float) -> np.ndarray:
    """Centred moving average of ``length`` [m] of a profile at spacing ``dx`` [m]: the tyre's
    envelope as in IRI (ASTM E1926, 250 mm). Near the ends the window shrinks to what lies
    on the profile."""
    k = max(1, round(length / dx))
    if k <= 1:
        return np.asarray(z, dtype=float)
    c = np.concatenate([[0.0], np.cumsum(z)])
    i = np.arange(z.size)
    lo = np.clip(i - k // 2, 0, z.size)
    hi = np.clip(lo + k, 0, z.size)
    return (c[hi] - c[lo]) / (hi - lo)


def prepared(x: np.ndarray, z: np.ndarray, detrend: str, envelope: float | None) -> np.ndarray:
    """A measured track made a road input: its trend removed (``"none"``, ``"mean"`` or
    ``"linear"``, the least-squares line of z against x) and, with ``envelope`` [m], the tyre's
    envelope as a moving average of that length (:func:`moving_average`; the profile's mean
    spacing)."""
    z = np.asarray(z, dtype=float)
    if detrend == "mean":
        z = z - z.mean()
    elif detrend == "linear":
        z = z - np.polyval(np.polyfit(x, z, 1), x)
    elif detrend != "none":
        raise InputError("road.detrend", detrend, "'none', 'mean' or 'linear'")
    if envelope is not None:
        z = moving_average(z, (x[-1] - x[0]) / (x.size - 1), envelope)
    return z


@dataclass(frozen=True, eq=False)
class SampledSignal(HarmonicSeries):
    """A road input the kernel is fed as samples (values and rates at RK4's stages), not
    synthesised from its lines: its lines (``frequencies``, ``amplitudes``, ``phases``) are
    only its spectrum, for what reads a road's spectrum (the stability pre-check). Subclasses
    give ``__call__`` and ``sample``."""

    def same_as(self, other: object) -> bool:
        """The same input (for a batch: sampled once for all runs that share it)."""
        return other is self

    def sample(
        self, t0: float, h: float, n: int, *, first: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def measured(self) -> SampledProfile | None:
        """The sampled profile this input runs on, if any (whose end bounds the run)."""
        return None

    def led(self, lead: float) -> SampledSignal:
        """This input with the rearmost wheel ``lead`` [m] behind the front axle starting on
        the first point of a sampled profile (unchanged for others)."""
        return self


@dataclass(frozen=True, eq=False)
class OnBase(SampledSignal):
    """An input of a ``base`` input plus a transient on top of it (subclasses give
    :meth:`transient`): ``u(t) = base(t) + transient(t)``, the base sampled as it is fed alone.

    As a :class:`HarmonicSeries` it is its base's lines (a transient is not part of the
    spectrum the stability pre-check linearises on).
    """

    base: Any = None  # HarmonicSeries (or a sampled profile)

    def transient(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The transient's value and rate at times ``t`` [s]."""
        raise NotImplementedError

    def __call__(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        u, du = self.transient(np.atleast_1d(t))
        b, db = self.base(t)
        return b + u.reshape(t.shape), db + du.reshape(t.shape)

    def sample(
        self, t0: float, h: float, n: int, *, first: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Value and rate at ``t_j = t0 + j h`` (``(first + j) h`` with ``first``)."""
        j = np.arange(n, dtype=float)
        t = t0 + j * h if first is None else (first + j) * h
        base = sample_signals([self.base], t0, h, n, first=first)[0]
        u, du = self.transient(t)
        return base[0] + u, base[1] + du


@dataclass(frozen=True, eq=False)
class SampledProfile(SampledSignal):
    """The elevation ``z(x)`` [m] of one track sampled at distances ``x`` [m], driven at
    ``speed`` [m/s]: ``u(t) = z(x0 + v (t − delay))``.

    Build with :meth:`of`. As a :class:`HarmonicSeries` it is the profile's spectrum as at
    most 2048 lines (``frequencies``, ``amplitudes``, ``phases``: the DFT of the profile over
    its length, power summed in log-spaced bands where there are more) — what the stability
    pre-check's linearisation and the figures' band read, as they read any road's lines; its
    values (:meth:`__call__`, :meth:`sample`) and what the kernel is fed are the profile
    itself.
    """

    spline: Any = None  # z(x), a scipy.interpolate.PPoly
    rate_spline: Any = None  # its derivative
    x_start: float = 0.0
    x_end: float = 0.0
    speed: float = 1.0
    x0: float = 0.0
    delay: float = 0.0

    @classmethod
    def of(
        cls, x: np.ndarray, z: np.ndarray, *, speed: float, x0: float | None = None
    ) -> SampledProfile:
        """The profile of samples ``z`` [m] at strictly increasing distances ``x`` [m]."""
        from scipy.interpolate import PPoly, make_interp_spline

        x = np.asarray(x, dtype=float)
        z = np.asarray(z, dtype=float)
        if x.ndim != 1 or x.shape != z.shape or x.size < SPLINE_DEGREE + 1:
            raise InputError(
                "road profile",
                f"{x.size} distances and {z.size} elevations",
                f"as many of each, at least {SPLINE_DEGREE + 1}",
            )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
            raise InputError("road profile", "a missing or non-finite value", "finite numbers")
        step = np.diff(x)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0])
            raise InputError(
                f"road profile distance at {x[i + 1]:g} m",
                f"after {x[i]:g} m",
                "strictly increasing distances",
            )
        if not (np.isfinite(speed) and speed > 0):
            raise InputError("road.speed", speed, "a finite speed > 0 m/s")
        # as piecewise polynomials: the same function, evaluated 6× faster than the B-spline
        bspline = make_interp_spline(x, z, k=SPLINE_DEGREE)
        # (scipy's stubs name only the tck tuple; its docs and code take a BSpline too)
        spline = PPoly.from_spline(bspline)  # type: ignore[arg-type]
        f, a, ph = _lines(x, z, speed)
        return cls(
            f,
            a,
            ph,
            spline=spline,
            rate_spline=spline.derivative(),
            x_start=float(x[0]),
            x_end=float(x[-1]),
            speed=float(speed),
            x0=float(x[0] if x0 is None else x0),
        )

    def measured(self) -> SampledProfile:
        return self

    def led(self, lead: float) -> SampledProfile:
        return replace(self, x0=self.x_start + lead)

    @property
    def start_time(self) -> float:
        """Earliest time [s] at which the wheel is on the profile."""
        return (self.x_start - self.x0) / self.speed + self.delay

    @property
    def end_time(self) -> float:
        """Time [s] at which the wheel leaves the profile's end."""
        return (self.x_end - self.x0) / self.speed + self.delay

    @property
    def f_max(self) -> float:
        """Highest frequency [Hz] the road's rate has power at: the line below which all but
        :data:`RATE_TAIL` of the rate variance ``Σ (a ω)²/2`` of its lines lies (a measured
        profile's lines reach its spatial Nyquist frequency with amplitudes of noise)."""
        p = np.cumsum((self.amplitudes * self.frequencies) ** 2)
        if p.size == 0 or p[-1] == 0:
            return 0.0
        return float(self.frequencies[min(p.size - 1, np.searchsorted(p, (1 - RATE_TAIL) * p[-1]))])

    def delayed(self, tau: float) -> SampledProfile:
        """The input ``u(t − τ)``: the same profile, the wheel ``v τ`` further behind (its
        lines' phases shifted alike)."""
        if tau == 0.0:
            return self
        shifted = self.phases - 2.0 * np.pi * self.frequencies * float(tau)
        return replace(self, delay=self.delay + float(tau), phases=shifted)

    def same_as(self, other: object) -> bool:
        """The same profile under the same wheel (one spline, one position)."""
        return (
            isinstance(other, SampledProfile)
            and other.spline is self.spline
            and other.x0 == self.x0
            and other.delay == self.delay
            and other.speed == self.speed
        )

    def __call__(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Value [m] and rate [m/s] at times ``t`` [s]."""
        x = self.x0 + self.speed * (np.asarray(t, dtype=float) - self.delay)
        return self.spline(x), self.speed * self.rate_spline(x)

    def sample(
        self, t0: float, h: float, n: int, *, first: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Value and rate at ``t_j = t0 + j h``, ``j = 0 … n − 1``; with ``first`` (the first
        sample's place on the grid ``t = j h``, ``t0 = first · h``) at ``(first + j) h``, so a
        window of a record has the record's values to the last bit."""
        j = np.arange(n, dtype=float)
        return self(t0 + j * h if first is None else (first + j) * h)


def _lines(x: np.ndarray, z: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The profile as lines ``Σ a sin(2π f t + φ)``: its DFT over its length (resampled to
    equal spacing), power summed into log-spaced bands where there are more than
    :data:`_MAX_LINES` lines (each band at its power-weighted frequency)."""
    n = x.size
    dx = (x[-1] - x[0]) / (n - 1)
    zu = np.interp(x[0] + dx * np.arange(n), x, z)
    # less the line through its ends, so that the record wraps without a jump (whose leakage
    # would spread a rate over every line); then about its mean
    zu = zu - np.linspace(zu[0], zu[-1], n)
    zu = zu - zu.mean()
    Z = np.fft.rfft(zu)[1:]
    a = 2.0 * np.abs(Z) / n
    f = np.arange(1, Z.size + 1) * speed / (n * dx)
    ph = np.angle(Z) + 0.5 * np.pi  # a cos(θ) = a sin(θ + π/2)
    if f.size > _MAX_LINES:
        edges = np.geomspace(f[0], f[-1] * (1 + 1e-12), _MAX_LINES + 1)
        band = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, _MAX_LINES - 1)
        p = np.bincount(band, a**2, _MAX_LINES)
        fw = np.bincount(band, a**2 * f, _MAX_LINES)
        used, first = np.unique(band, return_index=True)
        f_band = np.array([f[first[j]] for j in range(used.size)])
        f = np.where(p[used] > 0, fw[used] / np.where(p[used] > 0, p[used], 1.0), f_band)
        a, ph = np.sqrt(p[used]), ph[first]
    return f, a, ph


def sample_signals(
    series: list[HarmonicSeries], t0: float, h: float, n: int, *, first: int | None = None
) -> np.ndarray:
    """Value and rate of several signals at ``t_j = t0 + j h``, shape (len(series), 2, n):
    harmonic sums through :func:`ridetherm.excitation.harmonic.sample` (each alone, so its
    samples do not depend on the others), sampled profiles through their spline."""
    out = np.zeros((len(series), 2, n))
    harm = [i for i, s in enumerate(series) if not isinstance(s, SampledSignal)]
    if harm:
        out[harm] = sample_harmonics([series[i] for i in harm], t0, h, n, first=first)
    for i, s in enumerate(series):
        if isinstance(s, SampledSignal):
            out[i, 0], out[i, 1] = s.sample(t0, h, n, first=first)
    return out
