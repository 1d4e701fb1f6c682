"""ridetherm — thermal loads of a car's damping elements under vertical vibration.

Reproduces and extends Demić's three-mass study (tyre, suspension, powertrain mount; ICE and
EM powertrains). The public API is re-exported here; see the README for a quick start.
"""

__version__ = "0.1.0"

# before anything imports numba: the compiled kernels' vector width (see ridetherm._vector)
from . import _vector  # noqa: F401, I001

from .chain import Chain as Chain
from .chain import DamperLaw as DamperLaw
from .chain import Element as Element
from .chain import SpringLaw as SpringLaw
from .errors import InputError as InputError
from .errors import RidethermError as RidethermError
from .errors import SimulationError as SimulationError
from .excitation import HarmonicSeries as HarmonicSeries
from .excitation import em_force as em_force
from .excitation import ice_force as ice_force
from .excitation import iso8608_road as iso8608_road
from .excitation import paper_road as paper_road
from .presets import TABLE3 as TABLE3
from .presets import paper_chain as paper_chain
from .scenario import Scenario as Scenario
from .scenario import build as build
from .scenario import dump_scenario as dump_scenario
from .scenario import load_scenario as load_scenario
from .scenario import paper_scenario as paper_scenario
from .simulate import BatchResult as BatchResult
from .simulate import Case as Case
from .simulate import Solver as Solver
from .simulate import simulate as simulate
from .study import Study as Study
from .study import paper_study as paper_study
from .study import run_scenarios as run_scenarios
