"""The edges: scenario files in (TOML, degrees allowed), results out (JSON, CSV, ROS layouts).

- :mod:`.reader`: checked reads of TOML values, errors that name the file and key.
- :mod:`.scenario`: :class:`Scenario`, :func:`load_scenario`, :func:`parse_scenario`.
- :mod:`.export`: ROS-style ``JointTrajectory`` dicts, CSV sample tables, the result as JSON.
"""

from .reader import ScenarioError
from .scenario import Scenario, load_scenario, parse_scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario"]
