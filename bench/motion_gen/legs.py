"""Leg reach of the generated pose: rolled feet, the pelvis lowered to keep planted feet in
reach, swinging feet pulled short smoothly (no knee snapping straight).

Glossary: F frames; ``ankle`` (F, 2, 3) left/right ankle targets (world, m); ``leg`` the usable
leg length (m).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from bench.errors import BenchError
from bench.motion_gen.profiles import forward_of
from bench.motion_gen.skeletons import HEEL_PIVOT, TOE_PIVOT


def rolled_ankle(ankle: np.ndarray, yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """Ankle positions (F, 2, 3) of feet pitched by ``pitch`` (toe down > 0) about their toe
    edge (TOE_PIVOT) or, toe up (< 0), about their heel edge (HEEL_PIVOT); ``ankle`` holds the
    flat-foot ankle positions, so the edge on the floor keeps its flat-foot place."""
    cf = np.where(pitch > 0, TOE_PIVOT[0], -HEEL_PIVOT[0])  # pivot forward of the ankle
    cz = np.where(pitch > 0, TOE_PIVOT[1], HEEL_PIVOT[1])  # pivot height rel. ankle (< 0)
    c, s_ = np.cos(pitch), np.sin(pitch)
    # ankle - pivot = Rot(pitch) (-c), Rot taking forward (1, 0) to (cos, -sin)
    df = cf - (cf * c + cz * s_)
    dz = cz - (-cf * s_ + cz * c)
    out = ankle.copy()
    out[..., :2] += df[..., None] * forward_of(yaw)
    out[..., 2] += dz
    return out


def soft_reach(ankle: np.ndarray, hips: np.ndarray, free: np.ndarray, leg: float,
                soft: float = 0.94) -> np.ndarray:
    """Swinging ankle targets (weight ``free`` (F, 2) in [0, 1]) pulled toward the hip past
    ``soft`` x ``leg``:
    distance ds + (leg - ds)(1 - exp(-(d - ds)/(leg - ds))), so a foot reaching ahead of the
    body ends short of its target smoothly instead of the IK snapping the knee straight."""
    v = ankle - hips
    d = np.linalg.norm(v, axis=-1)
    ds = soft * leg
    d_s = np.where(d > ds, ds + (leg - ds) * (1 - np.exp(-(d - ds) / (leg - ds))), d)
    scale = 1.0 + free * (d_s / np.maximum(d, 1e-9) - 1.0)
    return hips + v * scale[..., None]


def reach_limited(z: np.ndarray, hips_rel: np.ndarray, xy: np.ndarray, ankle: np.ndarray,
                   leg: float, fps: float, held: np.ndarray | None = None) -> np.ndarray:
    """Pelvis heights never above what keeps the ankles within ``leg`` of the hip joints
    (only the ``held`` (F, 2) ones: feet on a surface; swinging feet may fall short).

    The deficit (nominal minus reachable) is dilated and Gaussian-smoothed (sigma 0.04 s,
    support inside the dilation window), so the lowered curve is smooth and below the limit.
    """
    hip_xy = xy[:, None, :] + hips_rel[:, :, :2]
    dxy2 = np.sum((hip_xy - ankle[:, :, :2]) ** 2, axis=-1)
    far = dxy2 > leg * leg
    if held is not None:
        far &= held
    if far.any():
        f = int(np.argwhere(far)[0, 0])
        raise BenchError(f"generated frame {f}: a foot is {np.sqrt(dxy2.max()):.2f} m from its "
                         f"hip horizontally (leg {leg:.2f} m): step too long")
    zmax = ankle[:, :, 2] + np.sqrt(np.maximum(leg * leg - dxy2, 0.0)) - hips_rel[:, :, 2]
    if held is not None:
        zmax = np.where(held, zmax, np.inf)
    zmax = zmax.min(axis=1)
    deficit = np.maximum(z - (zmax - 0.002), 0.0)
    sigma = 0.03 * fps
    half = int(np.ceil(4 * sigma))
    smooth = gaussian_filter1d(maximum_filter1d(deficit, 2 * half + 1, mode="nearest"), sigma,
                               mode="nearest", truncate=4.0)
    return z - np.maximum(smooth, deficit)

