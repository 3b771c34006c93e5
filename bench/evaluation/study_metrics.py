"""Metrics of the paper's parameter studies (Sec. 9.4, Figs. 11, 15, 16), per clip.

- heading error (Fig. 15, beta study), degrees: per frame, the unsigned angle between the avatar's
  facing direction (root rotation applied to the pelvis forward axis of adapter.targets, projected
  on the floor) and the *exactly* mapped user direction ``J_FP(p0) @ d_user``: the Jacobian of the
  floor map at the user's root applied to the user's floor-projected forward direction. The
  adapter's reference point ``F_P(p0 + beta d) - F_P(p0)`` is a finite-difference approximation of
  ``beta J_FP(p0) d``, so the error grows with beta where F_P bends (Sec. 9.4). All frames count.
- root reaction onset (Fig. 11, delta_root study), metres: for each approach of the user's root to
  an object, the user's root-to-object signed distance at the first frame where the avatar root
  leaves its locomotion target F_P (``targets_P[0]``, xy) by more than ``ONSET_DEPARTURE_M``.
- foot overlap (Fig. 16), fraction of frames: the two ankle joints closer than
  ``FOOT_OVERLAP_M`` horizontally; the avatar block also gets the excess over the user.

What depends on the user alone (its facing directions, its root's distances to the local
objects, its foot overlap) is computed once per process for the same content and reused
(:func:`user_study`): every cell of a sweep's clip measures the same user in the same room.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from adapter.motion.rotations import quat_to_mat
from adapter.motion.skeleton import Motion, Skeleton
from adapter.targets import forward_axis_local
from bench.probe.cache import motion_key, scene_key

ONSET_DEPARTURE_M = 0.01  # Fig. 11 metric: avatar root this far (xy) from F_P target = reacting
APPROACH_NEAR_M = 0.5  # an approach ends at a minimum of the root-object distance below this
APPROACH_NOISE_M = 0.03  # rises above the running minimum smaller than this (turning on the
# spot, sway) do not end an approach
FOOT_OVERLAP_M = 0.10  # Fig. 16 metric: ankles closer than this (xy) count as overlapping


def rest_positions(skeleton: Skeleton) -> np.ndarray:
    """Joint positions (J, 3) of the rest pose (identity rotations, root at the origin)."""
    pos = np.zeros((skeleton.n_joints, 3))
    for j, p in enumerate(skeleton.parents):
        if p >= 0:
            pos[j] = pos[p] + np.asarray(skeleton.offsets[j], float)
    return pos


def floor_directions(R_root: np.ndarray, fwd_local: np.ndarray) -> np.ndarray:
    """Unit xy facing directions (F, 2) of root rotations (F, 3, 3); NaN where facing up/down."""
    d = (R_root @ fwd_local)[:, :2]
    n = np.linalg.norm(d, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 1e-6, d / n, np.nan)


def mapped_directions(floor_map: Any, root_pos: np.ndarray, d_user: np.ndarray) -> np.ndarray:
    """Exactly mapped user directions (F, 2): J_FP(p0) @ d_user, normalised (NaN if degenerate)."""
    J = np.asarray(floor_map.jacobian(np.asarray(root_pos, float)), float)[:, :2, :2]
    d = np.einsum("fij,fj->fi", J, np.nan_to_num(d_user))
    n = np.linalg.norm(d, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(n > 1e-9, d / n, np.nan)
    out[np.isnan(d_user).any(axis=1)] = np.nan
    return out


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unsigned angle (F,) in degrees between unit xy directions a and b (F, 2)."""
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = (a * b).sum(axis=1)
    return np.degrees(np.abs(np.arctan2(cross, dot)))


def facing_directions(motion: Motion, root: int, hips: tuple[int, int]) -> np.ndarray:
    """Unit xy facing directions (F, 2) of a motion's root (the pelvis forward axis of
    adapter.targets); NaN where it faces up or down."""
    rest = rest_positions(motion.skeleton)
    fwd = forward_axis_local(rest[hips[0]], rest[hips[1]])
    return floor_directions(quat_to_mat(np.asarray(motion.rotations[:, root], float)), fwd)


