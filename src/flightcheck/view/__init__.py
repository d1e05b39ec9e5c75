"""Review: the run as a Rerun recording (layout, annotations, screenshots) and the plan figure."""
