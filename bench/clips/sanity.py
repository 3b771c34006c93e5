"""Clip sanity report: what a mocap clip contains and what is wrong with it, before it is used.

``inspect_motion(motion, info) -> SanityReport``: frames, rate, units, floor height (from the
stance feet) and the grounding shift, root path length and signed heading change, detected
contacts (feet on the floor or on a raised surface, hands still, sitting) and anomalies (joint
angles beyond human range, sudden flips, bone-length drift, NaNs, frozen channels), each with
file frame ranges. ``ground_motion(motion)`` shifts a clip rigidly so its floor is at z = 0
(CMU floors are off by 2-6 cm in 07_01, 08_01, 08_04: ../shared/paper/NOTES.md, real-data caveats).

Conventions: world z up, metres. Heading is the direction of travel of the root seen from
above; positive change = counter-clockwise = a left turn (for the CMU files, read with
file (x, y, z) -> world (x, -z, y), this is a turn toward file +X, the subject's left).
Frame numbers are the file's own: ``info.first_frame`` is the file frame of motion index 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from adapter.errors import AdapterError, MotionError
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion, Skeleton, end_site_positions, fk
from bench.clips import signals
from bench.clips.load import ClipInfo, load_clip

#: frames per FK block of the inspection (bounded memory on long clips)
FK_BLOCK_FRAMES = 4096

__all__ = ["ClipInfo", "Event", "SanityConfig", "SanityReport", "ground_motion",
           "inspect_motion", "load_clip"]


@dataclass(frozen=True)
class SanityConfig:
    """Thresholds of the report (not from the paper: conventions of mocap cleaning, see notes)."""

    stance_speed: float = 0.25  # m/s: a foot point slower than this may be in contact
    foot_clearance_m: float = 0.02  # lowest foot joint/End Site (toe centre line) above its floor
    floor_tol: float = 0.05  # m: lowest foot point within this of the floor = on the floor
    min_contact_s: float = 0.1  # s: shortest contact reported
    hand_still_speed: float = 0.1  # m/s
    min_hand_still_s: float = 0.5  # s
    sit_height_ratio: float = 0.7  # pelvis below this fraction of its standing height = low
    sit_speed: float = 0.3  # m/s: pelvis slower than this while low = sitting
    min_sit_s: float = 0.3  # s
    flip_deg: float = 90.0  # local rotation change between adjacent frames = a flip
    knee_flex_max_deg: float = 160.0  # knee flexion beyond this is not human
    knee_hyperext_deg: float = 10.0  # knee bent backwards beyond this
    elbow_flex_max_deg: float = 165.0
    bone_drift_m: float = 1e-3  # bone length change beyond this = drift
    frozen_deg: float = 1e-4  # a joint whose rotation never moves more than this is frozen
    heading_window_s: float = 0.5  # chord duration (about one step) for the travel direction
    heading_min_speed: float = 0.25  # m/s: slower chords do not define a direction


@dataclass(frozen=True)
class Event:
    """A contact or an anomaly over file frames ``start..end`` (inclusive)."""

    kind: str
    joint: str
    start: int
    end: int
    value: float  # height (m) for contacts, the offending magnitude for anomalies
    detail: str = ""

    def __str__(self) -> str:
        span = f"{self.start}" if self.start == self.end else f"{self.start}-{self.end}"
        return f"{self.kind:<14} {self.joint:<12} frames {span:<9} {self.detail}"


@dataclass(frozen=True)
class SanityReport:
    """The clip's summary; ``to_dict()`` is JSON-able."""

    path: str
    fmt: str
    frames: int
    fps: float
    duration_s: float
    first_frame: int
    units: str
    scale_m_per_unit: float
    floor_z: float  # m, estimated floor height in the clip's world frame
    grounding_offset_m: float  # z shift that puts the floor at 0 (= -floor_z)
    standing_pelvis_m: float  # pelvis height above the feet in the rest pose
    pelvis_min_m: float  # lowest pelvis height above the floor
    root_path_m: float
    heading_change_deg: float | None  # signed, + = left (CCW from above); None if no travel
    contacts: tuple[Event, ...] = ()
    anomalies: tuple[Event, ...] = ()
    notes: tuple[str, ...] = field(default_factory=tuple)
    up_axis: str = "y"  # the file's up axis ("y" | "z")
    roles: dict | None = None  # adapter.motion.roles.REPORT_ROLES -> joint name(s) or None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["contacts"] = [asdict(e) for e in self.contacts]
        d["anomalies"] = [asdict(e) for e in self.anomalies]
        d["notes"] = list(self.notes)
        return d

    def anomalies_of(self, kind: str) -> list[Event]:
        return [e for e in self.anomalies if e.kind == kind]

    def contacts_of(self, kind: str) -> list[Event]:
        return [e for e in self.contacts if e.kind == kind]

    def format(self) -> str:
        """Human-readable report (what ``avatar-bench inspect`` prints)."""
        h = "n/a" if self.heading_change_deg is None else f"{self.heading_change_deg:+.1f} deg"
        lines = [
            f"clip      {self.path} ({self.fmt})",
            f"frames    {self.frames} at {self.fps:g} fps = {self.duration_s:.2f} s "
            f"(file frames {self.first_frame}-{self.first_frame + self.frames - 1})",
            f"units     {self.units} (scale {self.scale_m_per_unit:.6g} m/unit), "
            f"{self.up_axis} up",
            f"floor     z = {self.floor_z:+.4f} m -> grounding offset "
            f"{self.grounding_offset_m:+.4f} m",
            f"pelvis    standing {self.standing_pelvis_m:.3f} m, lowest {self.pelvis_min_m:.3f} m "
            "above floor",
            f"root path {self.root_path_m:.2f} m, heading change {h} (+ = left)",
            f"contacts  {len(self.contacts)}",
        ]
        lines += [f"  {e}" for e in self.contacts]
        frozen = [e.joint for e in self.anomalies if e.kind == "frozen"]
        other = [e for e in self.anomalies if e.kind != "frozen"]
        lines.append(f"anomalies {len(other)}" + (f" (+ frozen: {', '.join(frozen)})"
                                                   if frozen else ""))
        lines += [f"  {e}" for e in other]
        if self.roles is not None:
            r = self.roles
            lines.insert(2, "roles     " + ", ".join(
                f"{k} {'/'.join(v) if isinstance(v, list) else (v or '-')}" for k, v in r.items()))
        lines += [f"note      {n}" for n in self.notes]
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# body parts


