"""Adapter configuration: every parameter of Sections 5-9 with the paper's default.

``AdapterConfig`` is frozen; derive variants with ``cfg.replace(beta=0.3)`` and load overrides
from TOML with ``AdapterConfig.from_toml(path)`` (flat keys, same names as the fields; unknown
keys raise ``ConfigError`` naming the file and key). Fields marked "beyond the paper" are
project additions; their defaults keep the paper's behaviour unless stated otherwise.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from adapter.errors import ConfigError
from adapter.mapping.space import METHODS as MAPPING_METHODS

FALLOFFS = ("cosine", "linear", "smoothstep", "inverse")
#: frame rates (Hz) the adapter accepts: frame time within [1e-4, 1] s
FPS_RANGE = (1.0, 10_000.0)
#: smallest teleport distance (m): below it ordinary walking (~1.5 cm/frame at 120 fps, a few
#: cm at 30 fps) and mocap noise would be held as teleports
TELEPORT_MIN_M = 0.1

MSG_TYPE = "config: {name} must be {kind}, got {value!r}"
MSG_UNKNOWN = "{path}: unknown adapter key(s) {keys} (valid: the AdapterConfig field names)"
MSG_TOML = "{path}: not valid TOML ({reason})"
MSG_READ = "{path}: cannot read adapter config ({reason})"
MSG_NOT_UTF8 = "{path}: line {line}: not UTF-8 text; expected an adapter config TOML"
MSG_AT_LINE = "{path}: line {line}: {message}"
REFINE_MODES = ("excess", "absolute")


@dataclass(frozen=True)
class AdapterConfig:
    """Parameters of the online adapter (paper section cited on each field)."""

    # --- Sec. 4 / 9.3: environment mapping used for F_P and F_O.
    method: str = "tps"
    # --- Sec. 5.1, Eq. 4: distance (m) of the reference point ahead of the user.
    beta: float = 0.2
    # --- Sec. 6 / 9.1: importance thresholds (m) for the root and for hands/feet.
    delta_root: float = 0.6
    delta_end_effector: float = 0.3
    # Sec. 6: falloff of omega(d); "cosine" = 0.5 (1 + cos(pi d / delta)) (C1, NOTES.md),
    # "linear" = 1 - d/delta, "smoothstep" = 1 - 3t^2 + 2t^3, "inverse" (Shin et al. 2001 style,
    # inversely proportional to distance, shifted so omega(delta) = 0).
    falloff: str = "cosine"
    # --- Sec. 7.1, Eq. 13-18: root stage weights.
    lambda_g: float = 1.5
    lambda_o_root: float = 1.5
    lambda_r: float = 1.0
    # --- Sec. 7.2, Eq. 19-22: spine stage weights.
    lambda_s: float = 1.0
    lambda_p_spine: float = 1e-4
    # --- Sec. 7.3, Eq. 23-26: limb stage weights.
    lambda_o_limb: float = 10.0
    lambda_f: float = 10.0
    lambda_p_limb: float = 1e-5
    # --- Sec. 8 / 9.1: weight of the previous frame in the temporal blend, at ``blend_ref_fps``.
    # The paper states 0.6 per frame without its frame rate. We read it, as NOTES.md does (its
    # "~1.5 frames behind at 120 fps"), as 0.6 per frame at 120 fps (the mocap rate) and convert
    # it to a time constant tau = -1 / (fps_ref ln 0.6) = 16 ms: the weight at f fps is
    # 0.6 ** (fps_ref / f) (0.13 at 30 fps), so 30 and 120 fps clips smooth alike. Reading it at
    # 30 fps instead (tau = 65 ms) makes planted feet trail their targets by ~1.5 cm at walking
    # speed in a 15 % larger room (measured; 4 mm with the 120 fps reading).
    blend_prev: float = 0.6
    blend_ref_fps: float = 120.0
    # Frame rate used by ``Adapter.step`` when no ``dt`` is given (``run`` uses motion.fps).
    fps: float = 120.0
    # --- Ablation switches (Figs. 7, 8, 10): disable E_r, E_S, E_o (all stages), E_f, Sec. 8
    # end-effector refinement, Sec. 8 temporal blending.
    use_Er: bool = True
    use_ES: bool = True
    use_Eo: bool = True
    use_Ef: bool = True
    refine: bool = True
    blend: bool = True
    # --- Solver (Sec. 7: the paper used ALGLIB conjugate gradient; we use Levenberg-Marquardt
    # with analytic Jacobians, warm-started from the previous frame).
    max_iter_root: int = 15
    max_iter_spine: int = 10
    max_iter_limb: int = 12
    solver_tol: float = 1e-10  # stop when the energy decrease or gradient falls below this
    # --- Sec. 8 refinement: "excess" lifts a tip only by the penetration the adaptation added
    # beyond the user's own (beyond the paper: keeps identical rooms exact even with mocap
    # floors below z = 0); "absolute" is the paper's rule (any tip below a surface).
    refine_mode: str = "excess"
    refine_eps: float = 1e-4  # m, depth ignored below this
    # Width (m) of the C1 onset ramp of the lift (refine.soft_lift): residual depth <= width/4.
    refine_soft: float = 0.01
    # --- Beyond the paper: temporal coherence term, weight on the squared rate of change of the
    # stage displacements (per second: residual sqrt(w) * (x - x_prev) / dt). 0 = paper.
    temporal_weight: float = 0.0
    # Beyond the paper: per-object importance thresholds {name: (delta_root, delta_ee)} (m).
    delta_overrides: dict[str, tuple[float, float]] = field(default_factory=dict)
    # Beyond the paper (NOTES.md, Sec. 4): where a key joint is near object c, keep the user's
    # clearance to the surface: map the closest surface point and offset it along the mapped
    # normal by the user's signed distance (blended in by the joint's importance).
    contact_clearance: bool = True
    # Beyond the paper: with the paper's weights the spine and arm minimisers do not depend on
    # the hands' importance (only the tiny E_P competes with E_S / E_o), so a hand leaving an
    # object snaps back when omega reaches ~0 (measured: 4-10 cm over a few frames). With this
    # on, the arm also pulls the hand toward the placed user pose with weight lambda_f (1 - w)
    # (the arm's analogue of E_f, Eq. 25) and the spine gets a pose term
    # lambda_keep_spine (1 - max w_hand) |x_S|^2; both vanish at contact (w = 1). False = paper.
    keep_user_pose: bool = True
    lambda_keep_spine: float = 0.1
    # Beyond the paper: hands and feet keep their world orientation from M_init (the user's,
    # yaw-rotated) rather than their local rotation, which tilts the sole with the shin when the
    # leg IK bends it (heels 1-3 cm into the floor in the office demo). False = paper.
    keep_effector_orientation: bool = True
    # --- Beyond the paper (extends Sec. 8, which rotates only penetrating hands/feet): keep
    # the limb segments (upper arm, forearm, thigh, shin) out of the remote furniture. Points
    # sampled along each bone (spacing <= its radius) get the clearance hinge
    # lambda_clearance max(0, c - sd(p))^2 in a second pass of the Sec. 7.3 limb stage, with
    # c = min(radius + limb_clearance_margin, the user's own clearance at the same point in
    # the local room): only what the adaptation adds is pushed out, so user contacts stay and
    # identical rooms stay exact. The signed distance is linearised at the pose, re-linearised
    # limb_clearance_iters times. False = paper; on by default since it is continuous
    # (issue #16: adapter/clearance.py, docs/DESIGN.md).
    limb_clearance: bool = True
    limb_clearance_margin: float = 0.01  # m
    lambda_clearance: float = 1e4
    limb_clearance_iters: int = 3
    # Beyond the paper (issue #16): weight of |x - x_L|^2 in the clearance pass, x_L the plain
    # limb-stage solution (rad^-2, next to E_f's 10 m^-2): makes the linearised clearance
    # problem strictly convex, so its solution is unique and continuous in time
    # (adapter/clearance.py, docs/DESIGN.md).
    lambda_clearance_ref: float = 1e-2
    # Beyond the paper (issue #16): the clearance correction changes by at most this speed
    # (m/s) at any bone point, 5 mm a frame at 120 fps: a limb swung round a corner moves
    # there over a few frames instead of jumping (no joint moves > the user's + 1 cm a frame).
    limb_clearance_rate: float = 0.6
    # Beyond the paper (issue #16): anticipation (s). A bone point approaching furniture wants
    # its clearance plus how far it would come closer in this time at its current speed (at
    # most adapter.clearance.CLEAR_LEAD_MAX_M), so the rate-limited correction can start
    # before an arm swinging into a narrower gap arrives. 0 = off, the default: on CMU 05_01 /
    # 13_10 in the corridor pair it moved locomotion collisions 26 / 60 -> 29 / 74 (0.15 s) and,
    # with limb_clearance_rate 1.1, to 31 / 18 but with joint jumps of the user's + 1.6 cm.
    limb_clearance_lead: float = 0.0
    # Beyond the paper (issue #16): weight (m^-2, next to E_o's lambda_o_limb) of a point term
    # on each limb's middle joint (knee, elbow) in the Sec. 7.3 stage, toward its F_O target of
    # the closest object, times the importance of the limb's own distance to that object
    # (adapter/limb_targets.py): a thigh on a raised seat rises with it, a forearm on a lowered
    # top goes down with it. 0 = paper (knees and elbows get no targets). Default 10, measured
    # (office, tps, default clip) 0 -> 10: raised seat +10 cm furniture pen. 0.014 -> 0.006 m,
    # locomotion collisions 13 -> 0; table top -10 cm 0.017 -> 0.009 m, 43 -> 0; recall kept.
    lambda_mid_limb: float = 10.0
    # Beyond the paper (issue #16): importance threshold (m) of those middle-joint terms, of the
    # gap between the limb's upper bone or middle joint and the object (bone surface to
    # surface): 1 resting on it, 0 from this gap on (cosine, Sec. 6's falloff). Tighter than
    # delta_end_effector: an elbow above a hand that reaches for a seat is not resting on it.
    delta_mid_limb: float = 0.1
    # Weight of Eq. 18's walking part, (1 - omega_e) R^P(n) of each leg, relative to lambda_r:
    # the root stage pulls the root toward a foot's F_P target beyond the straight leg.
    # 1 = the paper. Beyond the paper (issue #16), 0.1: where F_P stretches the strides (a
    # larger room, the floor map's swirl round a turned piece) the swing foot's target leaves
    # the leg's reach at every heel strike and the hinge yanks the root forward on and off:
    # root jerk 6.7x the user's in a held-out room (tools/heldout_rooms.py room 9, a table
    # turned 66 deg in a room 30 % larger; 1 -> 0.1 -> 0: 81.3 -> 20.7 -> 14.4 m/s^3, user
    # 12.0), and strides longer than the room (office +40 %, tps: step ratio 1.60 -> 1.44,
    # score 2.03 -> 3.00, jerk 72.4 -> 55.5 vs the user's 47.2). Not 0: a little pull keeps
    # the landing foot on its target in a larger room (a CMU walk at 1.15x: stance-foot skate
    # beyond the stretched stride 0.63 / 0.97 / 1.03 cm/s at 1 / 0.1 / 0). Feet stepping
    # onto an object (omega_e R^O) keep the paper's full weight.
    reach_walking_feet: float = 0.1
    # Beyond the paper (issue #16): the most the avatar's yaw offset (Eq. 7: the heading's turn
    # by F_P, the avatar's yaw less the user's) changes, rad/s; 0 = unlimited (the paper). Near a
    # piece turned in a small room the floor map's Jacobian swirls (even folds over: `check-pair`)
    # and the offset swings up to 28-33 rad/s for a few frames: the whole upper body spins, the
    # elbows move 6 cm a frame more than the user's (tools/heldout_rooms.py room 5). Elsewhere
    # the offset changes at 0.1 rad/s (median; p99 2.6-4.2 rad/s). 2 rad/s: room 5 joint step
    # beyond the user's 0.063 -> 0.021 m, jerk 75.1 -> 66.6 (user 62.7); office chair turned
    # +-60/90 deg at size 0 within 0.1 % of the scores.
    yaw_rate_max: float = 2.0
    # Bone radii (m) of upper arm, forearm, thigh, shin: copied from the bench probe's capsules
    # (bench.probe.avatar_model.BodyShape; adapter/ must not import bench), so the adapter clears the
    # same limbs the probe measures.
    limb_radii: tuple[float, float, float, float] = (0.045, 0.04, 0.07, 0.05)
    # Beyond the paper (issue #16): the hand beyond the wrist, a capsule of this (radius,
    # length) (m) from the hand joint towards the fingers, kept out of the furniture with the
    # limb bones (its points keep the hand's world orientation, as the pass does); length 0
    # leaves the hands out. The default (0.018, 0.08) is the bench probe's hand (BodyShape.hand,
    # hand_length): CMU corridor corpus (tps) 212 -> 88 locomotion collision frames (05_01 / 13_10
    # 43 / 153 -> 26 / 60), jerk unchanged, contact recall kept, office clip without collisions.
    hand_capsule: tuple[float, float] = (0.018, 0.08)
    # Beyond the paper (issue #16): the feet's F_P targets (Sec. 5.1) keep about as much
    # distance from each piece's remote footprint (its bounding rectangle in its own frame, in
    # the floor plane) as the user's feet have from the local one, up to this margin (m); a foot
    # the user put on or inside a footprint keeps the mapping (adapter/footprint.py). F_P does
    # not keep distances near a turned piece. 0 = paper (off). Default 0.33, measured (office,
    # tps, default clip, size 0, chair_1 turned): yaw -90 / +90 score 4.33 / 4.56 -> 5.0 / 4.87,
    # shins in the seat 2.5 / 2.0 -> 0.8 / 0 cm, 33 / 15 -> 0 collision frames (0.2 left -90 at
    # 2.5 cm); larger rooms unchanged, size -20 % stride 0.226 -> 0.219 m (user 0.29).
    footprint_margin: float = 0.33
    # Beyond the paper (issue #16): the root's F_P target gets the same push where both feet get
    # it, so the pelvis stays above the pushed feet (feet only at yaw +90 the legs lean and the
    # planted foot floats 1 cm).
    footprint_root: bool = True
    # Beyond the paper (issue #16): the most the footprint correction changes per second (m/s),
    # 8 mm a frame at 120 fps: a target crossing a footprint's core slides instead of jumping.
    footprint_rate: float = 1.0
    # Beyond the paper (issue #16, "arms while walking"): narrow the arm swing before an arm
    # reaches furniture the user's did not (adapter/arm_swing.py, docs/DESIGN.md): each arm's
    # points in M_init (Sec. 7) are swept along the heading over +-arm_swing_reach (m) with a
    # cosine window; where the remote room leaves them less than their bone radius +
    # arm_swing_margin (m), beyond what the local room left the user's, the arm is adducted
    # about the heading through its shoulder by the least angle that clears them, followed
    # smoothly (C1) with no arm point faster than arm_swing_rate (m/s); the points are also
    # swept along their own motion over arm_swing_lead (s; 0 = heading only). False = paper.
    arm_swing: bool = True
    arm_swing_reach: float = 0.5
    arm_swing_margin: float = 0.02
    arm_swing_rate: float = 0.6
    arm_swing_lead: float = 0.25
    # Streaming faults: a root jump larger than this (m) between frames is a teleport (held);
    # after ``teleport_accept`` consecutive consistent frames the new place is accepted.
    teleport_distance: float = 1.0
    teleport_accept: int = 3
    # Beyond the paper: ``Adapter.history`` keeps the last ``history_size`` AvatarFrames (a
    # ring, so an endless stream runs in bounded memory; ~3.7 KB per frame); 0 keeps none.
    # ``Adapter.run(..., return_diagnostics=True)`` returns every frame's regardless.
    history_size: int = 1000

    def __post_init__(self) -> None:
        self._check_types()
        if self.method not in MAPPING_METHODS:
            raise ConfigError(f"config: method must be one of {MAPPING_METHODS}, "
                              f"got {self.method!r}")
        if self.falloff not in FALLOFFS:
            raise ConfigError(f"config: falloff must be one of {FALLOFFS}, got {self.falloff!r}")
        if self.refine_mode not in REFINE_MODES:
            raise ConfigError(f"config: refine_mode must be one of {REFINE_MODES}, "
                              f"got {self.refine_mode!r}")
        positive = ("beta", "delta_root", "delta_end_effector", "limb_clearance_rate",
                    "delta_mid_limb", "footprint_rate", "arm_swing_reach", "arm_swing_rate")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ConfigError(f"config: {name} must be a finite number > 0, got {v!r}")
        for name in ("fps", "blend_ref_fps"):
            v = getattr(self, name)
            if not FPS_RANGE[0] <= v <= FPS_RANGE[1]:
                raise ConfigError(f"config: {name} must be in [{FPS_RANGE[0]:g}, "
                                  f"{FPS_RANGE[1]:g}] Hz (frame time 1e-4 to 1 s), got {v!r}")
        if not (math.isfinite(self.teleport_distance)
                and self.teleport_distance >= TELEPORT_MIN_M):
            raise ConfigError(f"config: teleport_distance must be a finite number >= "
                              f"{TELEPORT_MIN_M:g} m, got {self.teleport_distance!r}")
        nonneg = ("lambda_g", "lambda_o_root", "lambda_r", "lambda_s", "lambda_p_spine",
                  "lambda_o_limb", "lambda_f", "lambda_p_limb", "temporal_weight", "refine_eps",
                  "refine_soft", "lambda_keep_spine", "limb_clearance_margin",
                  "lambda_clearance", "lambda_clearance_ref", "solver_tol",
                  "limb_clearance_lead", "lambda_mid_limb", "footprint_margin",
                  "reach_walking_feet", "arm_swing_margin", "arm_swing_lead", "yaw_rate_max")
        for name in nonneg:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"config: {name} must be a finite number >= 0, got {v!r}")
        if not 0.0 <= self.blend_prev < 1.0:
            raise ConfigError(f"config: blend_prev must be in [0, 1), got {self.blend_prev!r}")
        if self.lambda_g + self.lambda_o_root <= 0:
            raise ConfigError("config: lambda_g + lambda_o_root must be > 0 (root stage is "
                              "otherwise undetermined)")
        radii = tuple(self.limb_radii)
        if len(radii) != 4 or not all(isinstance(v, int | float) and math.isfinite(v) and v > 0
                                      for v in radii):
            raise ConfigError(f"config: limb_radii must be 4 finite numbers > 0 (upper arm, "
                              f"forearm, thigh, shin), got {self.limb_radii!r}")
        object.__setattr__(self, "limb_radii", tuple(float(v) for v in radii))
        hand = tuple(self.hand_capsule)
        if not (len(hand) == 2 and all(isinstance(v, int | float) and math.isfinite(v)
                                       for v in hand) and hand[0] > 0 and hand[1] >= 0):
            raise ConfigError(f"config: hand_capsule must be (radius > 0, length >= 0) in m, "
                              f"got {self.hand_capsule!r}")
        object.__setattr__(self, "hand_capsule", tuple(float(v) for v in hand))
        for name in ("max_iter_root", "max_iter_spine", "max_iter_limb", "teleport_accept",
                     "limb_clearance_iters"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"config: {name} must be an integer >= 1, got {v!r}")
        if not (isinstance(self.history_size, int) and self.history_size >= 0):
            raise ConfigError(f"config: history_size must be an integer >= 0, got "
                              f"{self.history_size!r}")
        clean: dict[str, tuple[float, float]] = {}
        for k, v in dict(self.delta_overrides).items():
            try:
                a, b = (float(x) for x in v)
            except (TypeError, ValueError):
                raise ConfigError(f"config: delta_overrides[{k!r}] must be (delta_root, "
                                  f"delta_ee), got {v!r}") from None
            if not (a > 0 and b > 0):
                raise ConfigError(f"config: delta_overrides[{k!r}] must be > 0, got {v!r}")
            clean[str(k)] = (a, b)
        object.__setattr__(self, "delta_overrides", clean)

    def _check_types(self) -> None:
        """Each field's value of its declared kind: a bool is not a number, a number or a
        string is not a bool (TOML ``beta = true`` or ``refine = "false"`` are mistakes)."""
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
            if kind == "bool":
                ok, want = isinstance(v, bool | np_bool()), "true or false"
            elif kind == "float":
                ok, want = isinstance(v, int | float) and not isinstance(v, bool), "a number"
            elif kind == "int":
                ok, want = isinstance(v, int) and not isinstance(v, bool), "a whole number"
            elif kind == "str":
                ok, want = isinstance(v, str), "a string"
            elif kind.startswith("dict"):
                ok, want = isinstance(v, dict), "a table {object = [delta_root, delta_ee]}"
            elif kind.startswith("tuple"):
                ok = isinstance(v, list | tuple) and all(
                    isinstance(x, int | float) and not isinstance(x, bool) for x in v)
                want = "a list of numbers"
            else:  # pragma: no cover - a new field kind: add its check
                continue
            if not ok:
                raise ConfigError(MSG_TYPE.format(name=f.name, kind=want, value=v))
            if kind == "bool":
                object.__setattr__(self, f.name, bool(v))

    def blend_weight(self, dt: float) -> float:
        """Weight of the previous frame for a frame step ``dt`` (s): blend_prev ** (fps_ref dt)."""
        if not self.blend:
            return 0.0
        return float(self.blend_prev ** (self.blend_ref_fps * dt))

    def deltas_for(self, obj: str | None) -> tuple[float, float]:
        """(delta_root, delta_end_effector) in metres for object ``obj`` (overrides first)."""
        if obj is not None and obj in self.delta_overrides:
            return self.delta_overrides[obj]
        return self.delta_root, self.delta_end_effector

    def replace(self, **kw: Any) -> AdapterConfig:
        """Copy with fields changed; unknown names raise ConfigError."""
        names = {f.name for f in dataclasses.fields(self)}
        bad = sorted(set(kw) - names)
        if bad:
            raise ConfigError(f"config: unknown parameter(s) {', '.join(bad)}")
        return dataclasses.replace(self, **kw)

    @classmethod
    def from_toml(cls, path: str | Path) -> AdapterConfig:
        """Defaults overridden by the flat keys of a TOML file (or of its one ``[adapter]``
        table). Every problem is one ConfigError line naming the file (and the key's line):
        unreadable, not UTF-8, not TOML, unknown keys (also beside ``[adapter]``), a value of
        the wrong type or out of range."""
        path = Path(path)
        try:
            if path.is_dir():
                raise IsADirectoryError(21, "is a folder, expected a TOML file")
            raw = path.read_bytes()
        except OSError as e:
            raise ConfigError(MSG_READ.format(path=path, reason=e.strerror or e)) from None
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise ConfigError(MSG_NOT_UTF8.format(path=path, line=raw.count(b"\n", 0, e.start)
                                                  + 1)) from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(MSG_TOML.format(path=path, reason=e)) from None
        if "adapter" in data and isinstance(data["adapter"], dict):
            beside = sorted(k for k in data if k != "adapter")
            if beside:
                raise ConfigError(MSG_UNKNOWN.format(path=path, keys=", ".join(beside)))
            data = data["adapter"]
        names = {f.name for f in dataclasses.fields(cls)}
        bad = sorted(set(data) - names)
        if bad:
            raise ConfigError(MSG_UNKNOWN.format(path=path, keys=", ".join(bad)))
        for key in ("limb_radii", "hand_capsule"):
            if isinstance(data.get(key), list):
                data[key] = tuple(data[key])
        try:
            return cls().replace(**data)
        except (ConfigError, TypeError, ValueError) as e:
            msg = str(e)
            key = next((k for k in data if f" {k} " in f" {msg} " or f"{k}[" in msg
                        or f" {k}:" in msg), None)
            line = _key_line(text, key) if key else None
            if line:
                raise ConfigError(MSG_AT_LINE.format(path=path, line=line, message=msg)
                                  ) from None
            raise ConfigError(f"{path}: {msg}") from None


def _key_line(text: str, key: str) -> int | None:
    """1-based line of ``key = ...`` in a TOML text (the first), or None."""

    pat = re.compile(rf"^\s*{re.escape(key)}\s*=")
    for i, ln in enumerate(text.splitlines(), start=1):
        if pat.match(ln):
            return i
    return None


def np_bool() -> type:
    """numpy's bool type (a sweep's parameter values may come from numpy), or bool."""
    try:

        return np.bool_
    except ImportError:  # pragma: no cover
        return bool
