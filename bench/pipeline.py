"""One adaptation run in memory: load -> adapt frame by frame -> probe both rooms -> metrics.

`adapt`, `demo`, `sweep` and `corpus` all go through :func:`adapt_clip`, so a number in a sweep
table is the number `adapt` writes to metrics.json for the same inputs.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from adapter.config import AdapterConfig
from adapter.mapping.space import SpaceMapping
from adapter.motion.resample import resample
from adapter.motion.roles import KEY_JOINTS, roles_for
from adapter.motion.skeleton import Motion
from bench.clips.checks import check_duration, check_rate, check_roots, far_frames
from bench.clips.load import ReadOptions
from bench.clips.load import load_clip as read_clip
from bench.clips.placement import check_placement, move_on_floor, place_in_room
from bench.clips.sanity import ground_motion, inspect_motion
from bench.clips.signals import glitches
from bench.errors import BenchError
from bench.evaluation.evaluate import evaluate
from bench.evaluation.study_metrics import add_study_metrics
from bench.io import check_input, check_text
from bench.methods import run_method
from bench.motion_gen.generator import default_clip as _default
from bench.motion_gen.labels import read_labels
from mjcf_scenes.loader import load_pair, pair_dir

MSG_UNKNOWN_OVERRIDE = ("config: delta_overrides names {names}, not an object of pair {pair} "
                        "(objects: {objects})")


@dataclass
class LoadedClip:
    """A user motion ready for the adapter: grounded, T-pose dropped, with what was done to it."""

    motion: Motion  # finite everywhere (NaN frames of the file held at the last good frame)
    labels: Any = None  # bench.motion_gen.labels.Labels or None
    name: str = ""
    notes: dict[str, Any] = field(default_factory=dict)
    stream: Motion | None = None  # the frames as the file gave them, NaNs included, if any
    info: Any = None  # bench.clips.load.ClipInfo of a file clip (units, axes, the BVH layout)

    @property
    def adapter_input(self) -> Motion:
        """What the online adapter is fed: the raw stream (it holds and flags bad frames)."""
        return self.stream if self.stream is not None else self.motion


@dataclass
class AdaptResult:
    avatar: Motion
    diagnostics: list
    metrics: dict[str, Any]
    per_frame: dict[str, np.ndarray]


def load_clip(path: str | os.PathLike, asf: str | None = None, fps: float | None = None,
              keep_rest: bool = False, ground: bool = True, amc_fps: float = 120.0,
              options: ReadOptions | None = None) -> LoadedClip:
    """Load a BVH (or AMC with ``asf``) as the adapter's user stream, with labels if beside it.

    A rest pose at frame 0 (CMU) is dropped unless ``keep_rest``. The clip's sanity report
    (bench.clips.sanity) rides along in ``notes["anomalies"]`` so a bad clip is never mistaken for a
    bad adapter. ``ground`` shifts a real clip rigidly so its stance feet are on z = 0 (CMU floors
    are off by 2-6 cm, NOTES.md); generated clips (labels beside them) are left as they are.
    An AMC without ``asf`` uses the subject's ASF beside it (``16_11.amc`` -> ``16.asf``).
    ``options`` (``--unit/--up/--height/--roles``) say how to read the file; None = detect.
    """

    path = check_input(path, "motion file")
    if path.suffix.lower() == ".amc":
        check_text(path, "AMC motion file")
    if path.suffix.lower() == ".amc" and not asf:
        guess = path.parent / (path.stem.split("_")[0] + ".asf")
        if not guess.exists():
            raise BenchError(f"{path}: an AMC file needs --asf SKELETON.asf")
        asf = str(guess)
    if asf:
        check_text(asf, "ASF skeleton file")
    raw, info = read_clip(path, asf=asf, fps=amc_fps, keep_rest=keep_rest, allow_nan=True,
                          options=options or ReadOptions())
    check_rate(raw, path)
    check_roots(raw, path)
    motion, bad = hold_bad_frames(raw)
    stream = raw if bad.any() else None
    notes: dict[str, Any] = {"format": info.fmt, "units": info.units,
                             "scale_m_per_unit": info.scale, "up_axis": info.up_axis,
                             "first_file_frame": info.first_frame}
    if info.notes:
        notes["read_notes"] = list(info.notes)
    if bad.any():
        notes["nan_frames"] = int(bad.sum())
    if not keep_rest and not path.with_suffix(".labels.csv").exists():

        lead, _ = glitches(motion)
        if lead:  # the cgspeed files blend out of the T-pose over their first frames
            motion = motion.drop_first(lead)
            stream = stream.drop_first(lead) if stream is not None else None
            notes["first_file_frame"] = info.first_frame + lead
            notes["dropped_blend_in_frames"] = lead
    if fps and abs(fps - motion.fps) > 1e-6:

        motion, stream = resample(motion, fps), None  # resampled frames are all held-filled
        notes["resampled_fps"] = fps
    check_duration(motion, path)
    labels = None
    lab_path = path.with_suffix(".labels.csv")
    if lab_path.exists():

        labels = read_labels(lab_path)
        if len(labels) != len(motion):
            raise BenchError(f"{lab_path}: {len(labels)} label rows for {len(motion)} frames")
    info = replace(info, first_frame=notes["first_file_frame"])  # frame numbers as in the file
    report = inspect_motion(stream if stream is not None else motion, info)
    notes["anomalies"] = [" ".join(str(e).split()) for e in report.anomalies
                          if e.kind != "frozen"]
    if ground and labels is None:

        motion, offset = ground_motion(motion, report.floor_z)
        if stream is not None:
            stream = ground_motion(stream, report.floor_z)[0]
        notes["ground_offset_m"] = float(offset)
    return LoadedClip(motion, labels, path.stem, notes, stream, info)


def hold_bad_frames(motion: Motion) -> tuple[Motion, np.ndarray]:
    """The clip with every bad frame (a NaN/inf value, or a root beyond 1 km:
    bench.clips.checks.FAR_ROOT_M) replaced by the last good one before it (leading bad frames
    by the first good one), and the mask (F,) of replaced frames: the user reference the probe
    measures, matching what the adapter holds online."""

    bad = ~(np.isfinite(motion.root_pos).all(axis=1)
            & np.isfinite(motion.rotations).all(axis=(1, 2))) | far_frames(motion)
    if not bad.any():
        return motion, bad
    good = np.flatnonzero(~bad)
    if len(good) == 0:
        raise BenchError(f"{motion.source}: every frame has NaN/inf values or a root beyond "
                         "1 km")
    src = np.maximum.accumulate(np.where(bad, -1, np.arange(len(bad))))
    src[src < 0] = good[0]
    held = Motion(motion.skeleton, motion.fps, motion.root_pos[src], motion.rotations[src],
                  motion.source)
    return held, bad


def place_clip(clip: LoadedClip, pair, mode: str = "auto") -> LoadedClip:
    """Move a real clip into the pair's local room only when it must (bench.clips.placement).

    ``mode``: "auto" (move only if the clip leaves the room or passes through furniture it does
    not rest on), "always", "none". Generated clips (with labels) were made for their room and
    are never moved. ``notes["placement"]`` records the check and any move (yaw, shift): it
    goes to metrics.json; the CLI prints it.
    """

    if mode == "none" or clip.labels is not None:
        return clip
    check = check_placement(clip.motion, pair.local)
    if mode == "auto" and not check.needs_move:
        notes = dict(clip.notes, placement={"moved": False, "reason": check.reason()})
        return replace(clip, notes=notes)
    motion, pl = place_in_room(clip.motion, pair.local)
    notes = dict(clip.notes, placement={"moved": True, "reason": check.reason() if mode == "auto"
                                        else "--place always",
                                        "yaw_deg": float(np.degrees(pl.yaw_rad)),
                                        "shift_m": [float(x) for x in pl.shift],
                                        "pivot_m": [float(x) for x in pl.pivot],
                                        "clearance_m": pl.clearance_m})
    stream = None
    if clip.stream is not None:

        stream = move_on_floor(clip.stream, pl.yaw_rad, np.asarray(pl.pivot), np.asarray(pl.shift))
    return LoadedClip(motion, clip.labels, clip.name, notes, stream, clip.info)


def prepare_clip(path: str | os.PathLike, pair, place: str = "auto", asf: str | None = None,
                 fps: float | None = None, options: ReadOptions | None = None) -> LoadedClip:
    """A clip file ready for the adapter in ``pair``: the path ``avatar-bench adapt`` takes.

    Reads it (units, up axis and roles detected, or ``options``: ``--unit/--up/--height/--roles``),
    drops a rest pose and blend-in, grounds it (:func:`load_clip`), checks its roles (RolesError
    naming the nearest joints) and only then places it in the local room (:func:`place_clip`,
    ``place`` "auto" | "always" | "none"). Warns (UserWarning) when the prepared user leaves the
    local room: the maps extrapolate beyond it.
    """
    clip = load_clip(path, asf=asf, fps=fps, options=options)
    roles_for(clip.motion.skeleton)  # roles and units before placement: their errors come first
    clip = place_clip(clip, pair, place)
    check = check_placement(clip.motion, pair.local)
    if check.leaves_room:
        clip.notes["leaves_local_room"] = check.reason()
        warnings.warn(f"{path}: the user leaves the local room of {pair.name} "
                      f"({check.reason()}); the maps extrapolate there", stacklevel=2)
    return clip


def placement_line(clip: LoadedClip) -> str | None:
    """The console line of a placement (None when the clip was not checked)."""
    pl = clip.notes.get("placement")
    if not pl:
        return None
    if not pl["moved"]:
        return f"placement: kept as captured ({pl['reason']})"
    x, y = pl["shift_m"]
    return (f"placement: moved into the local room, turned {pl['yaw_deg']:+.1f} deg about the "
            f"vertical through ({pl['pivot_m'][0]:.2f}, {pl['pivot_m'][1]:.2f}) m and shifted "
            f"to ({x:.2f}, {y:.2f}) m ({pl['reason']})")


def default_clip() -> tuple[LoadedClip, Any]:
    """The embedded default: the generated office clip and the office pair."""

    motion, labels, pair = _default()
    return LoadedClip(motion, labels, "office_default", {"generated": True}), pair


def load_pair_arg(arg: str | os.PathLike):
    """A scene pair from a folder or the name of a shipped pair."""

    p = Path(arg)
    if not p.exists():
        try:
            p = pair_dir(str(arg))
        except Exception as e:  # unknown name
            raise BenchError(
                f"{arg}: neither a pair folder nor a shipped pair name ({e})"
            ) from None
    return load_pair(p)


def adapt_clip(pair, clip: LoadedClip | Motion, labels=None, method: str = "tps", config=None,
               roles=None, physics: bool = False, reuse_user: bool = False) -> AdaptResult:
    """Adapt ``clip`` from ``pair.local`` to ``pair.remote`` with ``method`` and measure both sides.

    ``method`` is a registered name or MODULE:NAME (bench.methods); it gets ``config`` (an
    AdapterConfig, its ``fps`` set to the clip's rate) and the stream frame by frame, with the
    stream's fault handling (held, flagged frames; their one-line reports in
    ``metrics["method_faults"]``). ``physics`` adds the root residual of bench.probe.residual
    (force/torque MuJoCo's inverse dynamics needs at the root beyond what the contacts can give,
    N/kg) to both blocks, ~0.4 ms/frame. ``reuse_user``: the user's probe and metrics come from
    the per-process cache (bench.evaluation.evaluate.cached_user_side; sweeps), same numbers.
    """
    if isinstance(clip, Motion):
        clip = LoadedClip(clip, labels)
    motion = clip.motion
    labels = clip.labels if labels is None else labels
    roles = roles or roles_for(motion.skeleton)
    config = (config or AdapterConfig()).replace(fps=float(motion.fps))
    unknown = sorted(set(config.delta_overrides) - set(pair.object_names))
    if unknown:
        raise BenchError(MSG_UNKNOWN_OVERRIDE.format(names=", ".join(unknown), pair=pair.name,
                                                     objects=", ".join(pair.object_names)))
    run = run_method(method, pair, clip.adapter_input, roles, config)
    avatar, frames = run.avatar, run.frames
    timing = run.time_ms
    targets = run.targets_O
    ev = evaluate(motion, avatar, pair, roles, labels=labels,
                  targets=targets if np.isfinite(targets).any() else None, timing_ms=timing,
                  physics=physics, reuse_user=reuse_user)
    metrics: dict[str, Any] = {
        "method": run.method,
        "clip": clip.name,
        "pair": pair.name,
        "frames": len(motion),
        "fps": float(motion.fps),
        "adapter_ms_median": float(np.median(timing)),
        "adapter_ms_p99": float(np.percentile(timing, 99)),
        # the method's own cost: process CPU time per step (wall time on a busy machine also
        # counts other processes' time slices, bench.methods.runner)
        "adapter_cpu_ms_median": float(np.median(run.cpu_ms)),
        "adapter_cpu_ms_p99": float(np.percentile(run.cpu_ms, 99)),
        "method_fault_frames": run.fault_frames,
        "method_faults": run.faults,
        "avatar": ev.summary["avatar"],
        "user": ev.summary["user"],
        "clip_notes": clip.notes,
    }
    # Figs. 11, 15, 16 study metrics; the heading reference is the method's own floor map, else
    # the paper's (tps)
    floor = getattr(run.mapping, "floor", None) or SpaceMapping.from_pair(pair, "tps").floor
    add_study_metrics(metrics, motion, avatar, frames, pair, roles, floor)
    per_frame = dict(ev.per_frame)
    per_frame["adapter_ms"] = timing
    per_frame["adapter_cpu_ms"] = run.cpu_ms
    per_frame["closest_object"] = np.array([d.closest_object or "" for d in frames])
    imp = np.stack([d.importance for d in frames])
    for k, name in enumerate(KEY_JOINTS):
        per_frame[f"importance_{name}"] = imp[:, k]
    per_frame["flags"] = np.array([";".join(d.flags) for d in frames])
    return AdaptResult(avatar, frames, metrics, per_frame)


def lined_up(avatar: Motion, clip: LoadedClip) -> tuple[Motion, dict[str, Any]]:
    """The avatar as a replacement for the input file, frame for frame, and the mapping.

    A BVH input's layout (joint names, hierarchy, units, up axis) is kept; the leading file
    frames the bench dropped (rest pose, blend-in) are written as the first adapted pose, so
    avatar.bvh row i is input row i. Other inputs: the avatar as adapted, in centimetres.
    """
    lead = int(clip.notes.get("first_file_frame", 0))
    binfo = getattr(clip.info, "bvh", None) if clip.info is not None else None
    layout = getattr(binfo, "layout", None)
    resampled = "resampled_fps" in clip.notes
    out: dict[str, Any] = {"layout": None, "frames": len(avatar),
                           "file_frame_of_avatar_frame_0": lead, "filled_leading_frames": 0}
    if layout is None or avatar.skeleton.names != tuple(layout.joints[i].name
                                                        for i in layout.kept):
        out["joints"] = "avatar skeleton, y up, cm"
        return avatar, out
    if not resampled and lead > 0:
        idx = np.concatenate([np.zeros(lead, dtype=int), np.arange(len(avatar))])
        avatar = Motion(avatar.skeleton, avatar.fps, avatar.root_pos[idx],
                        avatar.rotations[idx], avatar.source)
        out["filled_leading_frames"] = lead
        out["file_frame_of_avatar_frame_0"] = 0
    out.update(layout=layout, frames=len(avatar), input_frames=int(layout.values.shape[0]),
               joints="as the input file (names, hierarchy, channels)",
               scale_m_per_unit=layout.scale, up_axis=layout.up,
               lines_up=not resampled and len(avatar) == layout.values.shape[0],
               adapted_file_frames=[lead, lead + len(avatar) - 1 - out["filled_leading_frames"]])
    return avatar, out
