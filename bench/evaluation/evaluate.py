"""Evaluate an adaptation: probe the user in the local room and the avatar in the remote room,
then compute the plausibility metrics (metrics/) for both, side by side.

Contact pairing (Sec. 9 of the paper: the avatar should keep the user's interactions): a user
contact of key joint k with local object X at frame t (from ``labels``, else geometric: the
joint's geoms within 2 cm of X) is reproduced when the avatar's key joint k is within 2 cm of
the remote object X at frame t. The user's own contact scores compare its geometric contacts
with its labels (1.0 when labels and geometry agree; trivially 1.0 without labels; n/a when
there is no contact at all).

Summary keys of each block ("user": probed in the local room, "avatar": in the remote room);
every definition, unit and reference is in docs/METRICS.md. A value is None (JSON null, printed
"n/a") when its denominator is empty: no reference contact (recall, contact error), no claimed
contact (precision), no step (stride), too few frames (differences); never a perfect score.
- penetration_furniture_max_m / _mean_m / _frac_1cm: exact depth of the body's deepest point
  inside any furniture per frame (m, bench.probe.depth); max, mean over all frames, share of
  frames deeper than 1 cm.
- penetration_floor_max_m: max depth of the lowest body point below the floor (m);
  penetrate_mm, float_mean_m: PhysDiff Penetrate (mm) and Float (m, 5 mm tolerance).
- skate_mm (PhysDiff Skate, mm per 1/30 s), skate_ratio (share of 1/30 s windows where a foot
  whose whole sole is < 5 cm high moves > 0.5 m/s); see metrics/skating.py.
- contact_precision / contact_recall / contact_frames / contact_error_mean_m: see above; the
  error is |distance| to the paired object surface (m) or to the F_O targets when given.
- locomotion_collision_frames: frames deeper than 1 cm in furniture while the user neither
  penetrates nor touches any.
- accel_mean (m/s^2), jerk_mean / jerk_max (m/s^3) over all joints; step_length_mean_m and
  steps from speed-based footfalls; avatar: step_length_ratio = avatar / user.
- avatar: joint_step_excess_max_m / _frame: the most a joint moves in one frame (per 1/120 s)
  beyond the user's same joint, and the frame t of that step t -> t + 1 (metrics.smoothness).
- room_exit_frames / room_exit_max_m: joints more than 1 cm outside the room polygon.
- with timing_ms: adapter_ms_median / _p99; with physics=True: root_force_median / _p95
  (N/kg) and root_torque_median (N m/kg), see bench.probe.residual.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

import metrics as M
from adapter.motion.roles import KEY_JOINTS
from adapter.motion.skeleton import Motion
from bench.errors import BenchError
from bench.probe.cache import motion_key, probe_for, scene_key
from bench.probe.probe import ProbeResult
from bench.probe.residual import root_residual

if TYPE_CHECKING:
    from adapter.motion.roles import Roles

@dataclass(frozen=True, eq=False)
class EvalResult:
    """``summary`` {"avatar": {...}, "user": {...}} of floats; ``per_frame`` 1-D arrays (F,)
    for frames.csv. The probes' (F, J, 3) arrays are not kept: a long clip's are ~40 MB each
    (issue 17), and what is reported of them is in these two."""

    summary: dict[str, dict[str, float]]
    per_frame: dict[str, np.ndarray]


def label_matrix(labels: Any, n_frames: int) -> np.ndarray:
    """(F, 5) object names per key joint from a Labels object, a mapping or an (F, 5) array.

    Accepts ``labels.contacts`` (F, 5), per-joint attributes/keys ``root``, ``lhand``, ...,
    or an array-like of shape (F, 5). Raises BenchError when the frame count differs.
    """
    arr: Any = None
    if hasattr(labels, "contacts"):
        arr = labels.contacts
    elif isinstance(labels, dict) and all(k in labels for k in KEY_JOINTS):
        arr = np.stack([np.asarray(labels[k], dtype=object) for k in KEY_JOINTS], axis=1)
    elif all(hasattr(labels, k) for k in KEY_JOINTS):
        arr = np.stack([np.asarray(getattr(labels, k), dtype=object) for k in KEY_JOINTS], axis=1)
    else:
        arr = labels
    out = np.asarray(arr, dtype=object)
    if out.shape != (n_frames, 5):
        raise BenchError(f"labels: expected {n_frames} frames x 5 key joints "
                         f"({', '.join(KEY_JOINTS)}), got shape {out.shape}")
    return np.where(out == None, "", out).astype(str)  # noqa: E711 (elementwise)


def _room(scene: Any) -> np.ndarray | None:
    """The scene's room polygon (K, 2) if it has one (a loaded Scene), else None."""
    room = getattr(scene, "room", None)
    return None if room is None else np.asarray(room, dtype=float)


def _names_of(idx: np.ndarray, names: Sequence[str]) -> np.ndarray:
    lut = np.array([*names, ""], dtype=object)
    return lut[np.where(idx >= 0, idx, len(names))]


