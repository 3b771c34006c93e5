"""Motion data: skeleton and FK, rotations, humanoid roles, BVH and ASF/AMC files, resampling.

World frame z up, metres, right-handed; file axes are converted once at load (see ``bvh``).
"""

from adapter.motion.bvh import iter_bvh, read_bvh, write_bvh
from adapter.motion.roles import Roles, roles_for
from adapter.motion.skeleton import Frame, Motion, Skeleton, fk

__all__ = ["Frame", "Motion", "Roles", "Skeleton", "fk", "iter_bvh", "read_bvh", "roles_for",
           "write_bvh"]
