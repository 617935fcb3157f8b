"""Demonstrations, their store, frames and task spaces.

>>> import numpy as np
>>> from lfdkit.data import Demonstration
>>> pose = np.tile([0.5, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0], (4, 1))
>>> demo = Demonstration.from_arrays([0.0, 0.01, 0.02, 0.03], {"ee_pose/right": pose}, task="reach")
>>> demo.arms, len(demo), round(demo.duration, 2)
(['right'], 4, 0.03)
"""

from lfdkit.data.demonstration import CHANNEL_WIDTHS, SOURCES, TRUTH, Demonstration
from lfdkit.data.demoset import DemoSet
from lfdkit.data.errors import (
    AnnotationError,
    DemoError,
    EmptyDemoError,
    NonFiniteError,
    QuaternionError,
    SchemaError,
    ShapeError,
    TimeError,
)
from lfdkit.data.frames import Frame
from lfdkit.data.importers import read_csv, read_robomimic, write_csv
from lfdkit.data.segment import Event, Segment
from lfdkit.data.store import SCHEMA, DemoStore, load, save
from lfdkit.data.taskspace import TaskSpaceData, project

__all__ = [
    "CHANNEL_WIDTHS", "SCHEMA", "SOURCES", "TRUTH", "AnnotationError", "DemoError", "DemoSet",
    "DemoStore", "Demonstration", "EmptyDemoError", "Event", "Frame", "NonFiniteError",
    "QuaternionError", "SchemaError", "Segment", "ShapeError", "TaskSpaceData", "TimeError",
    "load", "project", "read_csv", "read_robomimic", "save", "write_csv",
]
