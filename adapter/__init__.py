"""avatar-adapt: online avatar motion adaptation (Choi et al.), pure numpy/scipy (+ numba).

No MuJoCo import here: the per-frame method runs on plain arrays. The public API:

- data model: :class:`Skeleton`, :class:`Motion`, :class:`Frame`, :func:`fk`
- files: :func:`read_bvh`, :func:`iter_bvh`, :func:`write_bvh`, :func:`read_asf_amc`
- roles: :class:`Roles`, :func:`roles_for`
- mappings (Sec. 4): :class:`TPSMap`, :class:`AffineMap`, :class:`IdentityMap`,
  :class:`SpaceMapping`
- the method (Sec. 5-8): :class:`AdapterConfig`, :class:`Adapter`, :class:`AvatarFrame`
"""
# numba's cache folder is set before the kernel modules are imported:
# ruff: noqa: E402

from adapter.numba_cache import configure as _configure_numba_cache

_configure_numba_cache()  # before any kernel module: numba's cache keyed by the package source

from adapter.adapter import Adapter, AvatarFrame
from adapter.config import AdapterConfig
from adapter.errors import (
    AdapterError,
    ASFError,
    BVHError,
    ConfigError,
    MappingError,
    MotionError,
    RolesError,
)
from adapter.mapping.space import AffineMap, IdentityMap, SpaceMapping, TPSMap
from adapter.motion.asf import read_asf_amc
from adapter.motion.bvh import iter_bvh, read_bvh, write_bvh
from adapter.motion.roles import Roles, roles_for
from adapter.motion.skeleton import Frame, Motion, Skeleton, fk

__all__ = [
    "ASFError", "AdapterError", "BVHError", "ConfigError", "MappingError", "MotionError",
    "RolesError", "Adapter", "AdapterConfig", "AvatarFrame", "AffineMap", "IdentityMap",
    "SpaceMapping", "TPSMap", "Frame", "Motion", "Skeleton", "fk", "Roles", "roles_for",
    "read_asf_amc", "iter_bvh", "read_bvh", "write_bvh",
]
