"""MuJoCo model of a scene plus a collision avatar generated from a Skeleton.

One MuJoCo body per skeleton joint (free joint at the root, ball joints elsewhere) placed at the
joint's rest offset, so the MuJoCo body frames are exactly the frames of ``adapter.motion.skeleton.fk``
and ``qpos`` is the flat concatenation ``[root_pos (3), rotations (J, 4) wxyz]`` (MuJoCo's
quaternions are wxyz too). Collision shapes: capsules along the bones with human-like radii,
box feet with a toe part, a sphere for the head and a thin capsule for each hand. Size
conventions shared with the motion generator and the clip grounding (bench/sanity.py): the toe
tip (End Site or toe joint) lies 2 cm above the sole, and a hand resting on a surface has its
wrist joint ~1.2 cm above it, so the hand is a capsule of radius 1.8 cm from the wrist towards
the fingers (a 4.5 cm sphere there would sit 3 cm deep in every table it touches). Avatar
self-collision is off (contype 2,
conaffinity 1: avatar geoms meet scene geoms, which have the default contype 1, never each
other); avatar vs floor and vs furniture is on. Key-joint geoms (pelvis, hands, feet) carry a
collision margin so that ``mj_collision`` also reports them when they are *near* a surface.

Glossary: J joints, G avatar geoms, K = 5 key joints (root, lhand, rhand, lfoot, rfoot).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from adapter.motion.skeleton import Skeleton
from bench.errors import BenchError

if TYPE_CHECKING:
    from adapter.motion.roles import Roles

AVATAR_PREFIX = "avatar/"
AVATAR_CONTYPE = 2
AVATAR_CONAFFINITY = 1


@dataclass(frozen=True)
class BodyShape:
    """Collision radii (m) of the avatar, human-like adult defaults (not from the paper)."""

    thigh: float = 0.07
    shin: float = 0.05
    upper_arm: float = 0.045
    forearm: float = 0.04
    pelvis: float = 0.08  # root -> femur head bones
    abdomen: float = 0.12  # first spine bone
    chest: float = 0.13  # further spine bones
    upper_chest: float = 0.10  # spine top -> neck
    clavicle: float = 0.05
    neck: float = 0.05
    head: float = 0.10
    hand: float = 0.018  # hand capsule radius
    hand_length: float = 0.08  # wrist -> fingers
    foot_half_width: float = 0.045
    foot_height: float = 0.07
    toe_height: float = 0.04
    heel: float = 0.05  # foot box reaches this far behind the ankle
    toe_fraction: float = 0.8  # share of ankle->toe-joint length covered by the main foot box
    toe_extra: float = 0.04  # toe box reaches this far beyond the toe joint / end site
    toe_clearance: float = 0.02  # sole this far below the toe tip (toe centre line)
    ankle_height: float = 0.07  # fallback sole depth below the ankle when the toe tip is high
    density: float = 700.0  # kg/m^3: ~70 kg for an adult-sized skeleton (mass only for physics)
    key_margin: float = 0.03  # contacts reported within this distance for key-joint geoms
    min_bone: float = 1e-3  # bones shorter than this get no capsule


@dataclass(frozen=True)
class AvatarModel:
    """A compiled scene + avatar: the model and where the avatar lives in it.

    ``geom_ids`` (G,) MuJoCo geom ids of the avatar; ``geom_joint`` (G,) skeleton joint owning
    each geom; ``geom_key`` (G,) key-joint index 0..4 or -1; ``body_ids`` (J,) MuJoCo body per
    joint; ``qpos_adr`` start of the avatar in qpos; ``object_names`` furniture (top-level bodies)
    in file order; ``geom_column`` (ngeom,) 0 for the floor, 1 + k for object k, -1 otherwise;
    ``floor_z`` floor height (m);
    ``foot_geoms`` (2, 2) index into the avatar geom arrays of each foot's (main, toe) box.
    """

    model: Any  # mujoco.MjModel
    skeleton: Skeleton
    geom_ids: np.ndarray
    geom_joint: np.ndarray
    geom_key: np.ndarray
    body_ids: np.ndarray
    qpos_adr: int
    object_names: tuple[str, ...]
    geom_column: np.ndarray
    floor_z: float
    floor_geom: int
    foot_geoms: np.ndarray  # (2, 2) local geom index of (main box, toe box) per foot (l, r)
    qpos_perm: np.ndarray  # (3 + 4J,) qpos block entry i = [root_pos, rotations.ravel()][perm[i]]

    def qpos_of(self, root_pos: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """Avatar qpos block (..., 3 + 4J) from root positions (..., 3) and wxyz (..., J, 4).

        MuJoCo numbers joints in depth-first body order, which may differ from the skeleton's
        joint order, hence the permutation."""
        rotations = np.asarray(rotations, dtype=float)
        flat = rotations.reshape(rotations.shape[:-2] + (-1,))
        q = np.concatenate([np.asarray(root_pos, dtype=float), flat], axis=-1)
        return q[..., self.qpos_perm]


def _chain_between(skel: Skeleton, top: int, bottom: int) -> list[int]:
    """Joints j on the path from ``top`` (excluded) down to ``bottom`` (included)."""
    chain = skel.chain(bottom)
    if top not in chain:
        return []
    return chain[chain.index(top) + 1:]


def _bone_radii(skel: Skeleton, roles: Roles, shape: BodyShape) -> dict[int, float]:
    """Radius of the bone ending at each joint (parent -> j), for bones that get a capsule."""
    r: dict[int, float] = {}
    spine = list(roles.spine)
    top = spine[-1]
    first = _first_spine_bone(skel, roles, shape)
    for j in _chain_between(skel, roles.root, top):
        r[j] = shape.abdomen if j == first else shape.chest
    for j in _chain_between(skel, top, roles.neck):
        r[j] = shape.upper_chest
    for j in _chain_between(skel, roles.neck, roles.head):
        r[j] = shape.neck
    for side in (0, 1):
        for j in _chain_between(skel, top, roles.shoulder[side]):
            r[j] = shape.clavicle
        for j in _chain_between(skel, roles.shoulder[side], roles.elbow[side]):
            r[j] = shape.upper_arm
        for j in _chain_between(skel, roles.elbow[side], roles.hand[side]):
            r[j] = shape.forearm
        for j in _chain_between(skel, roles.root, roles.hip[side]):
            r[j] = shape.pelvis
        for j in _chain_between(skel, roles.hip[side], roles.knee[side]):
            r[j] = shape.thigh
        for j in _chain_between(skel, roles.knee[side], roles.foot[side]):
            r[j] = shape.shin
    return r


def _first_spine_bone(skel: Skeleton, roles: Roles, shape: BodyShape) -> int | None:
    """End joint of the first spine bone above the root that has a length (the abdomen): a
    zero-length first joint (MotionBuilder's ``LowerBack`` at the ``Hips``) gets no capsule, so
    the bone after it is the abdomen, of the pelvis, as the Daz ``hip -> abdomen`` bone is."""
    for j in _chain_between(skel, roles.root, roles.spine[-1]):
        if np.linalg.norm(skel.offsets[j]) >= shape.min_bone:
            return j
    return None


def _pelvis_bodies(skel: Skeleton, roles: Roles, shape: BodyShape) -> set[int]:
    """Joints whose bodies' geoms are the root key joint's (the pelvis): the bodies the bones
    root -> femur heads and the first spine bone with a length start from."""
    bones = {j for s in (0, 1) for j in _chain_between(skel, roles.root, roles.hip[s])}
    first = _first_spine_bone(skel, roles, shape)
    if first is not None:
        bones.add(first)
    return {int(skel.parents[j]) for j in bones}


def pelvis_bones(skel: Skeleton, roles: Roles, shape: BodyShape) -> list[int]:
    """End joints of the bones whose capsules are the probe's pelvis (root key joint) geoms:
    the bones starting at a pelvis body (:func:`_pelvis_bodies`) that get a capsule (radius and
    at least ``shape.min_bone`` long). A zero-length bone (MotionBuilder's ``LowerBack``,
    ``LHipJoint``) has no geom, so the pelvis is what the probe measures; bench.spaces.fit_scene
    seats the same volume."""
    bodies = _pelvis_bodies(skel, roles, shape)
    return [j for j in _bone_radii(skel, roles, shape)
            if int(skel.parents[j]) in bodies
            and np.linalg.norm(skel.offsets[j]) >= shape.min_bone]


def _yaw_quat(v: np.ndarray) -> list[float]:
    yaw = float(np.arctan2(v[1], v[0]))
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _foot_geoms(skel: Skeleton, foot: int, toe: int | None, shape: BodyShape
                ) -> list[tuple[int, dict]]:
    """(body joint, geom kwargs) of the foot box and toe box, the sole ``toe_clearance`` below
    the lowest of toe joint / toe tip. With a toe joint the main box ends at it and the toe box
    (in the toe's body, so it bends with the toes) reaches the toe's End Site; without one the
    ankle's End Site is taken as the ball of the foot and the toes extend ``toe_extra`` beyond."""
    if toe is not None:  # toe tip: its End Site, else its child joint (Mixamo's ToeBase -> Toe_End)
        kids = skel.children(toe)
        if toe in skel.end_sites:
            tip_rel = np.asarray(skel.end_sites[toe], dtype=float)
        elif kids:
            tip_rel = skel.offsets[kids[0]]
        else:
            tip_rel = 0.5 * skel.offsets[toe]
        tip = skel.offsets[toe] + tip_rel
    elif foot in skel.end_sites:
        tip = skel.end_sites[foot]
    else:
        kids = skel.children(foot)
        tip = skel.offsets[kids[0]] if kids else np.array([0.0, -0.15, -0.07])
    tip = np.asarray(tip, dtype=float)
    horiz = np.array([tip[0], tip[1], 0.0])
    length = float(np.linalg.norm(horiz))
    if length < 0.03:  # toe straight below the ankle: assume a forward of -y (z-up BVH import)
        horiz, length = np.array([0.0, -0.15, 0.0]), 0.15
    f = horiz / length
    low = min(float(tip[2]), float(skel.offsets[toe][2])) if toe is not None else float(tip[2])
    sole = low - shape.toe_clearance
    if sole > -0.03:  # toe tip about level with the ankle: not a usable sole reference
        sole = -shape.ankle_height
    quat = _yaw_quat(f)
    if toe is not None:
        split = float(np.linalg.norm(skel.offsets[toe][:2]))
        toe_len = max(length - split, 0.03) + 0.01
    else:
        split = shape.toe_fraction * length
        toe_len = length - split + shape.toe_extra
    main_len = split + shape.heel
    main_c = f * (split - shape.heel) / 2 + np.array([0, 0, sole + shape.foot_height / 2])
    out = [(foot, dict(type=mujoco.mjtGeom.mjGEOM_BOX, pos=main_c, quat=quat,
                       size=[main_len / 2, shape.foot_half_width, shape.foot_height / 2]))]
    toe_c = f * (split + toe_len / 2) + np.array([0, 0, sole + shape.toe_height / 2])
    body = foot
    if toe is not None:  # express in the toe body's frame (same rest orientation)
        toe_c = toe_c - skel.offsets[toe]
        body = toe
    out.append((body, dict(type=mujoco.mjtGeom.mjGEOM_BOX, pos=toe_c, quat=quat,
                           size=[toe_len / 2, shape.foot_half_width * 0.95,
                                 shape.toe_height / 2])))
    return out


def _hand_tip(skel: Skeleton, hand: int, shape: BodyShape) -> np.ndarray:
    """End of the hand capsule in the hand's frame: ``hand_length`` towards the fingers."""
    kids = skel.children(hand)
    if kids:
        d = np.mean([skel.offsets[c] for c in kids], axis=0)
    elif hand in skel.end_sites:
        d = np.asarray(skel.end_sites[hand], dtype=float)
    else:
        d = skel.offsets[hand]
    n = float(np.linalg.norm(d))
    return d / n * shape.hand_length if n > 1e-6 else np.array([0.0, 0.0, -shape.hand_length])


def _head_center(skel: Skeleton, head: int, shape: BodyShape) -> np.ndarray:
    if head in skel.end_sites:
        return 0.5 * np.asarray(skel.end_sites[head], dtype=float)
    return np.array([0.0, 0.0, 0.8 * shape.head])


def _load_spec(scene: Any) -> tuple[Any, str]:
    """MjSpec from a Scene (uses its path so mesh assets resolve), a path, or MJCF text."""
    path = getattr(scene, "path", None)
    if path is None and isinstance(scene, (str, Path)) and not str(scene).lstrip().startswith("<"):
        path = scene
    try:
        if path is not None and Path(path).is_file():
            return mujoco.MjSpec.from_file(str(path)), str(path)
        xml = getattr(scene, "xml", scene)
        return mujoco.MjSpec.from_string(str(xml)), "<inline MJCF>"
    except Exception as e:  # mujoco raises ValueError with its own message
        raise BenchError(f"{path or '<inline MJCF>'}: MuJoCo rejects the scene: {e}") from None


def build_avatar_model(scene: Any, skeleton: Skeleton, roles: Roles,
                       shape: BodyShape | None = None, rgba: tuple[float, ...] = (0.3, 0.5, 0.9, 1)
                       ) -> AvatarModel:
    """Compile ``scene`` (Scene, MJCF path or text) with a collision avatar of ``skeleton``."""
    shape = shape or BodyShape()
    spec, where = _load_spec(scene)
    object_names = tuple(b.name for b in spec.worldbody.bodies)
    if any(not n for n in object_names):
        raise BenchError(f"{where}: every top-level <body> (a piece of furniture) needs a name")
    if any(n.startswith(AVATAR_PREFIX) for n in object_names):
        raise BenchError(f"{where}: body names starting with {AVATAR_PREFIX!r} are reserved")
    skel = skeleton
    radii = _bone_radii(skel, roles, shape)
    key_bodies: dict[int, int] = dict.fromkeys(_pelvis_bodies(skel, roles, shape), 0)
    for side in (0, 1):
        key_bodies[roles.hand[side]] = 1 + side
        key_bodies[roles.foot[side]] = 3 + side
        if roles.toe is not None:
            key_bodies[roles.toe[side]] = 3 + side

    bodies: list[Any] = []
    geoms: list[tuple[int, dict]] = []  # (owning joint, kwargs) in creation order
    foot_created: list[list[int]] = []
    for j in range(skel.n_joints):
        name = AVATAR_PREFIX + skel.names[j]
        if j == 0:
            b = spec.worldbody.add_body(name=name, pos=[0.0, 0.0, 0.0])
            b.add_freejoint()
        else:
            p = int(skel.parents[j])
            b = bodies[p].add_body(name=name, pos=skel.offsets[j].tolist())
            b.add_joint(type=mujoco.mjtJoint.mjJNT_BALL, name=name)
        bodies.append(b)
    for j, r in radii.items():
        off = skel.offsets[j]
        if np.linalg.norm(off) < shape.min_bone:
            continue
        geoms.append((int(skel.parents[j]), dict(type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                                                 fromto=[0, 0, 0, *off.tolist()], size=[r, 0, 0])))
    for side in (0, 1):
        tip = _hand_tip(skel, roles.hand[side], shape)
        geoms.append((roles.hand[side], dict(type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                                             fromto=[0, 0, 0, *tip.tolist()],
                                             size=[shape.hand, 0, 0])))
        toe = roles.toe[side] if roles.toe is not None else None
        foot_created.append([len(geoms), len(geoms) + 1])
        geoms.extend(_foot_geoms(skel, roles.foot[side], toe, shape))
    geoms.append((roles.head, dict(type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                   pos=_head_center(skel, roles.head, shape),
                                   size=[shape.head, 0, 0])))
    geom_joint, geom_key = [], []
    for k, (j, kw) in enumerate(geoms):
        key = key_bodies.get(j, -1)
        for arr in ("pos", "fromto"):
            if arr in kw:
                kw[arr] = [float(x) for x in np.asarray(kw[arr]).ravel()]
        bodies[j].add_geom(name=f"{AVATAR_PREFIX}{skel.names[j]}/{k}", contype=AVATAR_CONTYPE,
                           conaffinity=AVATAR_CONAFFINITY, rgba=list(rgba),
                           margin=shape.key_margin if key >= 0 else 0.0, group=2,
                           density=shape.density, **kw)
        geom_joint.append(j)
        geom_key.append(key)
    for j in set(range(skel.n_joints)) - set(geom_joint):  # geom-less bodies need an inertia
        bodies[j].explicitinertial = True
        bodies[j].mass = 1e-3
        bodies[j].inertia = [1e-6, 1e-6, 1e-6]
    try:
        model = spec.compile()
    except Exception as e:
        raise BenchError(f"{where}: scene + avatar does not compile: {e}") from None

    names = [model.geom(g).name for g in range(model.ngeom)]
    gids = np.array([names.index(f"{AVATAR_PREFIX}{skel.names[j]}/{k}")
                     for k, (j, _) in enumerate(geoms)])
    order = np.argsort(gids)  # geom arrays follow MuJoCo's id order (contiguous block)
    gids = gids[order]
    geom_joint = [geom_joint[i] for i in order]
    geom_key = [geom_key[i] for i in order]
    foot_geoms = np.argsort(order)[np.array(foot_created)]
    body_ids = np.array([model.body(AVATAR_PREFIX + n).id for n in skel.names])
    root_body = {model.body(n).id: i for i, n in enumerate(object_names)}
    column = np.full(model.ngeom, -1, dtype=int)
    for g in range(model.ngeom):
        top = int(model.body_rootid[model.geom_bodyid[g]])
        if top in root_body:
            column[g] = 1 + root_body[top]
    floor = [g for g in range(model.ngeom) if names[g] == "floor"]
    if not floor:
        floor = [g for g in range(model.ngeom)
                 if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and model.geom_bodyid[g] == 0]
    if not floor:
        raise BenchError(f"{where}: no floor (a plane geom named 'floor' in the worldbody)")
    column[floor[0]] = 0
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root_jnt = model.body_jntadr[body_ids[0]]
    adr = model.jnt_qposadr[model.body_jntadr[body_ids]] - model.jnt_qposadr[root_jnt]
    perm = np.empty(3 + 4 * skel.n_joints, dtype=int)
    perm[adr[0]:adr[0] + 7] = np.arange(7)
    for j in range(1, skel.n_joints):
        perm[adr[j]:adr[j] + 4] = 3 + 4 * j + np.arange(4)
    return AvatarModel(model=model, skeleton=skel, geom_ids=gids,
                       geom_joint=np.array(geom_joint), geom_key=np.array(geom_key),
                       body_ids=body_ids, qpos_adr=int(model.jnt_qposadr[root_jnt]),
                       object_names=object_names, geom_column=column,
                       floor_z=float(data.geom_xpos[floor[0], 2]), floor_geom=int(floor[0]),
                       foot_geoms=foot_geoms, qpos_perm=perm)
