"""Many runs: the Dask engine, flight summaries, regression suites and parameter sweeps."""