@dataclass(frozen=True)
class _Parts:
    """Joint indices the report needs, from adapter.motion.roles when it knows the skeleton."""

    root: int
    feet: dict[str, tuple[int, ...]]  # side -> (ankle, toe...) joint indices
    roles: object  # adapter.motion.roles.Roles, or None (feet/hands by name only)
    hands: dict[str, int]
    hips: dict[str, int] = field(default_factory=dict)
    knees: dict[str, int] = field(default_factory=dict)
    shoulders: dict[str, int] = field(default_factory=dict)
    elbows: dict[str, int] = field(default_factory=dict)


def _side(name: str) -> str | None:
    n = name.lower()
    if n.startswith("left") or (n[:1] == "l" and not n.startswith("low")):
        return "left"
    if n.startswith("right") or n[:1] == "r":
        return "right"
    return None


def _parts(skel: Skeleton) -> tuple[_Parts, str]:
    try:
        r = roles_for(skel)
        feet = {}
        for k, side in enumerate(("left", "right")):
            toe = r.toe[k] if r.toe is not None else None
            feet[side] = tuple(j for j in (r.foot[k], toe) if j is not None)
        sides = ("left", "right")
        return _Parts(r.root, feet, r, dict(zip(sides, r.hand, strict=True)),
                      dict(zip(sides, r.hip, strict=True)), dict(zip(sides, r.knee, strict=True)),
                      dict(zip(sides, r.shoulder, strict=True)),
                      dict(zip(sides, r.elbow, strict=True))), f"roles preset {r.preset}"
    except AdapterError as e:
        why = str(e)
    feet: dict[str, list[int]] = {"left": [], "right": []}
    hands: dict[str, int] = {}
    for j, n in enumerate(skel.names):
        s, low = _side(n), n.lower()
        if s and ("foot" in low or "toe" in low or "ankle" in low):
            feet[s].append(j)
        if s and "hand" in low and "index" not in low and s not in hands:
            hands[s] = j
    if not feet["left"] or not feet["right"]:
        raise MotionError(f"inspect: no foot joints found in skeleton ({', '.join(skel.names)})")
    return (_Parts(0, {k: tuple(v) for k, v in feet.items()}, None, hands),
            f"no humanoid roles ({why}): feet/hands by name, joint-range checks skipped")


