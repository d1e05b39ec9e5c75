"""The run log: its format (``schema``), the MCAP writer and reader, and the linear scan."""
