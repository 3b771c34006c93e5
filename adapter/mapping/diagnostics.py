"""Bijectivity diagnostics of environment mappings (paper Sec. 4 assumes F is bijective).

The paper never checks the assumption. A fold-over (det J <= 0 somewhere) silently sends two
local places to one remote place and turns walking directions inside out, so we sample the
domain of each map on a grid and report det J:

- floor map F_P: the local room polygon, at height 0;
- object map F_O: the object's axis-aligned box grown by a margin (default 0.3 m, roughly the
  reach of a hand or foot near the object).

Round trips F^-1(F(p)) - p (F^-1 fitted to the swapped control points) measure how far the
forward and inverse maps are from being each other's inverse away from the control points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from adapter.errors import MappingError
from adapter.mapping.tps import Mapping
from mjcf_scenes.geometry import points_in_polygon, polygon_signed_distance

if TYPE_CHECKING:
    from adapter.mapping.space import SpaceMapping

CHUNK = 4096  # samples per vectorised batch: bounds the (M, N, 3) temporaries
WALL_TOL = 0.01  # m: a mapped room sample this far beyond the target room's walls is outside


def grid_in_polygon(polygon: npt.ArrayLike, step: float) -> np.ndarray:
    """Grid points (M, 2) with spacing ``step`` (m) inside a simple polygon (K, 2) (even-odd rule).

    The grid is centred in the polygon's bounding box so that thin rooms still get samples.
    """
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] < 2 or len(poly) < 3:
        raise MappingError(f"room polygon has shape {poly.shape}, expected (K >= 3, 2)")
    if not step > 0:
        raise MappingError(f"grid step must be > 0 m, got {step}")
    poly = poly[:, :2]
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    axes = [_axis(lo[k], hi[k], step) for k in range(2)]
    X, Y = np.meshgrid(*axes, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    return pts[points_in_polygon(pts, poly)]


def grid_in_box(lo: npt.ArrayLike, hi: npt.ArrayLike, step: float) -> np.ndarray:
    """Grid points (M, 3) with spacing ``step`` (m) filling the box [lo, hi]."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if not step > 0:
        raise MappingError(f"grid step must be > 0 m, got {step}")
    axes = [_axis(lo[k], hi[k], step) for k in range(3)]
    G = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in G])


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    start = 0.5 * (lo + hi) - 0.5 * (n - 1) * step
    return start + step * np.arange(n)


def object_samples(aabb: Any, margin: float, step: float) -> np.ndarray:
    """Grid over an object's neighbourhood: its aabb ((2, 3) lo/hi) grown by ``margin`` (m)."""
    box = np.asarray(aabb, dtype=float).reshape(2, 3)
    lo, hi = box[0] - margin, box[1] + margin
    lo[2] = max(lo[2], box[0, 2])  # nothing to map below the floor the object stands on
    return grid_in_box(lo, hi, step)


def floor_samples(room: npt.ArrayLike, step: float) -> np.ndarray:
    """Grid (M, 3) over the room polygon at height 0."""
    xy = grid_in_polygon(room, step)
    return np.column_stack([xy, np.zeros(len(xy))])


def domain_scene(mapping: SpaceMapping, pair: Any) -> Any:
    """The scene a SpaceMapping maps from: local, or remote when it is an inverse mapping."""
    return pair.remote if mapping.inverse else pair.local


@dataclass(frozen=True)
class JacobianReport:
    """det J of one map sampled over its domain.

    ``min_det``/``max_det``: extremes of det J (1 = volume preserved; for the floor map the 2-D
    area ratio); ``foldover_fraction``: share of samples with det J <= 0; ``worst``: the sample
    (x, y, z) m where det J is smallest; ``condition``: 2-norm condition number of the fitted
    linear system (TPS Eq. 1 or the affine design matrix).
    """

    key: str
    n_control: int
    n_samples: int
    min_det: float
    max_det: float
    foldover_fraction: float
    worst: tuple[float, float, float]
    condition: float

    @property
    def foldover(self) -> bool:
        return self.foldover_fraction > 0.0


