"""Fitted local scenes for real clips: furniture placed under the contacts a clip shows.

``fit_scene(motion) -> FitResult`` grounds the clip (floor = the lowest stance level), detects
sustained contacts and builds a local room in which they are real and the motion is collision-free:

- a foot held still above the floor (a stance on a raised surface, as in 03_01/03_02) -> a box
  whose top is the probe's sole depth (BodyShape.toe_clearance) below the lowest toe of those
  stances;
- a hand held still at surface height (0.45-1.3 m), away from the body -> a table top under it;
- the pelvis low and static (sitting) -> a chair whose seat top is ``volume_gap`` below the
  pelvis's body volume (exactly the probe's pelvis capsules, bench.probe.avatar_model
  ``pelvis_bones``; zero-length bones have none); the sit lasts as long as the pelvis stays
  within the evaluation's 2 cm of the seat, and the cells it rests on are never lowered (the
  pelvis and thighs may sink into them landing and rising: the user's own penetration);
- a foot still above the floor with its ankle at knee height is a mis-solved leg, not a stance;
- a walk or run over >= 1.5 m -> two obstacle boxes either side of the middle of the root path at
  ``clearance`` (horizontal distance from the pelvis path to the box, the corridor of Fig. 13).

Each piece of furniture is shrunk face by face until the clip's body volume (spheres along the
MuJoCo probe's capsule bones, same radii, see ``_Body``) is nowhere more than ``penetration_tol``
inside it (contact points are kept on it); a table top sits under the hand's volume (forearm and
hand capsules), not under the wrist joint. ``write_pair`` writes local.xml and
remote.xml (made by bench.spaces.variants: room 10 % larger, objects moved with it) with cp.NAME.K
sites and cp.floor.K (room corners + footprint corners) per mjcf_scenes/README.md, plus the
grounded clip and its labels.

Modules: ``model`` the data, ``body`` reads the clip, ``shapes`` places furniture, ``fit``
runs it, ``writer`` writes the MJCF pair.
"""

from bench.spaces.fit_scene.fit import fit_clip, fit_scene
from bench.spaces.fit_scene.model import BoxGeom, Contact, FitConfig, FitResult, FittedObject
from bench.spaces.fit_scene.writer import write_pair

__all__ = [
    "BoxGeom",
    "Contact",
    "FitConfig",
    "FitResult",
    "FittedObject",
    "fit_clip",
    "fit_scene",
    "write_pair",
]
