"""Validation errors of demonstrations and their stores.

Each message names where the problem is: the file, the demo, the channel and the first
offending index, so that a user can find it in their data.
"""

from __future__ import annotations

from lfdkit.errors import LfdkitError


class DemoError(LfdkitError, ValueError):
    """A demonstration or demo file is invalid.

    Parameters
    ----------
    message : what is wrong.
    file, demo, channel, index : where, when known; included in ``str(err)``.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        demo: str | None = None,
        channel: str | None = None,
        index: int | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.demo = demo
        self.channel = channel
        self.index = index
        super().__init__(self._format())

    def _format(self) -> str:
        where = []
        if self.file is not None:
            where.append(f"file {self.file!r}")
        if self.demo is not None:
            where.append(f"demo {self.demo!r}")
        if self.channel is not None:
            where.append(f"channel {self.channel!r}")
        if self.index is not None:
            where.append(f"index {self.index}")
        return f"{', '.join(where)}: {self.message}" if where else self.message

    def located(self, **where: object) -> DemoError:
        """Return a copy with missing location fields filled in from ``where``."""
        fields = {k: getattr(self, k) for k in ("file", "demo", "channel", "index")}
        for key, value in where.items():
            if fields.get(key) is None:
                fields[key] = value
        return type(self)(self.message, **fields)


class NonFiniteError(DemoError):
    """A channel holds NaN or inf."""


class ShapeError(DemoError):
    """A channel has the wrong width or a length different from ``t``."""


class TimeError(DemoError):
    """Timestamps are missing, not finite or not strictly increasing."""


class QuaternionError(DemoError):
    """A quaternion is not of unit norm within the tolerance."""


class AnnotationError(DemoError):
    """An annotation or event is outside the demo, overlaps another, or names an unknown frame."""


class EmptyDemoError(DemoError):
    """A demonstration has no samples."""


class SchemaError(DemoError):
    """A file is of a newer schema, or not an lfdkit file at all."""
