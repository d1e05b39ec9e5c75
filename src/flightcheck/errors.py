"""The errors that mean "bad input or infeasible" (exit code 2): one line, no traceback.

Every such error subclasses ``InputError``; ``str(err)`` is the line printed after ``error: ``.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input (a scenario, an airframe card, a log, a command line) or an infeasible mission."""


class InfeasibleError(InputError):
    """The mission cannot be planned (no path, out of range, rendezvous impossible)."""


class UsageError(InputError):
    """Bad command-line input that is not a scenario problem."""
