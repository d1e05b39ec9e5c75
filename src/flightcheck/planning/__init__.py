"""Planning: the tangent-graph planner of one field, assignment and rendezvous timing."""
