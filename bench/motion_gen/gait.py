"""Locomotion parameters (Gait, the walk and run presets) and the generator's constants (GenConfig).

Units: metres, seconds, radians. Not from the paper: a plausible adult, tuned on the office pair.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Gait:
    """Locomotion parameters: step length (m), cadence (steps/s), stance fraction of a cycle."""

    step_length: float
    cadence: float
    duty: float
    swing_height: float  # m, ankle lift above its planted height
    lean: float  # rad, trunk lean at full speed
    arm_swing: float  # hand forward offset per metre of opposite-foot offset
    height_drop: float  # m, pelvis lower than standing at full speed
    bob: float  # m, vertical bob amplitude at full speed
    ramp: float  # s, speed-up and slow-down time
    swing_lag: float = 0.12  # fraction of the swing before (and after) the foot moves forward
    rise: float = 0.3  # fraction of the swing to lift the foot (and to set it down)
    heel_off: float = 0.0  # rad, toe-down foot pitch at toe-off (foot rolled over its toe edge)
    heel_strike: float = 0.0  # rad, toe-up foot pitch at heel strike (rolled onto its heel)
    roll_time: float = 0.4  # fraction of the stance spent rolling over the toe before toe-off
    plant: float = 0.5  # a foot lands where the pelvis will be this far into the stance

    @property
    def speed(self) -> float:
        return self.step_length * self.cadence


WALK = Gait(0.66, 1.9, 0.56, 0.10, 0.06, 0.30, 0.012, 0.018, 0.8, heel_off=0.5,
            heel_strike=0.35, plant=0.4)
RUN = Gait(1.15, 2.8, 0.36, 0.16, 0.20, 0.45, 0.05, 0.02, 1.0, 0.08, 0.25, heel_off=0.6,
           heel_strike=0.1, roll_time=0.5, plant=0.42)
T_FLAT = 0.17  # s, a landed foot rolls flat from its heel (slow enough to keep the jerk low)
STEP_IN_PLACE = Gait(0.3, 2.2, 0.55, 0.08, 0.0, 0.0, 0.0, 0.0, 0.5)


@dataclass(frozen=True)
class GenConfig:
    """Generator constants (not from the paper: a plausible adult, metres and seconds)."""

    stand_height: float = 0.935  # pelvis height standing (legs at ~98 % extension)
    stance_half_width: float = 0.09
    plan_clearance: float = 0.45  # footprints grown by this for path planning
    body_radius: float = 0.3  # the walking pelvis path keeps this from every footprint (the
    # whole body: swinging feet reach 0.25 m ahead and 0.15 m aside, hands 0.3 m aside)
    turn_rate: float = 2.8  # rad/s (160 deg/s), mean rate turning on the spot
    lateral_acc: float = 0.6  # m/s^2, walking slows in curves to keep v^2 kappa below this
    sit_time: float = 1.5
    seat_stand_dist: float = 0.52  # pelvis in front of the seat centre before sitting
    table_stand_dist: float = 0.22  # pelvis from the table edge when touching it
    hand_clearance: float = 0.045  # wrist above the surface: the probe's forearm capsule
    # (radius 0.04) rests on it, the hand capsule (fingers tipped down) touches it
    reach_margin: float = 0.992  # planted legs at most this fraction of full length
    seated_lean: float = 0.25
    seated_heel_raise: float = 0.35  # rad, seated feet rolled onto their toes (knees up)
    touch_lean: float = 0.6
    reach_time: float = 0.9
    walk: Gait = WALK
    run: Gait = RUN