# ---------------------------------------------------------------------------------------------
# helpers on arrays




def _positions_and_feet(skel: Skeleton, parts: _Parts, root_pos: np.ndarray, rots: np.ndarray,
                        block: int = FK_BLOCK_FRAMES) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """World joint positions (F, J, 3) and the foot points (:func:`_foot_points`), by FK of
    ``block`` frames at a time: a long clip's (F, J, 3, 3) joint rotations are never all held."""
    F = len(root_pos)
    pos = np.empty((F, skel.n_joints, 3))
    feet: dict[str, np.ndarray] = {}
    for a in range(0, F, block):
        p, r = fk(skel, root_pos[a:a + block], rots[a:a + block])
        pos[a:a + block] = p
        for side, pts in _foot_points(skel, parts, p, r).items():
            feet.setdefault(side, np.empty((F,) + pts.shape[1:]))[a:a + block] = pts
    return pos, feet


def _quat_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    dot = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def _foot_points(skel: Skeleton, parts: _Parts, pos: np.ndarray, rot: np.ndarray
                 ) -> dict[str, np.ndarray]:
    """side -> (F, K, 3): the foot joints and their End Sites (toe tips)."""
    ends = end_site_positions(skel, rot, pos)
    out = {}
    for side, joints in parts.feet.items():
        pts = [pos[:, j] for j in joints] + [ends[j] for j in joints if j in ends]
        out[side] = np.stack(pts, axis=1)
    return out


