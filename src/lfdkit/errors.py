"""The exception family users can cause.

Every error a user can provoke with their input derives from :class:`LfdkitError`; the CLI
prints its message without a traceback and exits with status 1.
"""


class LfdkitError(Exception):
    """Base class of every error caused by user input (files, parameters, commands)."""
