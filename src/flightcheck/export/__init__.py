"""Export: plans as files other tools fly."""
