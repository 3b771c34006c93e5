"""Environment mappings (paper Sec. 4): point maps (``tps``), the space pair (``space``), diagnostics."""

from adapter.mapping.space import AffineMap, IdentityMap, SpaceMapping, TPSMap

__all__ = ["AffineMap", "IdentityMap", "SpaceMapping", "TPSMap"]
