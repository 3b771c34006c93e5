"""File axes -> the project's world axes (z up, right-handed, metres): the one home of the matrices.

A motion file is y-up (BVH as most exporters write it, Acclaim ASF/AMC) or z-up (3ds Max,
MotionBuilder z-up exports, some estimators). Conversion happens once, at load, as Blender's BVH
importer does with its "Y up, -Z forward" axis setting: a file point ``p`` becomes ``s * C @ p``
(``s`` metres per file unit), a local rotation ``R`` becomes ``C @ R @ C.T`` (for a wxyz
quaternion the rotation axis maps like a point, :func:`rotate_quat_axes`). For a y-up file
``C`` = +90 deg about x: (x, y, z) -> (x, -z, y); a z-up file is already in world axes.
"""

from __future__ import annotations

import numpy as np

#: y-up file (x, y, z) -> world (x, -z, y): +90 deg about x.
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: z-up file: already the world's axes.
Z_UP_TO_Z_UP = np.eye(3)

UP_AXES = ("y", "z")
#: Index of the file's up axis in a file point (x, y, z).
UP_INDEX = {"y": 1, "z": 2}


def file_to_world(up: str) -> np.ndarray:
    """The 3x3 rotation taking file axes with ``up`` ("y" | "z") to the world's z-up axes."""
    if up == "y":
        return Y_UP_TO_Z_UP
    if up == "z":
        return Z_UP_TO_Z_UP
    raise ValueError(f"up axis must be one of {', '.join(UP_AXES)}, got {up!r}")


def rotate_quat_axes(q: np.ndarray, C: np.ndarray) -> np.ndarray:
    """wxyz quaternions of ``C R C^T`` for the rotations ``R`` of ``q`` (..., 4), w >= 0.

    ``C`` must be a proper rotation; the vector part maps like a point, the angle is unchanged.
    """
    q = np.asarray(q, dtype=float)
    out = np.concatenate([q[..., :1], q[..., 1:] @ np.asarray(C, float).T], axis=-1)
    return out * np.where(out[..., :1] < 0, -1.0, 1.0)