def jacobian_report(mapping: Mapping, samples: npt.ArrayLike, key: str) -> JacobianReport:
    """Evaluate det J of ``mapping`` at every sample (M, 3), in chunks."""
    P = np.asarray(samples, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0:
        raise MappingError(f"'{key}': no samples to check (shape {P.shape})")
    dets = np.concatenate(
        [np.linalg.det(mapping.jacobian(P[i : i + CHUNK])) for i in range(0, len(P), CHUNK)]
    )
    k = int(np.argmin(dets))
    return JacobianReport(
        key=key,
        n_control=int(getattr(mapping, "n_control", 0)),
        n_samples=len(P),
        min_det=float(dets[k]),
        max_det=float(dets.max()),
        foldover_fraction=float(np.mean(dets <= 0.0)),
        worst=(float(P[k, 0]), float(P[k, 1]), float(P[k, 2])),
        condition=float(getattr(mapping, "condition", 1.0)),
    )


@dataclass(frozen=True)
class RoundtripError:
    """|F^-1(F(p)) - p| over the samples of one map: max and mean in metres."""

    key: str
    max_m: float
    mean_m: float


def roundtrip_error(forward: Mapping, inverse: Mapping, samples: npt.ArrayLike,
                    key: str) -> RoundtripError:
    """Round-trip error of one map over samples (M, 3)."""
    P = np.asarray(samples, dtype=float)
    err = np.linalg.norm(inverse.map(forward.map(P)) - P, axis=-1)
    return RoundtripError(key, float(err.max()), float(err.mean()))


@dataclass(frozen=True)
class RoundtripReport:
    """Round-trip errors of the floor map and of every object map of a pair."""

    floor: RoundtripError
    objects: dict[str, RoundtripError]

    @property
    def max_m(self) -> float:
        return max([self.floor.max_m] + [o.max_m for o in self.objects.values()])


def roundtrip_report(forward: SpaceMapping, inverse: SpaceMapping, pair: Any,
                     grid: float = 0.1, margin: float = 0.3) -> RoundtripReport:
    """F^-1(F(p)) vs p over the forward map's domain: its room (floor) and objects' surroundings."""
    scene = domain_scene(forward, pair)
    floor = roundtrip_error(forward.floor, inverse.floor, floor_samples(scene.room, grid), "floor")
    objects = {
        name: roundtrip_error(m, inverse.objects[name],
                              object_samples(scene.objects[name].aabb, margin, grid), name)
        for name, m in forward.objects.items()
    }
    return RoundtripReport(floor, objects)


@dataclass(frozen=True)
class PairDiagnostics:
    """Bijectivity report of a SpaceMapping over a pair's local room and objects.

    ``floor_outside_fraction``: share of room samples that F_P sends more than ``WALL_TOL`` beyond
    the target room's walls, ``floor_outside_max_m`` how far (m) the worst one lands outside.
    """

    method: str
    grid: float
    margin: float
    floor: JacobianReport
    objects: dict[str, JacobianReport]
    floor_outside_fraction: float = 0.0
    floor_outside_max_m: float = 0.0

    @property
    def reports(self) -> list[JacobianReport]:
        return [self.floor, *self.objects.values()]

    @property
    def foldover(self) -> bool:
        return any(r.foldover for r in self.reports)

    @property
    def max_condition(self) -> float:
        return max(r.condition for r in self.reports)


def diagnose(mapping: SpaceMapping, pair: Any, grid: float = 0.05,
             margin: float = 0.3) -> PairDiagnostics:
    """Sample det J of the floor map over its room and of each object map around its object.

    The domain is the local scene, or the remote one for an inverse mapping.
    """
    scene = domain_scene(mapping, pair)
    target_room = (pair.local if mapping.inverse else pair.remote).room
    samples = floor_samples(scene.room, grid)
    floor = jacobian_report(mapping.floor, samples, "floor")
    objects = {
        name: jacobian_report(m, object_samples(scene.objects[name].aabb, margin, grid), name)
        for name, m in mapping.objects.items()
    }
    out = np.concatenate([polygon_signed_distance(mapping.floor.map(samples[i : i + CHUNK]),
                                                  target_room)
                          for i in range(0, len(samples), CHUNK)])
    return PairDiagnostics(mapping.method, grid, margin, floor, objects,
                           floor_outside_fraction=float(np.mean(out > WALL_TOL)),
                           floor_outside_max_m=float(max(out.max(), 0.0)))
