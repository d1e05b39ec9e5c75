"""The checks of a run: one module per family of checks, and ``check_run`` (``suite``)."""
