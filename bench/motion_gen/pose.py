"""Posing a skeleton from world-space targets, vectorised over frames (motion generator back end).

Glossary: F frames; ``heading`` the yaw (rad) of the body's forward axis, 0 = facing +x
(the rest pose faces -y, so the root yaw is ``heading + pi/2``); ``lean`` forward trunk pitch (rad).
Legs and arms are solved by analytic two-bone IK with a pole (knee forward, elbow back/out);
each bone's world rotation maps its rest (direction, bend-direction) frame onto the solved one,
so any rest pose works. Joints without a role keep their rest local rotation (identity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adapter.motion.roles import roles_for
from adapter.motion.rotations import mat_to_quat, mat_to_rotvec, rotvec_to_mat
from adapter.motion.skeleton import Skeleton, fk

# role -> candidate joint names (built-in CMU Daz and Mixamo skeletons)
_NAMES = {
    "root": ("hip", "Hips"),
    "spine": (("abdomen", "chest"), ("Spine", "Spine1", "Spine2")),
    "neck": ("neck", "Neck"),
    "head": ("head", "Head"),
    "shoulder": (("lShldr", "rShldr"), ("LeftArm", "RightArm")),
    "elbow": (("lForeArm", "rForeArm"), ("LeftForeArm", "RightForeArm")),
    "hand": (("lHand", "rHand"), ("LeftHand", "RightHand")),
    "hip": (("lThigh", "rThigh"), ("LeftUpLeg", "RightUpLeg")),
    "knee": (("lShin", "rShin"), ("LeftLeg", "RightLeg")),
    "foot": (("lFoot", "rFoot"), ("LeftFoot", "RightFoot")),
}


@dataclass(frozen=True)
class Rig:
    """Joint indices the generator drives; pairs are (left, right)."""

    root: int
    spine: tuple[int, ...]
    neck: int
    head: int
    shoulder: tuple[int, int]
    elbow: tuple[int, int]
    hand: tuple[int, int]
    hip: tuple[int, int]
    knee: tuple[int, int]
    foot: tuple[int, int]

    def key_joints(self) -> tuple[int, int, int, int, int]:
        """Indices of root, lhand, rhand, lfoot, rfoot."""
        return (self.root, self.hand[0], self.hand[1], self.foot[0], self.foot[1])


def rig_for(skeleton: Skeleton) -> Rig:
    """The Rig of a built-in skeleton (CMU Daz or Mixamo names), else via adapter.motion.roles."""
    names = skeleton.names
    for preset in (0, 1):
        try:
            kw = {}
            for role, cand in _NAMES.items():
                c = cand[preset]
                kw[role] = (names.index(c) if isinstance(c, str)
                            else tuple(names.index(n) for n in c))
            return Rig(**kw)
        except ValueError:
            continue
    r = roles_for(skeleton)
    return Rig(r.root, tuple(r.spine), r.neck, r.head, tuple(r.shoulder), tuple(r.elbow),
               tuple(r.hand), tuple(r.hip), tuple(r.knee), tuple(r.foot))


def rot_x(a: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about +x by angles a (rad)."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 0, 0] = 1
    R[..., 1, 1], R[..., 1, 2], R[..., 2, 1], R[..., 2, 2] = c, -s, s, c
    return R


def rot_y(a: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about +y by angles a (rad)."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 1, 1] = 1
    R[..., 0, 0], R[..., 0, 2], R[..., 2, 0], R[..., 2, 2] = c, s, -s, c
    return R


def rot_z(a: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations about +z by angles a (rad)."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(np.shape(a) + (3, 3))
    R[..., 2, 2] = 1
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    return R


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _frame(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), columns (primary, secondary orthogonalised, cross)."""
    a = _unit(primary)
    b = _unit(secondary - np.sum(secondary * a, axis=-1, keepdims=True) * a)
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def align(rest_dir: np.ndarray, rest_sec: np.ndarray, dir_: np.ndarray, sec: np.ndarray
          ) -> np.ndarray:
    """World rotation (..., 3, 3) taking the rest (dir, secondary) frame onto (dir_, sec)."""
    return _frame(dir_, sec) @ np.swapaxes(_frame(rest_dir, rest_sec), -1, -2)


