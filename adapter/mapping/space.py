"""Environment mappings of a space pair (paper Sec. 4): F_P for the floor, F_O per object.

``SpaceMapping.from_pair(pair)`` fits, once and offline, a 2-D floor map from the pair's
``cp.floor.*`` control points (heights ignored, query height kept) and a 3-D map per paired object
from its ``cp.NAME.*`` points. Method "tps" is the paper's; "affine" is the least-squares affine
warp of Jo et al. 2015 (the paper's Fig. 13 baseline); "naive" copies the user's positions.

The point maps themselves live in ``adapter.mapping.tps`` and are re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from adapter.errors import MappingError
from adapter.mapping.diagnostics import PairDiagnostics, RoundtripReport, diagnose, roundtrip_report
from adapter.mapping.tps import KERNELS, AffineMap, IdentityMap, Kernel, Mapping, TPSMap

__all__ = [
    "METHODS", "AffineMap", "IdentityMap", "Mapping", "MappingConfig", "SpaceMapping", "TPSMap",
    "make_map",
]

Method = Literal["tps", "affine", "naive"]
METHODS: tuple[str, ...] = ("tps", "affine", "naive")
FLOOR = "floor"


@dataclass(frozen=True)
class MappingConfig:
    """How the environment mappings are fitted (paper Sec. 4).

    ``method``: "tps" (paper), "affine" (Jo et al. 2015, Sec. 9.4 / Fig. 13), "naive" (identity).
    ``alpha``: TPS smoothing; 0 gives the interpolating spline the paper uses (Sec. 4, after Eq. 1).
    ``kernel``: "r2logr" is the paper's phi(r) = r^2 ln r; "r" the 3-D biharmonic (our option).
    ``floor_kernel``: kernel of the 2-D floor map (r^2 ln r is the 2-D biharmonic, the paper's).
    """

    method: Method = "tps"
    alpha: float = 0.0
    kernel: Kernel = "r2logr"
    floor_kernel: Kernel = "r2logr"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise MappingError(f"mapping method {self.method!r} unknown, expected one of {METHODS}")
        for k in (self.kernel, self.floor_kernel):
            if k not in KERNELS:
                raise MappingError(f"TPS kernel {k!r} unknown, expected one of {KERNELS}")
        if not (np.isfinite(self.alpha) and self.alpha >= 0):
            raise MappingError(f"TPS smoothing alpha must be >= 0, got {self.alpha}")


def make_map(
    source: npt.ArrayLike,
    target: npt.ArrayLike,
    dim: int,
    config: MappingConfig = MappingConfig(),
    name: str = "",
) -> Mapping:
    """One map from source to target control points with the configured method."""
    if config.method == "tps":
        kernel = config.floor_kernel if dim == 2 else config.kernel
        return TPSMap(source, target, dim=dim, alpha=config.alpha, kernel=kernel, name=name)
    if config.method == "affine":
        return AffineMap(source, target, dim=dim, name=name)
    return IdentityMap(dim=dim, name=name, n_control=len(np.asarray(source)))


@dataclass(frozen=True, eq=False)
class SpaceMapping:
    """The floor map F_P (2-D, height kept) and one 3-D map F_O per paired object.

    ``inverse`` says the maps go remote -> local (fitted to the swapped control points).
    """

    floor: Mapping
    objects: dict[str, Mapping]
    method: str = "tps"
    inverse: bool = False
    config: MappingConfig = MappingConfig()

    @classmethod
    def from_control_points(
        cls,
        floor: tuple[npt.ArrayLike, npt.ArrayLike],
        objects: MappingABC[str, tuple[npt.ArrayLike, npt.ArrayLike]],
        method: Method = "tps",
        inverse: bool = False,
        config: MappingConfig | None = None,
    ) -> SpaceMapping:
        """Fit from (S, T) arrays: ``floor`` and ``objects[name]``, each local -> remote."""
        cfg = config or MappingConfig(method=method)

        def fit(key: str, st: tuple[npt.ArrayLike, npt.ArrayLike], dim: int) -> Mapping:
            S, T = st
            if inverse:
                S, T = T, S
            return make_map(S, T, dim, cfg, name=key)

        return cls(
            floor=fit(FLOOR, floor, 2),
            objects={name: fit(name, st, 3) for name, st in objects.items()},
            method=cfg.method,
            inverse=inverse,
            config=cfg,
        )

    @classmethod
    def from_pair(
        cls,
        pair: Any,
        method: Method = "tps",
        inverse: bool = False,
        config: MappingConfig | None = None,
    ) -> SpaceMapping:
        """Fit F_P and every F_O of a ``mjcf_scenes`` SpacePair (local -> remote, or inverse)."""
        name = getattr(pair, "name", "?")
        try:
            return cls.from_control_points(
                pair.control_point_pairs(FLOOR),
                {o: pair.control_point_pairs(o) for o in pair.object_names},
                method=method,
                inverse=inverse,
                config=config,
            )
        except MappingError as e:
            raise MappingError(f"pair '{name}': {e}") from None

    def map_floor(self, P: npt.ArrayLike) -> np.ndarray:
        """F_P of points (M, 3): xy warped, height kept."""
        return self.floor.map(P)

    def map_object(self, name: str, P: npt.ArrayLike) -> np.ndarray:
        """F_O of object ``name`` applied to points (M, 3)."""
        try:
            m = self.objects[name]
        except KeyError:
            raise MappingError(
                f"no mapping for object '{name}' (mapped: {sorted(self.objects)})"
            ) from None
        return m.map(P)

    def roundtrip_report(self, pair: Any, grid: float = 0.1, margin: float = 0.3
                         ) -> RoundtripReport:
        """How far F^-1(F(p)) is from p over the room and around each object (max/mean m).

        F^-1 is fitted with the same method to the swapped control points of ``pair``.
        """
        inv = SpaceMapping.from_pair(pair, inverse=not self.inverse, config=self.config)
        return roundtrip_report(self, inv, pair, grid=grid, margin=margin)

    def diagnose(self, pair: Any, grid: float = 0.05, margin: float = 0.3) -> PairDiagnostics:
        """det J over the room and each object's neighbourhood (see adapter.mapping.diagnostics)."""
        return diagnose(self, pair, grid=grid, margin=margin)
