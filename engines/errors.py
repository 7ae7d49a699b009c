"""Every error type of the library, on the lowest floor (imports nothing of the project).

A module raises these; a script turns an :class:`InputError` into one line on stderr and exit
status 2 (``engines.cli.run_script``).  Each type is also importable from the module that raises
it (``engines.encounter.StartError``, ``engines.hydrodynamics.OverlapError``, ...).
"""
from __future__ import annotations

__all__ = ["InputError", "OutputError", "MemoryLimitError", "StartError", "CampaignError", "AggregateError",
           "OverlapError", "StepError"]


class InputError(ValueError):
    """Bad command-line, table or file input, detected before any work has run."""


class OutputError(InputError):
    """An output cannot be written (a full disk, a read-only file system): one line and exit status 2,
    saying where the finished result is kept (a rescue file, the campaign's journal)."""


class MemoryLimitError(InputError):
    """A run would need more memory than the machine has available."""


class StartError(InputError):
    """An encounter would start with its bodies in contact or overlapping (an input error)."""


class CampaignError(RuntimeError):
    """A campaign cannot start or go on (bad inputs, foreign journal, locked journal, ...)."""


class AggregateError(ValueError):
    """Invalid aggregate geometry or file."""


class OverlapError(ValueError):
    """Two spheres overlap by more than the tolerated amount."""


class StepError(RuntimeError):
    """A time step cannot be taken stably (it would need dt below dt_min), or a state is not finite."""
