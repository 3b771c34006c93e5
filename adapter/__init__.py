"""avatar-adapt: online avatar motion adaptation (Choi et al.), pure numpy/scipy.

No MuJoCo import here: the per-frame method runs on plain arrays.
"""

from .errors import AdapterError, BVHError, MappingError, MotionError, RolesError
from .skeleton import Frame, Motion, Skeleton, fk

__all__ = ["AdapterError", "BVHError", "MappingError", "MotionError", "RolesError",
           "Frame", "Motion", "Skeleton", "fk"]
