"""paths.png / paths.json: both rooms at one scale, and the events that decide a verdict."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from bench.reports.paths import PEN_EVENT_M, path_events, plot_paths

FPS = 120.0


def _straight(F: int = 360, length: float = 3.0) -> np.ndarray:
    x = np.linspace(0.5, 0.5 + length, F)
    return np.column_stack([x, np.full(F, 1.0)])


def _empty_columns(F: int) -> dict[str, np.ndarray]:
    cols = {"avatar_pen_furniture_m": np.zeros(F), "user_pen_furniture_m": np.zeros(F)}
    for j in ("root", "lhand", "rhand", "lfoot", "rfoot"):
        cols[f"user_contact_{j}"] = np.array([""] * F, dtype=object)
        cols[f"avatar_contact_{j}"] = np.array([""] * F, dtype=object)
    return cols


def test_penetration_collision_and_lost_contact_runs_at_their_frames() -> None:
    F = 100
    cols = _empty_columns(F)
    cols["avatar_pen_furniture_m"][10:15] = 0.03
    cols["avatar_pen_furniture_m"][40] = PEN_EVENT_M  # exactly on the bound: not deeper
    cols["avatar_pen_furniture_m"][60:63] = 0.02  # while the user sits on the chair
    cols["user_contact_root"][55:70] = "chair_1"
    cols["avatar_contact_root"][55:70] = "chair_1"
    cols["user_contact_lhand"][20:30] = "table"
    cols["avatar_contact_lhand"][20:25] = "table"
    xy = np.zeros((F, 2))
    ev = {(e["kind"], e["start_frame"], e["end_frame"], e.get("joint")) for e in
          path_events(cols, xy, xy, FPS)}
    assert ev == {("penetration", 10, 14, None), ("locomotion_collision", 10, 14, None),
                  ("penetration", 60, 62, None), ("contact_lost", 25, 29, "lhand")}


def test_a_straight_walk_bent_into_a_wave_is_flagged_and_an_unbent_one_is_not() -> None:
    user = _straight()
    wave = user + np.column_stack([np.zeros(len(user)), 0.25 * np.sin(np.linspace(0, 2 * np.pi,
                                                                                   len(user)))])
    cols = _empty_columns(len(user))
    kinds = [e["kind"] for e in path_events(cols, user, wave, FPS)]
    assert "path_warp" in kinds
    assert path_events(cols, user, user.copy(), FPS) == []


def test_both_rooms_share_one_scale_and_the_json_says_so(tmp_path: Path) -> None:
    local = SimpleNamespace(room=np.array([[0, 0], [5, 0], [5, 4], [0, 4]], float), objects={})
    remote = SimpleNamespace(room=np.array([[0, 0], [4, 0], [4, 3.2], [0, 3.2]], float),
                             objects={})
    pair = SimpleNamespace(local=local, remote=remote)
    F = 240
    pos = np.zeros((F, 3, 3))
    pos[:, :, :2] = _straight(F)[:, None, :]
    roles = SimpleNamespace(root=0, foot=(1, 2))
    cols = _empty_columns(F)
    cols["avatar_pen_furniture_m"][100:110] = 0.05
    info = plot_paths(pair, pos, pos * 0.8, roles, tmp_path / "paths.png", title="t",
                      per_frame=cols, fps=FPS)
    assert (tmp_path / "paths.png").stat().st_size > 10_000
    assert abs(info["local_m_per_px"] - info["remote_m_per_px"]) < 1e-9
    assert json.loads((tmp_path / "paths.json").read_text()) == json.loads(json.dumps(info))
    assert [(e["kind"], e["start_frame"], e["end_frame"]) for e in info["events"]] == [
        ("locomotion_collision", 100, 109), ("penetration", 100, 109)]
    assert info["events"][0]["max_depth_m"] == 0.05
