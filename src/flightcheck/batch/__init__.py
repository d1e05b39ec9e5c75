"""Many runs: the Dask engine, flight summaries, regression suites and parameter sweeps."""

DEFAULT_TIMEOUT_S = 900.0  # per-run wall-clock limit; a c172x flight runs ≥ 150× real time
