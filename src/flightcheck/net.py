"""Where flightcheck's servers listen: the loopback address, unless the user asks (``--bind``).

Every server — the local Dask cluster, the Rerun gRPC and web viewers — binds here by default, so
nothing is reachable from another machine unless a command's ``--bind ADDR`` says so.
"""

LOOPBACK = "127.0.0.1"