def _foot_low(points: np.ndarray, fps: float, max_speed: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per frame, over a foot's points (F, K, 3): lowest height (F,), lowest height among the
    points slower than ``max_speed`` (F,; +inf when none is), and whether any point is slow."""
    h = points[..., 2]
    slow = signals.speed(points, fps) < max_speed  # (F, K)
    h_slow = np.where(slow, h, np.inf).min(axis=1)
    return h.min(axis=1), h_slow, slow.any(axis=1)


def _flip_ranges(motion: Motion, cfg: SanityConfig) -> list[tuple[int, int, int, float]]:
    """(joint, start, end, jump_deg): a joint's local rotation jumps > flip_deg between adjacent
    frames; the range runs from the first flipped frame until it comes back within flip_deg of
    its pre-flip rotation (or the clip ends)."""
    q = motion.rotations
    if len(motion) < 2:
        return []
    jump = _quat_angle_deg(q[1:], q[:-1])  # (F-1, J)
    out = []
    for j in np.unique(np.nonzero(jump > cfg.flip_deg)[1]):
        events = np.nonzero(jump[:, j] > cfg.flip_deg)[0] + 1  # frames that differ from previous
        i = 0
        while i < len(events):
            s = int(events[i])
            ref = q[s - 1, j]
            away = _quat_angle_deg(q[s:, j], ref[None]) > cfg.flip_deg
            back = np.nonzero(~away)[0]
            e = s + (int(back[0]) - 1 if back.size else len(away) - 1)
            out.append((int(j), s, max(e, s), float(jump[s - 1, j])))
            i = int(np.searchsorted(events, e + 1, side="right"))  # skip the return
    return out


# ---------------------------------------------------------------------------------------------
# the report



def _floor(motion: Motion, feet: dict[str, np.ndarray], cfg: SanityConfig,
           exclude: np.ndarray | None) -> tuple[float, int]:
    lows: list[float] = []
    # runs have short stances with rolling feet: if no stance is found, relax once
    for speed, min_s in ((cfg.stance_speed, cfg.min_contact_s), (2 * cfg.stance_speed, 0.0)):
        min_len = max(1, int(round(min_s * motion.fps)))
        for pts in feet.values():
            _, h_slow, still = _foot_low(pts, motion.fps, speed)
            if exclude is not None:
                still &= ~exclude
            lows += [float(h_slow[s:e + 1].min()) for s, e in signals.runs(still, min_len)]
        if lows:
            break
    if not lows:  # no stance phase found (a jump, a very short clip): lowest foot point overall
        allh = np.concatenate([pts[..., 2].ravel() for pts in feet.values()])
        ok = np.isfinite(allh)
        low = float(np.min(allh[ok])) if ok.any() else cfg.foot_clearance_m
        return low - cfg.foot_clearance_m, 0
    return float(np.median(lows)) - cfg.foot_clearance_m, len(lows)


def _heading(root_xy: np.ndarray, fps: float, cfg: SanityConfig) -> float | None:
    """Signed change (deg, + = CCW = left) of the root's direction of travel, from chords of
    ``heading_window_s``; None when it never travels or reverses while stopped (a sit in
    place moves the pelvis back, then forward: no heading is defined across the stop)."""
    w = max(1, int(round(cfg.heading_window_s * fps)))
    if root_xy.shape[0] <= w:
        return None
    d = root_xy[w:] - root_xy[:-w]
    moving = np.linalg.norm(d, axis=1) > cfg.heading_min_speed * w / fps
    if moving.sum() < 2:
        return None
    raw = np.arctan2(d[moving, 1], d[moving, 0])
    step = np.angle(np.exp(1j * np.diff(raw)))
    if np.any(np.abs(step) > np.pi / 2):
        return None
    return float(np.degrees(step.sum()))


def _signed_knee(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, lateral: np.ndarray
                 ) -> np.ndarray:
    """Knee flexion (deg, (F,)): angle between thigh and shin; negative = bent backwards.

    With lateral = right hip -> left hip, (left, forward, up) is a left-handed triple, so for a
    normal flexion (thigh down-forward, shin down-back) thigh x shin points along +lateral."""
    t, s = knee - hip, ankle - knee
    c = np.cross(t, s)
    ang = np.degrees(np.arctan2(np.linalg.norm(c, axis=-1), np.sum(t * s, axis=-1)))
    sign = np.where(np.sum(c * lateral, axis=-1) >= 0, 1.0, -1.0)
    return ang * sign


def inspect_motion(motion: Motion, info: ClipInfo | None = None,
                   config: SanityConfig | None = None) -> SanityReport:
    """Sanity report of ``motion`` (see the module docstring). Pure; prints nothing."""
    info = info or ClipInfo(path=motion.source)
    cfg = config or SanityConfig()
    skel, fps, F = motion.skeleton, motion.fps, len(motion)
    off = info.first_frame
    notes = list(info.notes)
    anomalies: list[Event] = []
    contacts: list[Event] = []

    finite = np.isfinite(motion.root_pos).all(axis=1) & np.isfinite(motion.rotations).all(
        axis=(1, 2))
    for s, e in signals.runs(~finite):
        anomalies.append(Event("nan", "*", s + off, e + off, float(e - s + 1),
                               f"{e - s + 1} frame(s) with NaN/inf values"))
    root_pos, rots = motion.root_pos, motion.rotations
    if not finite.all():  # hold the last finite frame over NaN frames (no artificial jumps)
        if not finite.any():
            raise MotionError(f"inspect {motion.source}: every frame has NaN/inf values")
        idx = np.maximum.accumulate(np.where(finite, np.arange(F), -1))
        idx = np.where(idx < 0, int(np.argmax(finite)), idx)
        root_pos, rots = root_pos[idx], rots[idx]
    clean = Motion(skel, fps, root_pos, rots, motion.source)
    parts, how = _parts(skel)
    pos, feet = _positions_and_feet(skel, parts, root_pos, rots)
    notes.append(how)

    # flips first: their frames are kept out of the floor estimate
    flipped = ~finite.copy()
    for j, s, e, jump in _flip_ranges(clean, cfg):
        anomalies.append(Event("flip", skel.names[j], s + off, e + off, jump,
                               f"local rotation jumps {jump:.0f} deg in one frame"))
        if j in {jj for v in parts.feet.values() for jj in v} or skel.parents[j] < 0:
            flipped[s:e + 1] = True
    floor, n_steps = _floor(clean, feet, cfg, flipped)
    notes.append(f"floor from {n_steps} stance phase(s)")

    # frozen channels (the whole clip)
    if F > 1:
        dev = _quat_angle_deg(rots, rots[:1]).max(axis=0)
        for j in np.nonzero(dev < cfg.frozen_deg)[0]:
            anomalies.append(Event("frozen", skel.names[j], off, off + F - 1, float(dev[j]),
                                   "rotation constant over the clip"))

    # bone-length drift against the skeleton's rest offsets
    L0 = skel.bone_lengths()
    L = np.linalg.norm(pos[:, 1:] - pos[:, skel.parents[1:]], axis=-1)
    drift = np.abs(L - L0[1:])
    for j in np.nonzero(drift.max(axis=0) > cfg.bone_drift_m)[0]:
        for s, e in signals.runs(drift[:, j] > cfg.bone_drift_m):
            anomalies.append(Event("bone_drift", skel.names[j + 1], s + off, e + off,
                                   float(drift[s:e + 1, j].max()), "bone length changes"))

    if info.translation_drift_m > cfg.bone_drift_m:
        anomalies.append(Event("bone_drift", "*", off, off + F - 1, info.translation_drift_m,
                               f"translation channels change bone offsets by up to "
                               f"{info.translation_drift_m:.4f} m"))

    # joint ranges (needs roles)
    if parts.knees and parts.hips and parts.feet:
        lateral = pos[:, parts.hips["left"]] - pos[:, parts.hips["right"]]
        for side in ("left", "right"):
            k = _signed_knee(pos[:, parts.hips[side]], pos[:, parts.knees[side]],
                             pos[:, parts.feet[side][0]], lateral)
            for s, e in signals.runs(k > cfg.knee_flex_max_deg):
                anomalies.append(Event("joint_range", skel.names[parts.knees[side]], s + off,
                                       e + off, float(k[s:e + 1].max()),
                                       f"knee flexion up to {k[s:e + 1].max():.0f} deg"))
            for s, e in signals.runs(k < -cfg.knee_hyperext_deg):
                anomalies.append(Event("joint_range", skel.names[parts.knees[side]], s + off,
                                       e + off, float(-k[s:e + 1].min()),
                                       f"knee hyperextension {-k[s:e + 1].min():.0f} deg"))
    if parts.elbows and parts.shoulders and parts.hands:
        for side in ("left", "right"):
            sh, el, ha = (pos[:, parts.shoulders[side]], pos[:, parts.elbows[side]],
                          pos[:, parts.hands[side]])
            u, v = el - sh, ha - el
            a = np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1),
                                      np.sum(u * v, axis=-1)))
            for s, e in signals.runs(a > cfg.elbow_flex_max_deg):
                anomalies.append(Event("joint_range", skel.names[parts.elbows[side]], s + off,
                                       e + off, float(a[s:e + 1].max()),
                                       f"elbow flexion up to {a[s:e + 1].max():.0f} deg"))

    # contacts, heights relative to the estimated floor
    min_c = max(1, int(round(cfg.min_contact_s * fps)))
    for side, pts in feet.items():
        _, h_slow, _ = _foot_low(pts, fps, cfg.stance_speed)
        h = h_slow - floor  # +inf where no foot point is slow
        name = skel.names[parts.feet[side][0]]
        for s, e in signals.runs(h < cfg.floor_tol, min_c):
            contacts.append(Event("foot_floor", name, s + off, e + off,
                                  float(np.median(h[s:e + 1])), "foot point static on the floor"))
        for s, e in signals.runs(np.isfinite(h) & (h >= cfg.floor_tol), min_c):
            hm = float(np.median(h[s:e + 1]))
            contacts.append(Event("foot_raised", name, s + off, e + off, hm,
                                  f"lowest static foot point {hm:.2f} m above the floor"))
    for j in parts.hands.values():
        v = signals.speed(pos[:, j], fps)
        for s, e in signals.runs(v < cfg.hand_still_speed, max(1, int(round(cfg.min_hand_still_s * fps)))):
            hm = float(np.median(pos[s:e + 1, j, 2]) - floor)
            contacts.append(Event("hand_still", skel.names[j], s + off, e + off, hm,
                                  f"hand still at {hm:.2f} m"))
    rest_pos, rest_rot = fk(skel, np.zeros(3), np.tile([1.0, 0, 0, 0], (skel.n_joints, 1)))
    rest_feet = _foot_points(skel, parts, rest_pos[None], rest_rot[None])
    standing = float(rest_pos[parts.root, 2] - min(v[..., 2].min() for v in rest_feet.values()))
    pelvis_h = pos[:, parts.root, 2] - floor
    # a rest pose need not stand (bones along x): then the pelvis height of standing frames
    standing = max(standing, float(np.percentile(pelvis_h, 90)) if F else 0.0)
    low = (pelvis_h < cfg.sit_height_ratio * standing) & (signals.speed(pos[:, parts.root], fps)
                                                          < cfg.sit_speed)
    for s, e in signals.runs(low, max(1, int(round(cfg.min_sit_s * fps)))):
        hm = float(pelvis_h[s:e + 1].min())
        contacts.append(Event("sitting", skel.names[parts.root], s + off, e + off, hm,
                              f"pelvis low and static, lowest {hm:.2f} m above floor"))
    contacts.sort(key=lambda e: (e.start, e.kind))
    anomalies.sort(key=lambda e: (e.kind == "frozen", e.start, e.kind, e.joint))

    xy = root_pos[:, :2]
    path = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if F > 1 else 0.0
    return SanityReport(
        path=info.path or motion.source, fmt=info.fmt, frames=F, fps=float(fps),
        duration_s=float(motion.duration), first_frame=off, units=info.units,
        scale_m_per_unit=float(info.scale), floor_z=floor, grounding_offset_m=-floor,
        standing_pelvis_m=standing, pelvis_min_m=float(pelvis_h.min()) if F else 0.0,
        root_path_m=path, heading_change_deg=_heading(xy, fps, cfg),
        contacts=tuple(contacts), anomalies=tuple(anomalies), notes=tuple(notes),
        up_axis=info.up_axis,
        roles=parts.roles.report(skel) if parts.roles is not None else None)


def ground_motion(motion: Motion, floor_z: float | None = None) -> tuple[Motion, float]:
    """The clip shifted rigidly (root z) so its floor is at z = 0, and the shift (m) applied.

    The floor is the report's estimate (flipped-foot frames excluded) unless ``floor_z`` is given.
    """
    if floor_z is None:
        floor_z = inspect_motion(motion).floor_z
    root = motion.root_pos.copy()
    root[:, 2] -= floor_z
    return (Motion(motion.skeleton, motion.fps, root, motion.rotations.copy(),
                   f"{motion.source} grounded ({-floor_z:+.4f} m)"), -float(floor_z))
