"""Simulation: a MuJoCo arm with a wrist F/T sensor, hybrid force/position control, tasks and a
scripted teacher.

>>> from lfdkit.sim import make_task
>>> task = make_task("reach")
>>> obs = task.reset(seed=0)
>>> sorted(obs.channels())[:3]
['ee_pose/right', 'gripper/right', 'joints']
>>> task.success()
False
"""

from lfdkit.sim.tasks import TASKS, Task, UnknownTaskError, make_task
from lfdkit.sim.teacher import Style, Teacher, teach
from lfdkit.sim.types import Command, CommandError, Observation

__all__ = ["TASKS", "Command", "CommandError", "Observation", "Style", "Task", "Teacher",
           "UnknownTaskError", "make_task", "teach"]
