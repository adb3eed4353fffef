"""Exceptions raised by hybridplan.

Every error derives from :class:`HybridplanError` and from the builtin it refines, so callers can
catch either ``hybridplan.HybridplanError`` or the usual ``ValueError`` / ``RuntimeError``.
"""

from __future__ import annotations


class HybridplanError(Exception):
    """Base class of every exception raised by hybridplan."""


class InvalidInput(HybridplanError, ValueError):
    """An argument has the wrong shape, type, units or value.

    Messages name the argument, what was expected and what arrived.
    """


class NotSupportedYet(HybridplanError, NotImplementedError):
    """A documented option whose implementation has not landed yet."""


class PlanningFailed(HybridplanError, RuntimeError):
    """A stage could not produce a result (for example a singular boundary system)."""


class OutputFailed(HybridplanError, RuntimeError):
    """The outputs of a run could not be written (a full disk, a folder that went away); the
    files of an earlier run in the same folder are left as they were."""
