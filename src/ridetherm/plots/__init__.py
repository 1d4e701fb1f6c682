"""Figure functions: they take results and an optional axis and return the figure.

They never call ``show()`` or write files; the CLI and the report save what they return.
"""

from .time import plot_power as plot_power
from .time import plot_power_all as plot_power_all
