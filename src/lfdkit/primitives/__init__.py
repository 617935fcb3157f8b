"""Movement primitives: DMPs (joint, quaternion, Cartesian) and the attractor MP.

Every primitive fits on a demonstration's own timestamps, rolls out one sample per requested time,
steps in closed loop, and serialises to a dict of numbers and arrays (:meth:`to_dict` /
:meth:`from_dict`, never pickle).
"""

from lfdkit.primitives.attractor import AttractorCommand, AttractorMP
from lfdkit.primitives.cartesian import CartesianDMP
from lfdkit.primitives.dmp import DMP
from lfdkit.primitives.quaternion import QuaternionDMP

__all__ = ["DMP", "AttractorCommand", "AttractorMP", "CartesianDMP", "QuaternionDMP"]
