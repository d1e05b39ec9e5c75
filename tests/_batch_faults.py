"""Test-only task functions for the batch engine: each misbehaves in one way (see test_batch.py).

They run in a worker's run process, which imports this module by name: the tests put this folder
on ``PYTHONPATH`` before the cluster starts.
"""

from __future__ import annotations

import os
import signal
import time


def square(x: float) -> float:
    return x * x


def hang(seconds: float) -> None:
    time.sleep(seconds)


def segfault(_: object) -> None:
    os.kill(os.getpid(), signal.SIGSEGV)


def fail(message: str) -> None:
    raise ValueError(message)


def kill_worker(_: object) -> None:
    """Take the Dask worker process (the run process's parent) down with SIGKILL."""
    os.kill(os.getppid(), signal.SIGKILL)
    time.sleep(30)
