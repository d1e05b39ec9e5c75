"""flightcheck: plan UAV trajectories around SAM sites, fly them in JSBSim, check every run.

The pure core (scenario, geometry, threat, planner, mission, plan, trace, checks) imports no
jsbsim, mcap or rerun; the edges (flight, runlog, rerun_view, batch, cli) do the I/O.
"""

__version__ = "0.1.0"
