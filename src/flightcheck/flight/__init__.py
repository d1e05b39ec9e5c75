"""Flight: one JSBSim fixed-wing per vehicle under the autopilot, and the fleet of them."""
