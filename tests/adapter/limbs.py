"""Test helpers for the limb clearance: limb capsule depth and the raised-thigh-over-a-box pose."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from adapter.kinematics import KinematicModel
from adapter.motion.roles import roles_for
from adapter.motion.rotations import rotvec_to_quat
from adapter.motion.skeleton import Motion, fk

RADII = (0.045, 0.04, 0.07, 0.05)  # m: upper arm, forearm, thigh, shin (the probe's capsules)


def lateral_forward(skel, roles) -> tuple[np.ndarray, np.ndarray]:
    """Unit lateral axis (left) and forward axis of the rest pose."""
    km = KinematicModel(skel)
    lat = km.rest_pos[roles.hip[0]] - km.rest_pos[roles.hip[1]]
    lat /= np.linalg.norm(lat)
    fwd = np.cross(lat, [0, 0, 1.0])
    return lat, fwd / np.linalg.norm(fwd)


def limb_depth(m: Motion, roles, scene, radii=RADII) -> np.ndarray:
    """Per-frame max penetration (m) of the four limbs' capsules (40 points a bone) in objects."""
    pos = m.positions()
    t = np.linspace(0.0, 1.0, 40)
    out = np.zeros(len(m))
    for s in (0, 1):
        for a, b, r in ((roles.shoulder[s], roles.elbow[s], radii[0]),
                        (roles.elbow[s], roles.hand[s], radii[1]),
                        (roles.hip[s], roles.knee[s], radii[2]),
                        (roles.knee[s], roles.foot[s], radii[3])):
            p = pos[:, a, None] + t[None, :, None] * (pos[:, b] - pos[:, a])[:, None]
            for obj in scene.objects.values():
                sd = obj.signed_distance(p.reshape(-1, 3)).reshape(len(m), -1)
                out = np.maximum(out, np.maximum(r - sd, 0.0).max(axis=1))
    return out


class RaisedThigh(NamedTuple):
    """A still pose with the left thigh raised forward and the box under it (local room)."""

    root: np.ndarray   # (3,) m
    q: np.ndarray      # (J, 4) local rotations
    lat: np.ndarray    # (3,) unit lateral axis (left)
    thigh_z: float     # m, height of the thigh's axis
    top: float         # m, the box's local top
    box: tuple         # (centre, half sizes, yaw) for tests.adapter.rooms.make_pair


def raised_thigh(skel, thigh_radius: float) -> RaisedThigh:
    """Left thigh raised forward horizontally (hip and knee flexed 90 deg, arms out), the right
    foot 8 cm up, and a box under the thigh from 10 cm past the hip to 12 cm before the knee,
    its inner long edge on the thigh axis, its top 10 cm below the thigh capsule of radius
    ``thigh_radius`` (m)."""
    roles = roles_for(skel)
    lat, fwd = lateral_forward(skel, roles)
    q = np.zeros((skel.n_joints, 4))
    q[:, 0] = 1.0
    q[roles.hip[0]] = rotvec_to_quat(-0.5 * math.pi * lat)
    q[roles.knee[0]] = rotvec_to_quat(0.5 * math.pi * lat)
    for s, sign in ((0, 1.0), (1, -1.0)):
        q[roles.shoulder[s]] = rotvec_to_quat(-sign * 1.2 * fwd)
    pos, _ = fk(skel, np.zeros(3), q)
    root = np.array([0.0, 0.0, 0.08 - pos[roles.foot[1], 2]])
    pos, _ = fk(skel, root, q)
    hip, knee = pos[roles.hip[0]], pos[roles.knee[0]]
    thigh_z = float(0.5 * (hip[2] + knee[2]))
    x0, x1 = float(hip @ fwd) + 0.10, float(knee @ fwd) - 0.12
    y_in = float(0.5 * (hip + knee) @ lat)
    top = thigh_z - thigh_radius - 0.10
    c = 0.5 * (x0 + x1) * fwd + (y_in + 0.25) * lat
    box = (np.array([c[0], c[1], top / 2]), np.array([0.5 * (x1 - x0), 0.25, top / 2]),
           math.atan2(fwd[1], fwd[0]))
    return RaisedThigh(root, q, lat, thigh_z, top, box)
