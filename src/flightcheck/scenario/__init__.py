"""Scenarios: the records (``model``), the strict TOML reader (``load``), the writer (``dump``)."""
