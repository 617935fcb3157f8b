"""The simulated tasks, one file each, found by name.

>>> from lfdkit.sim.tasks import TASKS
>>> sorted(TASKS)
['box_flip', 'box_stack', 'light_bulb', 'push', 'reach', 'table_leg']
"""

from __future__ import annotations

from lfdkit.errors import LfdkitError
from lfdkit.sim.tasks.base import Task
from lfdkit.sim.tasks.box_flip import BoxFlip
from lfdkit.sim.tasks.box_stack import BoxStack
from lfdkit.sim.tasks.light_bulb import LightBulb
from lfdkit.sim.tasks.push import Push
from lfdkit.sim.tasks.reach import Reach
from lfdkit.sim.tasks.table_leg import TableLeg

__all__ = ["TASKS", "Task", "UnknownTaskError", "make_task"]

TASKS: dict[str, type[Task]] = {c.name: c for c in (BoxFlip, BoxStack, LightBulb, Push, Reach,
                                                   TableLeg)}


class UnknownTaskError(LfdkitError, KeyError):
    """No task of that name."""

    def __str__(self) -> str:
        return str(self.args[0])


def make_task(name: str, **kwargs: float | str) -> Task:
    """A new task called ``name`` (``control_hz``, ``timestep`` as keyword arguments; a task's
    own options too, e.g. ``family="far"`` for ``table_leg``)."""
    try:
        cls = TASKS[name]
    except KeyError:
        raise UnknownTaskError(f"unknown task {name!r}; known: {sorted(TASKS)}") from None
    try:
        return cls(**kwargs)  # type: ignore[arg-type]
    except TypeError as err:
        raise LfdkitError(f"task {name!r} does not take the option(s) {sorted(kwargs)} "
                          f"({err})") from None
