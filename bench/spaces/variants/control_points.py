"""Control-point subsets of a variant (paper Fig. 14): farthest-point order, kept sites, floor points."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from bench.spaces.variants.layout import SceneLayout
from bench.spaces.variants.spec import FLOOR_CP_ATTACH_M, VariantError, VariantSpec
from mjcf_scenes.geometry import polygon_signed_distance


def _cp_sites(lay: SceneLayout, obj: str) -> tuple[tuple[str, ...], np.ndarray]:
    """Names (sorted by K) and world positions (N, 3) of the ``cp.OBJ.K`` sites of a scene."""
    found = sorted((int(n.split(".")[2]), n) for n in lay.sites
                   if n.startswith(f"cp.{obj}.") and n.split(".")[2].isdigit()
                   and len(n.split(".")) == 3)
    names = tuple(n for _, n in found)
    return names, np.array([lay.sites[n] for n in names]).reshape(-1, 3)


def _span_distance(P: np.ndarray, chosen: np.ndarray) -> np.ndarray:
    """Distances (N,) of points P (N, 3) from the affine span of the ``chosen`` points (K, 3)."""
    base = chosen[0]
    A = (chosen[1:] - base).T
    rel = P - base
    if A.shape[1] == 0:
        return np.linalg.norm(rel, axis=1)
    coef = np.linalg.lstsq(A, rel.T, rcond=None)[0]
    return np.linalg.norm(rel - (A @ coef).T, axis=1)


def farthest_point_order(points: np.ndarray) -> list[int]:
    """Indices of ``points`` (N, 3) in farthest-point order: first the point farthest from the
    centroid, then repeatedly the one farthest from those chosen. Until four are chosen, only
    points off the span of the chosen ones compete (pure farthest-point picks the four corners of
    a box's diagonal plane), so the first four are not coplanar when the set is not. Ties (within
    1 um) go to the lowest index. Deterministic."""
    P = np.asarray(points, float)
    if len(P) == 0:
        return []
    tol = 1e-6 * max(float(np.ptp(P, axis=0).max()), 1e-12)

    def pick(score: np.ndarray, chosen: list[int]) -> int:
        score = score.copy()
        if 0 < len(chosen) < 4:
            off = _span_distance(P, P[chosen]) > tol
            if off.any():
                score[~off] = -1.0
        return int(np.flatnonzero(score >= score.max() - 1e-6)[0])

    order = [pick(np.linalg.norm(P - P.mean(axis=0), axis=1), [])]
    dmin = np.linalg.norm(P - P[order[0]], axis=1)
    for _ in range(len(P) - 1):
        dmin[order] = -1.0
        nxt = pick(dmin, order)
        order.append(nxt)
        dmin = np.minimum(dmin, np.linalg.norm(P - P[nxt], axis=1))
    return order


def cp_subset(lay: SceneLayout, spec: VariantSpec, label: str = "variant") -> tuple[str, ...]:
    """Site names of the ``spec.cp_count`` control points of ``spec.object`` that a Fig. 14 variant
    keeps: a farthest-point sample of the scene's points (deterministic, well spread).

    Raises VariantError when the object has no cp sites, fewer than ``cp_count``, ``cp_count`` < 4
    or the kept points are coplanar (a 3-D TPS needs 4 non-coplanar points, paper Sec. 4).
    """
    n, obj = spec.cp_count, spec.object
    if obj is None:
        raise VariantError(f"{label}: cp_count needs an object (--object NAME)")
    names, pts = _cp_sites(lay, obj)
    if not names:
        raise VariantError(f"{label}: object {obj!r} has no cp.{obj}.K sites to subsample")
    if n is None or n < 4:
        raise VariantError(f"{label}: cp_count={n} for {obj!r}: an object map needs at least 4 "
                           "non-coplanar control points")
    if n > len(names):
        raise VariantError(f"{label}: cp_count={n} but {obj!r} has only {len(names)} cp sites")
    idx = sorted(farthest_point_order(pts)[:n])
    kept = pts[idx]
    sv = np.linalg.svd(kept - kept.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-6 * max(sv[0], 1e-12):
        raise VariantError(f"{label}: the {n} kept control points of {obj!r} are coplanar")
    return tuple(names[i] for i in idx)


def _keep_cps(xml_text: str, obj: str | None, keep: tuple[str, ...]) -> str:
    """The MJCF text without the ``cp.OBJ.K`` sites whose names are not in ``keep``."""
    root = ET.fromstring(xml_text)
    prefix = f"cp.{obj}."
    for parent in root.iter():
        for el in list(parent.findall("site")):
            name = el.get("name") or ""
            if name.startswith(prefix) and name not in keep:
                parent.remove(el)
    return ET.tostring(root, encoding="unicode")


def _floor_cp(p, lay: SceneLayout, obj_map, room_map, spec: VariantSpec, cut_mid) -> np.ndarray:
    best, bd = None, FLOOR_CP_ATTACH_M
    for name in lay.objects:
        d = float(polygon_signed_distance(p[None, :2], lay.footprints[name])[0])
        if d <= bd:
            best, bd = name, d
    if best is not None:
        q = obj_map(best, p)
        q[2] = p[2]
        return q
    q = room_map(p)
    if cut_mid is not None and np.linalg.norm(q[:2] - cut_mid[0]) < 1e-6:
        q[:2] = cut_mid[1]  # the cut-off corner's point goes to the middle of the cut edge
    return q