def heading_errors_deg(user: Motion, avatar: Motion, floor_map: Any, root: int,
                       hips: tuple[int, int], d_user: np.ndarray | None = None) -> np.ndarray:
    """Per-frame heading error (F,) in degrees (module docstring); NaN where undefined.
    ``d_user``: the user's :func:`facing_directions` if known."""
    if d_user is None:
        d_user = facing_directions(user, root, hips)
    d_av = facing_directions(avatar, root, hips)
    d_map = mapped_directions(floor_map, np.asarray(user.root_pos, float), d_user)
    return angle_between_deg(d_av, d_map)


def turning_points(dist: np.ndarray, noise_m: float = APPROACH_NOISE_M
                   ) -> list[tuple[int, str]]:
    """Alternating maxima and minima ``(frame, "max" | "min")`` of a trace (F,), with hysteresis:
    an extremum counts once the trace has moved ``noise_m`` away from it."""
    d = np.asarray(dist, float)
    out: list[tuple[int, str]] = []
    state, hi, lo = "", 0, 0
    for t in range(1, len(d)):
        if state != "down":
            hi = t if d[t] > d[hi] else hi
        if state != "up":
            lo = t if d[t] < d[lo] else lo
        if state != "down" and d[t] < d[hi] - noise_m:
            out.append((hi, "max"))
            state, lo = "down", t
        elif state != "up" and d[t] > d[lo] + noise_m:
            out.append((lo, "min"))
            state, hi = "up", t
    if state == "down":
        out.append((lo, "min"))
    return out


def approaches(dist: np.ndarray, near_m: float = APPROACH_NEAR_M,
               noise_m: float = APPROACH_NOISE_M) -> list[tuple[int, int]]:
    """Approach windows ``(start, end)`` (inclusive frames) of one distance trace (F,): from a
    maximum (or the first frame) to the next minimum, when that minimum is below ``near_m``."""
    d = np.asarray(dist, float)
    out: list[tuple[int, int]] = []
    start = 0
    for t, kind in turning_points(d, noise_m):
        if kind == "max":
            start = t
        elif d[t] < near_m and t > start:
            out.append((start, t))
    return out


def onset_distances(user_root_sd: np.ndarray, departure: np.ndarray,
                    closest: np.ndarray | None = None, threshold_m: float = ONSET_DEPARTURE_M,
                    near_m: float = APPROACH_NEAR_M) -> list[float]:
    """Root reaction onsets (m): per approach, the user's distance when the avatar reacts.

    ``user_root_sd`` (F, n_objects): the user's root-to-object signed distances; ``departure``
    (F,): avatar root xy distance from its F_P target; ``closest`` (F,) int: index of the object
    the adapter found closest (-1 none), so a reaction to another object is not attributed to this
    approach (None: every frame counts). In each approach window (``approaches``) the onset is the
    first frame whose departure exceeds ``threshold_m`` after a frame that did not (a window that
    starts already departed needs a return first); approaches without one give nothing.
    """
    sd = np.asarray(user_root_sd, float).reshape(len(departure), -1)
    dep = np.asarray(departure, float)
    own = None if closest is None else np.asarray(closest)
    out: list[float] = []
    for k in range(sd.shape[1]):
        for s, e in approaches(sd[:, k], near_m):
            armed = s > 0 and dep[s - 1] <= threshold_m
            for t in range(s, e + 1):
                if dep[t] <= threshold_m:
                    armed = True
                elif armed and (own is None or own[t] == k):
                    out.append(float(sd[t, k]))
                    break
    return out


def foot_overlap(foot_xy: np.ndarray, threshold_m: float = FOOT_OVERLAP_M) -> np.ndarray:
    """Per-frame flags (F,): the two ankles (F, 2, 2 or 3) closer than ``threshold_m`` in xy."""
    f = np.asarray(foot_xy, float)[..., :2]
    return np.linalg.norm(f[:, 0] - f[:, 1], axis=1) < threshold_m


