"""flightcheck: plan UAV trajectories around SAM sites, fly them in JSBSim, check every run.

The package is a pipeline of stages, one subpackage each (``scenario``, ``planning``, ``checks``,
``flight``, ``log``, ``view``, ``export``, ``batch``, ``cli``) over shared records at the top
(``geometry``, ``plan``, ``trace``, ``frame``, ``airframe``, ``verdict``, ``palette``,
``errors``). Which stage may import which, and which form the pure core, is the import-linter
contract in ``pyproject.toml``; docs/architecture.md explains it.
"""

__version__ = "0.1.0"
