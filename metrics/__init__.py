"""Plausibility metrics: pure functions on arrays, each with its formula and unit."""

from metrics.contact import (
    CONTACT_DIST_M,
    contact_error,
    contact_scores,
    contacts_from_distance,
    contacts_from_labels,
)
from metrics.defined import NA, fmt, is_undefined, ratio
from metrics.locomotion import foot_strikes, locomotion_collision_frames, planted, step_lengths
from metrics.penetration import (
    floor_penetration_max,
    furniture_penetration,
    ground_float,
    ground_penetrate,
    non_collision_fraction,
)
from metrics.room import outside_distance, room_exit
from metrics.skating import skate_mm, skate_ratio
from metrics.smoothness import acceleration, jerk, joint_step_excess, smoothness
from metrics.timing import timing_summary

__all__ = [
    "NA", "CONTACT_DIST_M", "floor_penetration_max", "fmt", "is_undefined", "ratio",
    "acceleration", "contact_error", "contact_scores",
    "contacts_from_distance", "contacts_from_labels", "foot_strikes", "furniture_penetration",
    "ground_float", "ground_penetrate", "jerk", "joint_step_excess", "locomotion_collision_frames",
    "non_collision_fraction", "outside_distance", "planted", "room_exit", "skate_mm",
    "skate_ratio", "smoothness", "step_lengths",
    "timing_summary",
]
