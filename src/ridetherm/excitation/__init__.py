"""Excitation signals: road profile ``q0(t)`` and powertrain force ``F_in(t)``."""

from .harmonic import HarmonicSeries as HarmonicSeries
from .powertrain import em_force as em_force
from .powertrain import ice_force as ice_force
from .powertrain import rpm_to_rad_s as rpm_to_rad_s
from .road import ISO8608_GD0 as ISO8608_GD0
from .road import iso8608_psd as iso8608_psd
from .road import iso8608_road as iso8608_road
from .road import paper_road as paper_road
from .road import random_phases as random_phases
from .road import road_frequencies as road_frequencies