def _nanmean(v: Sequence[float] | np.ndarray) -> float | None:
    """Mean of the finite values; None (undefined, "n/a") when there is none."""
    a = np.asarray(v, float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else None


@dataclass(frozen=True, eq=False)
class UserStudy:
    """The user's part of the study metrics: facing directions (F, 2), root-to-object signed
    distances (F, n_objects) in the local room (None without objects) and foot overlap."""

    d_user: np.ndarray
    root_sd: np.ndarray | None
    foot_overlap_frac: float


_USER_STUDIES: OrderedDict[tuple, UserStudy] = OrderedDict()
USER_STUDY_CACHE_SIZE = 4  # clips of a sweep in one worker


def user_study(user: Motion, local: Any, roles: Any) -> UserStudy:
    """:class:`UserStudy` of ``user`` in the ``local`` scene, once per process per content
    (the motion's frames, the scene's MJCF, the roles): keys are content hashes, so a clip or
    scene changed in place is measured anew."""
    key = (motion_key(user), scene_key(local), repr(roles))
    hit = _USER_STUDIES.get(key)
    if hit is not None:
        _USER_STUDIES.move_to_end(key)
        return hit
    names = tuple(local.object_names)
    sd = None
    if names:
        sd = np.asarray(local.signed_distance(np.asarray(user.root_pos, float)), float)
        sd = sd.reshape(len(user), len(names))
    ov = float(foot_overlap(user.positions(list(roles.foot))).mean())
    hit = _USER_STUDIES[key] = UserStudy(facing_directions(user, roles.root, roles.hip), sd, ov)
    while len(_USER_STUDIES) > USER_STUDY_CACHE_SIZE:
        _USER_STUDIES.popitem(last=False)
    return hit


def study_metrics(user: Motion, avatar: Motion, diagnostics: Sequence[Any], pair: Any,
                  roles: Any, floor_map: Any) -> dict[str, dict[str, float | None]]:
    """``{"avatar": {...}, "user": {...}}`` blocks of the study metrics (module docstring).

    ``diagnostics``: the method's per-frame records (``targets_P``, ``closest_object``), a
    sequence of frames or bench.methods.runner.FrameRecords (read as arrays).

    avatar: ``heading_error_mean_deg``, ``heading_error_max_deg``, ``root_onset_distance_m``
    (mean over approaches, None if none), ``root_onset_count`` (both None for a method that gives
    no ``targets_P``: its departure from F_P is undefined), ``foot_overlap_frac`` and
    ``foot_overlap_excess_frac`` (avatar minus user); user: ``foot_overlap_frac``.
    """
    us = user_study(user, pair.local, roles)
    he = heading_errors_deg(user, avatar, floor_map, roles.root, roles.hip, us.d_user)
    rows = getattr(diagnostics, "targets_P", None)  # bench.methods.runner.FrameRecords
    if isinstance(rows, np.ndarray):
        tP = rows[:, 0]
        closest_of = diagnostics.closest_object
    else:
        tP = np.stack([np.asarray(d.targets_P[0], float) for d in diagnostics])
        closest_of = [d.closest_object for d in diagnostics]
    dep = np.linalg.norm(np.asarray(avatar.root_pos, float)[:, :2] - tP[:, :2], axis=1)
    names = tuple(pair.local.object_names)
    has_targets = bool(np.isfinite(tP[:, :2]).any())  # a method without F_P targets: n/a
    if names and has_targets:
        index = {n: i for i, n in enumerate(names)}
        closest = np.array([index.get(c, -1) for c in closest_of])
        onsets = onset_distances(us.root_sd, dep, closest)
    else:
        onsets = []
    ov_user = us.foot_overlap_frac
    ov_av = float(foot_overlap(avatar.positions(list(roles.foot))).mean())
    return {
        "avatar": {
            "heading_error_mean_deg": _nanmean(he),
            "heading_error_max_deg": float(np.nanmax(he)) if np.isfinite(he).any() else None,
            "root_onset_distance_m": _nanmean(onsets),
            "root_onset_count": float(len(onsets)) if has_targets else None,
            "foot_overlap_frac": ov_av,
            "foot_overlap_excess_frac": ov_av - ov_user,
        },
        "user": {"foot_overlap_frac": ov_user},
    }


def add_study_metrics(metrics: dict[str, Any], user: Motion, avatar: Motion,
                      diagnostics: Sequence[Any], pair: Any, roles: Any, floor_map: Any) -> None:
    """Merge :func:`study_metrics` into a metrics.json dict's ``avatar`` and ``user`` blocks."""
    for side, block in study_metrics(user, avatar, diagnostics, pair, roles, floor_map).items():
        metrics[side].update(block)
