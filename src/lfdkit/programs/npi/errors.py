"""Errors of the NPI interpreter and of NPI model files."""

from __future__ import annotations

from lfdkit.errors import LfdkitError


class NPIError(LfdkitError):
    """Base class of every NPI error a user can cause."""


class DepthLimitError(NPIError):
    """A program called sub-programs deeper than the interpreter's depth limit."""


class StepLimitError(NPIError):
    """A run took more NPI steps than the interpreter allows (a learned loop that never ends)."""


class ModelFileError(NPIError):
    """A model folder is missing a file or holds one of the wrong shape or schema."""
