"""Rotation helpers, vectorised over leading axes.

Glossary: ``q`` unit quaternion (..., 4) in MuJoCo's **w, x, y, z** order; ``R`` rotation matrix
(..., 3, 3) acting on column vectors; ``v`` rotation vector (..., 3) (axis * angle, radians).
Euler orders are written like BVH channel lists, e.g. ``"ZXY"`` means R = Rz @ Rx @ Ry
(intrinsic rotations, the BVH convention); angles in degrees where the name says ``deg``.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.spatial.transform import Rotation

_EPS = 1e-12


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), wxyz."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def mat_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4), wxyz with w >= 0, of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    q[q[:, 0] < 0] *= -1
    return q.reshape(shape + (4,))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (rotation b first, then a), wxyz."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )



def rotvec_to_mat(v: np.ndarray) -> np.ndarray:
    """exp map: rotation matrices (..., 3, 3) of rotation vectors (..., 3) (Rodrigues)."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1)
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    K = skew(v)
    I = np.broadcast_to(np.eye(3), K.shape)
    return I + a[..., None, None] * K + b[..., None, None] * (K @ K)


def mat_to_rotvec(R: np.ndarray) -> np.ndarray:
    """log map: rotation vectors (..., 3), angle in [0, pi], of rotation matrices."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(shape + (3,))


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    """exp map to wxyz quaternions."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * th
    s = np.where(th < 1e-8, 0.5 - th**2 / 48.0, np.sin(half) / np.where(th < 1e-8, 1.0, th))
    return np.concatenate([np.cos(half), s * v], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """log map of wxyz quaternions, shortest rotation (angle <= pi)."""
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    n = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    ang = 2.0 * np.arctan2(n, q[..., :1])
    scale = np.where(n < 1e-12, 2.0, ang / np.where(n < 1e-12, 1.0, n))
    return scale * q[..., 1:]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices [v]_x (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -v[..., 2], v[..., 1]
    K[..., 1, 0], K[..., 1, 2] = v[..., 2], -v[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -v[..., 1], v[..., 0]
    return K


def euler_deg_to_mat(angles_deg: np.ndarray, order: str) -> np.ndarray:
    """Matrices of intrinsic Euler angles in BVH channel order, e.g. ``"ZXY"``: Rz @ Rx @ Ry."""
    a = np.asarray(angles_deg, dtype=float)
    shape = a.shape[:-1]
    R = Rotation.from_euler(order.upper(), a.reshape(-1, 3), degrees=True).as_matrix()
    return R.reshape(shape + (3, 3))


def mat_to_euler_deg(R: np.ndarray, order: str) -> np.ndarray:
    """Inverse of :func:`euler_deg_to_mat` (angles in degrees, in the order given)."""
    R = np.asarray(R, dtype=float)
    shape = R.shape[:-2]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: still a valid decomposition
        a = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler(order.upper(), degrees=True)
    return a.reshape(shape + (3,))


def yaw_rotation(angle: float | np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) about world z by ``angle`` radians."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(np.shape(angle) + (3, 3))
    R[..., 0, 0], R[..., 0, 1] = c, -s
    R[..., 1, 0], R[..., 1, 1] = s, c
    R[..., 2, 2] = 1.0
    return R