ROOM_EXIT_CHUNK_POINTS = 65_536  # joint positions per room-exit query (bounded memory)


def _room_exit(xy: np.ndarray, room: np.ndarray) -> dict[str, float | None]:
    """metrics.room_exit over blocks of frames (long clips in bounded memory): the counts add
    and the maxima combine exactly, so the numbers are those of one call."""
    step = max(1, ROOM_EXIT_CHUNK_POINTS // max(1, xy.shape[1]))
    if len(xy) <= step:
        return M.room_exit(xy, room)
    parts = [M.room_exit(xy[s:s + step], room) for s in range(0, len(xy), step)]
    return {"frames": float(sum(p["frames"] for p in parts)),
            "max_m": max(p["max_m"] for p in parts)}


def _side(res: ProbeResult, motion: Motion, roles: Roles, ref: np.ndarray,
          test: np.ndarray, err: float, ref_user_depth: np.ndarray,
          user_contact: np.ndarray, room: np.ndarray | None) -> dict[str, float]:
    feet = list(roles.foot)
    foot_xy = res.joint_pos[:, feet, :2]
    foot_h = res.key_height[:, 3:5]
    # per foot: middle of the sole, and the height of its higher end (whole sole on the floor)
    fp, fh = res.foot_points, res.foot_point_height  # (F, 4): lheel, ltoe, rheel, rtoe
    sole_xy = 0.5 * (fp[:, 0::2, :2] + fp[:, 1::2, :2])
    sole_h = np.maximum(fh[:, 0::2], fh[:, 1::2])
    furn = M.furniture_penetration(res.furniture_depth)
    sm = M.smoothness(res.joint_pos, motion.fps)
    steps = M.step_lengths(foot_xy, foot_h, motion.fps, res.joint_pos[:, roles.root, :2])
    cs = M.contact_scores(ref, test)
    exit_ = _room_exit(res.joint_pos[..., :2], room) if room is not None else \
        {"frames": 0.0, "max_m": 0.0 if len(res.lowest) else None}
    penetrate = M.ground_penetrate(res.lowest)
    return {
        "penetration_furniture_max_m": furn["max_m"],
        "penetration_furniture_mean_m": furn["mean_m"],
        "penetration_furniture_frac_1cm": furn["frac_deep"],
        "penetration_floor_max_m": M.floor_penetration_max(res.lowest),
        "penetrate_mm": None if penetrate is None else 1000.0 * penetrate,
        "float_mean_m": M.ground_float(res.lowest),
        "skate_mm": M.skate_mm(sole_xy, sole_h, motion.fps),
        "skate_ratio": M.skate_ratio(sole_xy, sole_h, motion.fps),
        "contact_precision": cs["precision"],
        "contact_recall": cs["recall"],
        "contact_frames": cs["n_reference"],
        "contact_error_mean_m": err,
        "locomotion_collision_frames": float(M.locomotion_collision_frames(
            res.furniture_depth, ref_user_depth, user_contact)),
        "accel_mean": sm["accel_mean"],
        "jerk_mean": sm["jerk_mean"],
        "jerk_max": sm["jerk_max"],
        "step_length_mean_m": float(steps.mean()) if steps.size else None,
        "steps": float(steps.size),
        "room_exit_frames": exit_["frames"],
        "room_exit_max_m": exit_["max_m"],
    }


@dataclass(frozen=True, eq=False)
class UserSide:
    """What evaluation measures of the user alone (the same in every cell of a sweep's clip):
    the probe of the user in the local room, the reference and geometric contacts (F, 5)
    (object index, -1 none), their error, the frames in contact and the user's summary."""

    probe: ProbeResult
    ref: np.ndarray
    geo: np.ndarray
    contact: np.ndarray
    summary: dict[str, Any]
    room: np.ndarray | None


def user_side(user: Motion, local: Any, roles: Roles, labels: Any = None,
              physics: bool = False) -> UserSide:
    """Probe ``user`` in the ``local`` scene and compute its summary block (see evaluate)."""
    F = len(user)
    ur = probe_for(local, user.skeleton, roles).measure_motion(user, per_geom=False)
    user_geo = M.contacts_from_distance(ur.key_dist)
    if labels is not None:
        user_ref = M.contacts_from_labels(label_matrix(labels, F), ur.object_names)
    else:
        user_ref = user_geo
    user_err = M.contact_error(user_ref, dist=ur.key_dist)
    user_contact = (user_ref >= 0).any(axis=1)
    room = _room(local)
    s_user = _side(ur, user, roles, user_ref, user_geo, user_err, np.zeros(F), user_contact,
                   room)
    if physics:
        s_user.update(root_residual(probe_for(local, user.skeleton, roles), user).summary())
    return UserSide(ur, user_ref, user_geo, user_contact, s_user, room)


_USER_SIDES: OrderedDict[tuple, UserSide] = OrderedDict()
USER_SIDE_CACHE_SIZE = 4  # clips of a sweep in one worker; a long clip's arrays are big


def cached_user_side(user: Motion, local: Any, roles: Roles, labels: Any = None,
                     physics: bool = False) -> UserSide:
    """:func:`user_side`, computed once per process for the same content (the local scene's
    MJCF, the motion's frames, roles, labels and ``physics``) and then reused: every cell of a
    sweep's clip measures the same user in the same room. Keys are content hashes, so a clip
    or scene changed in place is measured anew."""
    lab = None if labels is None else hashlib.sha1(
        "\x1f".join(label_matrix(labels, len(user)).ravel().tolist()).encode()).hexdigest()
    key = (scene_key(local), motion_key(user), repr(roles), lab, bool(physics))
    hit = _USER_SIDES.get(key)
    if hit is not None:
        _USER_SIDES.move_to_end(key)
        return hit
    side = _USER_SIDES[key] = user_side(user, local, roles, labels, physics)
    while len(_USER_SIDES) > USER_SIDE_CACHE_SIZE:
        _USER_SIDES.popitem(last=False)
    return side


def evaluate(user: Motion, avatar: Motion, pair: Any, roles: Roles, labels: Any = None,
             targets: np.ndarray | None = None, timing_ms: np.ndarray | None = None,
             physics: bool = False, reuse_user: bool = False) -> EvalResult:
    """Probe ``user`` in ``pair.local`` and ``avatar`` in ``pair.remote``; metrics of both.

    ``labels``: per-frame contact object per key joint (see :func:`label_matrix`);
    ``targets`` (F, 5, 3): F_O targets of the key joints (NaN where none) for the avatar's
    contact error (else its distance to the remote object surface); ``timing_ms`` (F,)
    adapter time per frame, summarised into the avatar block; ``physics``: also the root
    residual (bench.probe.residual, ~0.2 ms/frame per side) as root_force_* / root_torque_median.
    ``reuse_user``: take the user side from the per-process cache (:func:`cached_user_side`:
    sweeps, whose cells share a clip and a local room); the numbers are the same.
    """
    if len(user) != len(avatar):
        raise BenchError(f"evaluate: user has {len(user)} frames, avatar {len(avatar)}")
    if user.skeleton.n_joints != avatar.skeleton.n_joints:
        raise BenchError("evaluate: user and avatar skeletons differ in joint count")
    F = len(user)
    us = (cached_user_side if reuse_user else user_side)(user, pair.local, roles, labels, physics)
    ur, user_ref, user_contact = us.probe, us.ref, us.contact
    ar = probe_for(pair.remote, avatar.skeleton, roles).measure_motion(avatar, per_geom=False)
    lnames, rnames = ur.object_names, ar.object_names
    to_remote = np.array([rnames.index(n) if n in rnames else -1 for n in lnames] + [-1])
    avatar_ref = to_remote[np.where(user_ref >= 0, user_ref, len(lnames))]
    avatar_geo = M.contacts_from_distance(ar.key_dist)
    key = roles.key_joints()
    if targets is not None:
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (F, 5, 3):
            raise BenchError(f"evaluate: targets must be ({F}, 5, 3), got {targets.shape}")
        avatar_err = M.contact_error(avatar_ref, pos=ar.joint_pos[:, key], targets=targets)
    else:
        avatar_err = M.contact_error(avatar_ref, dist=ar.key_dist)

    s_user = dict(us.summary)
    s_av = _side(ar, avatar, roles, avatar_ref, avatar_geo, avatar_err, ur.furniture_depth,
                 user_contact, _room(pair.remote))
    su, sa = s_user["step_length_mean_m"], s_av["step_length_mean_m"]
    s_av["step_length_ratio"] = None if su is None or sa is None else M.ratio(sa, su)
    jump = M.joint_step_excess(ar.joint_pos, ur.joint_pos, avatar.fps)
    s_av["joint_step_excess_max_m"] = jump["max_m"]
    s_av["joint_step_excess_frame"] = jump["frame"]
    if physics:

        s_av.update(root_residual(probe_for(pair.remote, avatar.skeleton, roles),
                                  avatar).summary())
    if timing_ms is not None:
        t = M.timing_summary(timing_ms)
        s_av["adapter_ms_median"], s_av["adapter_ms_p99"] = t["median_ms"], t["p99_ms"]

    per_frame: dict[str, np.ndarray] = {
        "user_pen_furniture_m": ur.furniture_depth, "avatar_pen_furniture_m": ar.furniture_depth,
        "user_lowest_m": ur.lowest, "avatar_lowest_m": ar.lowest,
    }
    for k, name in enumerate(KEY_JOINTS):
        per_frame[f"user_contact_{name}"] = _names_of(user_ref[:, k], lnames)
        per_frame[f"avatar_contact_{name}"] = _names_of(avatar_geo[:, k], rnames)
        near = ar.key_dist[:, k].min(axis=1) if len(rnames) else np.full(F, ar.distmax)
        per_frame[f"avatar_dist_{name}_m"] = near
    return EvalResult({"avatar": s_av, "user": s_user}, per_frame)
