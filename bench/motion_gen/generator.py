"""Generated user motion with exact per-frame labels (the bench's embedded default clip).

``generate(scene, script, skeleton, fps, seed) -> (Motion, Labels)`` turns a script of actions
(walk, run, turn, sit, stand, touch, lean, foot_on_seat, idle) into a clip in a local scene:

- footsteps are planned along a collision-free path (visibility graph around the furniture
  footprints, corners rounded; the whole body keeps GenConfig.body_radius from every piece,
  and a wider search of clearances, corner roundings and approaches runs before giving up,
  bench.motion_gen.locomotion); each foot is planted (fixed, flat) or swinging on a smooth arc
  (quintic horizontal progress, lift first and land last so a foot low over the floor does
  not slide);
- the pelvis follows the path with a speed ramp at both ends, a vertical bob and a lean that
  grow with speed, and is lowered wherever a planted foot would be out of reach (a smoothed
  deficit: never higher than reachable);
- legs and arms by analytic two-bone IK (bench.motion_gen.pose) on a bend plane that cannot turn
  over, knees bending within 50 deg of the heading; arms swing opposite to the legs;
- where to stand to touch a top and how to sit on a seat are chosen from candidate poses the
  MuJoCo probe finds clear of the real geometry (bench.motion_gen.static_pose): a solid counter
  is reached with arm and trunk lean and the hips back, a high stool with the thighs clear of
  its edge (feet off the floor if need be);
- sitting, standing up, touching/leaning on a table and a foot on a seat blend pelvis, trunk,
  hand and foot targets with quintic (C2) profiles; every segment starts and ends at rest, so
  the joint trajectories are C1 across transitions.

Labels come from the script's intended contacts, kept only on frames where the MuJoCo probe
(the bench's judge) finds the key joint's body within 2 cm of the object (bench.motion_gen.labels), so they
are exactly consistent with the motion. Feet roll over the front/back edges of the probe's foot
boxes (heel-off before toe-off, heel strike at landing; bench.motion_gen.skeletons TOE_PIVOT / HEEL_PIVOT),
so the legs stay near straight without the rolled edge sliding; hands rest a forearm radius above
a surface and a seated pelvis a pelvis-capsule radius above the seat.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.skeleton import Motion, Skeleton, fk
from bench.errors import BenchError
from bench.motion_gen.builder import BodyState, concat_segments
from bench.motion_gen.contacts import contact_measures, foot_sole_points, probe_agrees
from bench.motion_gen.gait import RUN, STEP_IN_PLACE, T_FLAT, WALK, Gait, GenConfig
from bench.motion_gen.interactions import Interactions
from bench.motion_gen.labels import CONTACT_TOL, Labels
from bench.motion_gen.legs import reach_limited, rolled_ankle, soft_reach
from bench.motion_gen.pose import Poser, PoseTargets
from bench.motion_gen.profiles import bump, forward_of, smooth5
from bench.motion_gen.script import (
    ACTIONS,
    DEFAULT_SCRIPT,
    Action,
    Script,
    default_script,
    entrance,
    load_script,
    parse_script,
    scene_of,
)
from bench.motion_gen.skeletons import cmu_skeleton
from mjcf_scenes.loader import load_pair, pair_dir

__all__ = ["ACTIONS", "DEFAULT_PAIR", "DEFAULT_SCRIPT", "RUN", "STEP_IN_PLACE", "T_FLAT", "WALK",
           "Action", "Builder", "Gait", "GenConfig", "Script", "bump", "contact_measures",
           "default_clip", "default_script", "entrance", "foot_sole_points", "generate",
           "load_script", "parse_script", "rolled_ankle", "smooth5"]


class Builder(Interactions):
    """The clip under construction: locomotion and interaction segments on one scene."""


def _run_action(b: Builder, st: BodyState, k: int, a: Action, cfg: GenConfig) -> BodyState:
    """Add the segments of script action ``k`` to ``b``; the state after it."""
    P = a.params
    if a.type in ("walk", "run"):
        b._require_standing(st, k, a.type)
        wps = [np.asarray(w, float) for w in P.get("waypoints", [])]
        if "to" in P:
            wps.append(np.asarray(P["to"], float))
        if not wps:
            raise BenchError(f"script action {k} ({a.type}): needs 'to' or 'waypoints'")
        he = P.get("heading_deg")
        st = b.walk_to(st, wps[-1], k, cfg.walk if a.type == "walk" else cfg.run, a.type,
                       waypoints=wps[:-1],
                       heading_end=None if he is None else np.deg2rad(float(he)))
    elif a.type == "turn":
        b._require_standing(st, k, "turn")
        if "heading_deg" in P:
            h1 = np.deg2rad(float(P["heading_deg"]))
        else:
            h1 = st.heading + np.deg2rad(float(P.get("by_deg", 90.0)))
        st = b.locomote(st, None, float(h1), cfg.walk, "turn")
    elif a.type == "sit":
        st = b.sit(st, P.get("object"), float(P.get("hold", 2.0)), k)
    elif a.type == "stand":
        st = b.stand(st, k)
    elif a.type in ("touch", "lean"):
        hands = (0, 1) if a.type == "lean" else ((0,) if P.get("hand") == "left" else (1,))
        st = b.hands_on(st, P.get("object"), hands, float(P.get("hold", 1.5)), k, a.type)
    elif a.type == "foot_on_seat":
        st = b.foot_on_seat(st, P.get("object"), 0 if P.get("foot") == "left" else 1,
                            float(P.get("hold", 1.5)), k)
    elif a.type == "idle":
        st = b.idle(st, float(P.get("duration", 2.0)))
    return st


def generate(scene: Any, script: Script | list[dict[str, Any]] | str | Path | None = None,
             skeleton: Skeleton | None = None, fps: float = 120.0, seed: int = 0,
             config: GenConfig | None = None, skip_unreachable: bool = False,
             skipped: list[str] | None = None) -> tuple[Motion, Labels]:
    """Generate a user clip and its labels in ``scene`` (a Scene or a SpacePair's local room).

    ``script``: a Script, a list of action tables, a TOML path, or None for ``default_script``.
    Deterministic for a given seed (the seed jitters cadence and idle sway). An action that
    cannot be done raises a BenchError naming the action, the object and the reason; with
    ``skip_unreachable`` it is left out instead (a 'stand' after a left-out 'sit' too) and its
    one-line reason appended to ``skipped``.
    """
    scene = scene_of(scene)
    skeleton = skeleton or cmu_skeleton()
    cfg = config or GenConfig()
    if script is None:
        script = default_script(scene)
    elif isinstance(script, (str, Path)):
        script = load_script(script)
    elif isinstance(script, list):
        script = parse_script(script)
    rng = np.random.default_rng(seed)
    poser = Poser(skeleton)
    b = Builder(scene, cfg, fps, rng, poser)
    if script.start is None:
        p, h = entrance(scene)
    else:
        p = np.array(script.start, float)
        h = script.start_heading if script.start_heading is not None else 0.0
    if script.start_heading is not None:
        h = script.start_heading
    st = b.standing(np.asarray(p, float), float(h))
    st = b.push(st, b._static(st, int(0.3 * fps), "idle"))
    skip_stand = False
    for k, a in enumerate(script.actions):
        if skip_stand and a.type == "stand":
            skip_stand = False
            if skipped is not None:
                skipped.append(f"script action {k} (stand): left out with the sit before it")
            continue
        n_segs, st0 = len(b.segs), st
        try:
            st = _run_action(b, st, k, a, cfg)
        except BenchError as e:
            if not skip_unreachable:
                raise
            del b.segs[n_segs:]
            st = st0
            skip_stand = a.type == "sit"
            if skipped is not None:
                skipped.append(str(e))
    st = b.push(st, b._static(st, int(0.3 * fps), "idle" if not st.seated_on else "seated"))

    ch, actions, intended, _ = concat_segments(b.segs)
    # a swinging foot may be out of reach (the IK leaves it short, in the air); a foot on the
    # floor or on an object must be reached
    free = ch["swing_w"]  # smooth hand-over between the reach limit and the soft swing reach
    held = free < 0.5
    ch["ankle"] = rolled_ankle(ch["ankle"], ch["foot_yaw"], ch["foot_pitch"])
    heading, lean = ch["heading"], ch["lean"]
    hips_rel = (b.poser.hip_positions(np.zeros((len(heading), 3)), heading, lean))
    leg = cfg.reach_margin * poser.leg_length
    root = np.concatenate([ch["xy"], ch["z"][:, None]], axis=1)
    root[:, 2] = reach_limited(ch["z"], hips_rel, ch["xy"], ch["ankle"], leg, fps, held)
    ch["ankle"] = soft_reach(ch["ankle"], root[:, None, :] + hips_rel, free, leg)
    # arm swing and shoulder twist from each foot's offset along the heading
    fwd = forward_of(heading)
    rel = np.einsum("fsa,fa->fs", ch["ankle"][:, :, :2] - ch["xy"][:, None], fwd)
    F = len(heading)
    hand_rel = np.zeros((F, 2, 3))
    for s, side in ((0, 1.0), (1, -1.0)):
        fswing = -cfg.walk.arm_swing * rel[:, s]
        hand_rel[:, s] = np.stack([np.full(F, 0.025 * side), 0.02 - fswing,
                                   -0.52 + 0.8 * fswing**2], axis=1)
    twist = 0.25 * (rel[:, 0] - rel[:, 1])
    targets = PoseTargets(root, heading, lean, ch["ankle"], ch["foot_yaw"], ch["foot_pitch"],
                          hand_rel, ch["hand_world"], ch["hand_w"], twist)
    quats, root_pos = poser.solve(targets)
    motion = Motion(skeleton, fps, root_pos, quats, f"generated:{getattr(scene, 'name', '')}")
    ok = probe_agrees(scene, motion, intended)
    if ok is None:  # no MJCF behind the scene: the joint-centre definitions of bench.motion_gen.labels
        pos, rot = fk(skeleton, root_pos, quats)
        ok = contact_measures(scene, skeleton, pos, rot, intended) < CONTACT_TOL * 0.75
    contacts = tuple(tuple(n if ok[i, j] else "" for j, n in enumerate(row))
                     for i, row in enumerate(intended))
    return motion, Labels(fps, tuple(actions), contacts)


DEFAULT_PAIR = "office"


@lru_cache(maxsize=2)
def default_clip(seed: int = 0) -> tuple[Motion, Labels, Any]:
    """The embedded default: ~20 s in the ``office`` pair (walk in, sit on a chair, stand, walk
    to the table, touch it, walk out), 120 fps, CMU skeleton. Cached per process."""
    pair = load_pair(pair_dir(DEFAULT_PAIR))
    motion, labels = generate(pair.local, load_script(DEFAULT_SCRIPT), cmu_skeleton(), 120.0,
                              seed)
    return motion, labels, pair