def two_bone(a: np.ndarray, target: np.ndarray, l1: float, l2: float, pole: np.ndarray,
             soft: float = 1.0, fallback: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Middle-joint positions (F, 3) of a two-bone chain from ``a`` reaching ``target``.

    The middle joint bends toward ``pole`` (unit-ish (F, 3)); where the pole is nearly parallel
    to the chain (its part across the chain below 0.3), it is blended toward ``fallback``, so
    the bend plane never turns over. An out-of-reach target is clamped to 99.9 % of the full
    length. With ``soft`` < 1, distances beyond ``soft`` x the length approach full extension
    exponentially ("soft IK": the elbow does not snap straight).
    Returns (middle, reached end, bend-plane normal (F, 3): unit, chain direction x bend
    direction; the same for both bones, so bone frames built on it cannot flip).
    """
    d = target - a
    dist = np.linalg.norm(d, axis=-1)
    lmax = (l1 + l2) * 0.999
    if soft < 1.0:
        ds = soft * lmax
        over = np.maximum(dist - ds, 0.0)
        dist_s = np.where(dist > ds, ds + (lmax - ds) * (1 - np.exp(-over / (lmax - ds))), dist)
    else:
        dist_s = dist
    dist_c = np.clip(dist_s, abs(l1 - l2) + 1e-4, lmax)
    dh = d / np.maximum(dist, 1e-9)[:, None]
    cos_a = (l1 * l1 + dist_c * dist_c - l2 * l2) / (2 * l1 * dist_c)
    sin_a = np.sqrt(np.clip(1 - cos_a * cos_a, 0, 1))
    pole = _unit(pole)
    p = pole - np.sum(pole * dh, axis=-1, keepdims=True) * dh
    if fallback is not None:
        f = fallback - np.sum(fallback * dh, axis=-1, keepdims=True) * dh
        w = np.clip(np.linalg.norm(p, axis=-1, keepdims=True) / 0.3, 0.0, 1.0)
        w = w * w * (3 - 2 * w)
        p = w * _unit(p) + (1 - w) * _unit(f)
    p = _unit(p)
    mid = a + l1 * (cos_a[:, None] * dh + sin_a[:, None] * p)
    end = a + dist_c[:, None] * dh
    return mid, end, _unit(np.cross(dh, p))


@dataclass
class PoseTargets:
    """Per-frame world targets that define a generated pose (all arrays over F frames)."""

    root_pos: np.ndarray  # (F, 3)
    heading: np.ndarray  # (F,)
    lean: np.ndarray  # (F,) trunk forward pitch, rad (split over pelvis and spine)
    ankle: np.ndarray  # (F, 2, 3) left, right ankle targets
    foot_yaw: np.ndarray  # (F, 2) heading of each foot
    foot_pitch: np.ndarray  # (F, 2) toe-down pitch, rad
    hand_rel: np.ndarray  # (F, 2, 3) free hand (wrist) offset from the shoulder, body yaw frame
    hand_world: np.ndarray  # (F, 2, 3) hand contact targets, world
    hand_w: np.ndarray  # (F, 2) blend weight of the world target (0 free arm, 1 contact)
    twist: np.ndarray  # (F,) shoulder counter-rotation about the trunk axis, rad


class Poser:
    """Turns PoseTargets into local joint quaternions for one skeleton (precomputed rest data)."""

    PELVIS_SHARE = 0.35  # fraction of the trunk lean taken at the hip joints (pelvis pitch)
    HAND_CONTACT_PITCH_DEG = 14.0  # fingers below the wrist for a hand resting on a surface
    KNEE_YAW_MAX = np.deg2rad(50.0)  # knee bend direction at most this far from the heading

    def __init__(self, skeleton: Skeleton) -> None:
        self.sk = skeleton
        self.rig = rig_for(skeleton)
        off = skeleton.offsets
        r = self.rig
        self.l_thigh = float(np.linalg.norm(off[r.knee[0]]))
        self.l_shin = float(np.linalg.norm(off[r.foot[0]]))
        self.l_upper = float(np.linalg.norm(off[r.elbow[0]]))
        self.l_fore = float(np.linalg.norm(off[r.hand[0]]))
        # rest (global = local, identity rotations) bone directions
        self.rest_thigh = _unit(off[list(r.knee)])
        self.rest_shin = _unit(off[list(r.foot)])
        self.rest_upper = _unit(off[list(r.elbow)])
        self.rest_fore = _unit(off[list(r.hand)])
        fingers = [[c for c in skeleton.children(h)] for h in r.hand]
        self.rest_hand_dir = np.stack([
            _unit(np.mean([off[c] for c in fc], axis=0)) if fc else self.rest_fore[s]
            for s, fc in enumerate(fingers)])
        # hip ball joint in the pelvis frame, shoulder in the top-spine frame (chains of offsets)
        self.hip_in_pelvis = np.stack([self._chain_offset(r.root, h) for h in r.hip])
        self.leg_length = self.l_thigh + self.l_shin

    def _chain_offset(self, anc: int, j: int) -> np.ndarray:
        """Sum of rest offsets from joint ``anc`` down to ``j`` (rest rotations are identity)."""
        out = np.zeros(3)
        while j != anc:
            out += self.sk.offsets[j]
            j = int(self.sk.parents[j])
        return out

    def pelvis_rotation(self, heading: np.ndarray, lean: np.ndarray) -> np.ndarray:
        """World pelvis rotation (F, 3, 3): yaw to ``heading`` then the pelvis share of the lean."""
        return rot_z(heading + np.pi / 2) @ rot_x(self.PELVIS_SHARE * lean)

    def hip_positions(self, root_pos: np.ndarray, heading: np.ndarray, lean: np.ndarray
                      ) -> np.ndarray:
        """World hip ball-joint positions (F, 2, 3)."""
        R = self.pelvis_rotation(heading, lean)
        return root_pos[:, None, :] + np.einsum("fab,sb->fsa", R, self.hip_in_pelvis)

    def solve(self, t: PoseTargets) -> tuple[np.ndarray, np.ndarray]:
        """Local rotations (F, J, 4) wxyz and root positions (F, 3) realising the targets."""
        sk, r = self.sk, self.rig
        F, J = len(t.heading), sk.n_joints
        R_loc = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
        yaw = rot_z(t.heading + np.pi / 2)
        R_loc[:, r.root] = self.pelvis_rotation(t.heading, t.lean)
        ns = len(r.spine)
        spine_lean = (1 - self.PELVIS_SHARE) * t.lean / ns
        for j in r.spine:
            R_loc[:, j] = rot_x(spine_lean) @ rot_z(t.twist / ns)
        # neck/head: undo most of the lean and twist so the gaze stays level and forward
        R_loc[:, r.neck] = rot_x(-0.4 * t.lean)
        _, R_w = fk(sk, t.root_pos, R_loc)
        R_loc[:, r.head] = np.swapaxes(R_w[:, r.neck], -1, -2) @ yaw @ rot_x(0.1 * t.lean)
        pos, R_w = fk(sk, t.root_pos, R_loc)

        # legs: the knee bends toward the foot's forward direction, softly kept within
        # KNEE_YAW_MAX of the pelvis heading (a foot turned further, mid-turn, would bend the
        # knee backwards relative to the hips), and toward up where the leg points forward
        rest_sec = np.array([0.0, -1.0, 0.0])  # knees bend forward (-y) in the rest frame
        up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (F, 3))
        for s in (0, 1):
            hip, knee, foot = r.hip[s], r.knee[s], r.foot[s]
            rel = (t.foot_yaw[:, s] - t.heading + np.pi) % (2 * np.pi) - np.pi
            rel = self.KNEE_YAW_MAX * np.tanh(rel / self.KNEE_YAW_MAX)  # smooth saturation
            kyaw = t.heading + rel
            pole = np.stack([np.cos(kyaw), np.sin(kyaw), np.full(F, 0.05)], axis=-1)
            H = pos[:, hip]
            K, A, n = two_bone(H, t.ankle[:, s], self.l_thigh, self.l_shin, pole, fallback=up)
            Rt = align(self.rest_thigh[s], np.cross(self.rest_thigh[s], rest_sec), K - H, n)
            Rs = align(self.rest_shin[s], np.cross(self.rest_shin[s], rest_sec), A - K, n)
            Rf = rot_z(t.foot_yaw[:, s] + np.pi / 2) @ rot_x(t.foot_pitch[:, s])
            R_parent = R_w[:, sk.parents[hip]]
            R_loc[:, hip] = np.swapaxes(R_parent, -1, -2) @ Rt
            R_loc[:, knee] = np.swapaxes(Rt, -1, -2) @ Rs
            R_loc[:, foot] = np.swapaxes(Rs, -1, -2) @ Rf

        # arms
        trunk = R_w[:, r.spine[-1]]
        hang_frame = yaw @ rot_x(0.3 * t.lean)  # free arms hang near vertical
        for s in (0, 1):
            sh, el, ha = r.shoulder[s], r.elbow[s], r.hand[s]
            S = pos[:, sh]
            side = 1.0 if s == 0 else -1.0
            free = S + np.einsum("fab,fb->fa", hang_frame, t.hand_rel[:, s])
            w = t.hand_w[:, s, None]
            target = (1 - w) * free + w * t.hand_world[:, s]
            pole = np.einsum("fab,b->fa", trunk, np.array([0.5 * side, 1.0, -0.3]))
            out = np.einsum("fab,b->fa", trunk, np.array([side, 0.0, 0.0]))  # arm held out
            E, Hn, n = two_bone(S, target, self.l_upper, self.l_fore, pole, soft=0.93,
                                fallback=out)
            rest_sec = np.array([0.0, 1.0, 0.0])  # elbows point back (+y) in the rest frame
            Ru = align(self.rest_upper[s], np.cross(self.rest_upper[s], rest_sec), E - S, n)
            Rf = align(self.rest_fore[s], np.cross(self.rest_fore[s], rest_sec), Hn - E, n)
            R_parent = R_w[:, sk.parents[sh]]
            R_loc[:, sh] = np.swapaxes(R_parent, -1, -2) @ Ru
            R_loc[:, el] = np.swapaxes(Ru, -1, -2) @ Rf
            # a hand in contact turns palm down, fingers forward and tipped down (the fingers
            # touch the surface while the wrist stays a forearm radius above it)
            rest_ang = np.arctan2(self.rest_hand_dir[s][1], self.rest_hand_dir[s][0])
            tip = rot_y(side * np.deg2rad(self.HAND_CONTACT_PITCH_DEG))
            R_flat = rot_z(t.heading - rest_ang) @ tip
            rel = mat_to_rotvec(np.swapaxes(Rf, -1, -2) @ R_flat)
            w_rot = np.clip(2 * t.hand_w[:, s], 0, 1)  # flat before the hand lands
            w_rot = w_rot**3 * (w_rot * (6 * w_rot - 15) + 10)
            R_loc[:, ha] = rotvec_to_mat(rel * w_rot[:, None])
        return mat_to_quat(R_loc), t.root_pos
