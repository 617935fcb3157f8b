"""lfdkit: learning multi-step manipulation skills from unsegmented demonstrations.

The pipeline flows one way (see DESIGN.md): demonstrations (:mod:`lfdkit.data`) ->
task-space projection -> segmentation (:mod:`lfdkit.segment`) -> skill learning
(:mod:`lfdkit.primitives`, :mod:`lfdkit.structure`) -> execution (:mod:`lfdkit.execute`).
"""

from lfdkit._version import __version__
from lfdkit.errors import LfdkitError

__all__ = ["__version__", "LfdkitError"]
