"""Renders that diagnose: one scale for both rooms, floor grid, shadows, offending furniture red,
captions with contacts and penetration (issue 19). Geometry checked without GL; one small
offscreen render (skips without headless GL unless AVATAR_ADAPT_REQUIRE_GL=1)."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion
from bench.probe.render_marks import (
    BODY_TOP_M,
    FIT_MARGIN,
    _camera_axes,
    grid_lines,
    room_camera,
)

sys.path.insert(0, str(Path(__file__).parent))
from test_probe import SOLE_BELOW_ROOT, humanoid, identity  # noqa: E402


def _rect(w: float, h: float, x0: float = 0.0, y0: float = 0.0) -> np.ndarray:
    return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])


def test_room_camera_one_scale_and_every_corner_inside() -> None:
    rooms = [_rect(5.0, 4.0), _rect(4.0, 3.2, 1.0, -2.0)]
    az, el, aspect = 110.0, -35.0, 4 / 3
    cams = room_camera(rooms, [0.0, 0.0], az, el, aspect)
    assert cams[0].height_m == cams[1].height_m  # equal metres per pixel
    _, right, up = _camera_axes(az, el)
    worst = []
    for cam, poly in zip(cams, rooms, strict=True):
        pts = np.concatenate([np.c_[poly, np.zeros(4)], np.c_[poly, np.full(4, BODY_TOP_M)]])
        x, y = (pts - cam.lookat) @ right, (pts - cam.lookat) @ up
        half = cam.height_m / 2
        assert np.all(np.abs(y) <= half + 1e-9) and np.all(np.abs(x) <= aspect * half + 1e-9)
        worst.append(max(np.abs(y).max() / half, np.abs(x).max() / (aspect * half)))
        assert abs((x.max() + x.min()) / 2) < 1e-9  # centred across
    assert worst[0] == pytest.approx(FIT_MARGIN)  # the larger room sets the scale
    assert worst[1] < FIT_MARGIN - 0.05  # the smaller one is drawn smaller


def test_grid_lines_at_world_multiples() -> None:
    lines = grid_lines(_rect(4.0, 3.2), 0.5)
    xs = sorted(a[0] for a, b, _ in lines if a[0] == b[0])
    ys = sorted(a[1] for a, b, _ in lines if a[1] == b[1])
    assert xs == [0.5 * k for k in range(9)] and ys == [0.5 * k for k in range(7)]
    assert sum(w for *_, w in lines) == 5 + 4  # whole metres: x 0..4, y 0..3


def _scene(half: float, bodies: str = "") -> str:
    return ('<mujoco><worldbody><light name="sun" pos="0 0 4" dir="0 0 -1" '
            f'directional="true"/><geom name="floor" type="plane" size="{half} {half} 0.1" '
            f'rgba="0.8 0.8 0.8 1"/>{bodies}</worldbody></mujoco>')


def test_render_one_scale_red_offender_shadow_and_captions(headless_gl: str) -> None:
    """User and avatar stand T-posed at the origin of a 4 x 4 m and a 2.4 x 2.4 m room; a box
    around the avatar's right hand (not in the user's room) is penetrated: it is drawn red, the
    caption says so, the avatar is as tall in pixels as the user and a floating shelf casts a
    shadow."""
    from bench.probe.render import SideBySide, ViewConfig

    skel = humanoid()
    F = 3
    m = Motion(skel, 30.0, np.tile([0.0, 0.0, SOLE_BELOW_ROOT], (F, 1)), identity(skel, F))
    shelf = '<body name="shelf" pos="1.2 1.2 1.0"><geom type="box" size="0.3 0.3 0.02"/></body>'
    hand_z = SOLE_BELOW_ROOT + 0.10 + 0.20 + 0.17  # chest + collar height above the floor;
    # the right hand's tip is 0.03 + 0.15 + 0.28 + 0.25 + 0.08 = 0.79 m out on -x
    box = (f'<body name="box" pos="-0.87 0 {hand_z}"><geom type="box" size="0.1 0.1 0.1" '
           'rgba="0.2 0.6 0.2 1"/></body>')
    pair = SimpleNamespace(local=_scene(2.0, shelf), remote=_scene(1.2, box))
    pics = {}
    for shadows in (True, False):
        sbs = SideBySide(m, m, pair, roles_for(skel),
                         ViewConfig(width=200, height=200, shadows=shadows, azimuth=-90.0))
        try:
            pics[shadows] = sbs.frame(0).astype(int)
            caps = sbs.captions(0)
            cam = (sbs.left.view, sbs.left.room_camera)
        finally:
            sbs.close()
    img = pics[True]
    left, right = img[:, :200], img[:, 200:]
    red = lambda a: (a[..., 0] > 150) & (a[..., 1] < 60) & (a[..., 2] < 60)  # noqa: E731
    assert red(right).sum() > 10 and red(left).sum() == 0
    assert caps[0] == ["contacts: none"]
    assert any("cm into box" in c for c in caps[1]) and "LOCOMOTION COLLISION" in caps[1]
    # equal metres per pixel: the figure spans the same rows in both halves (same pose)
    orange = (left[..., 0] - left[..., 2]) > 60
    blue = (right[..., 2] - right[..., 0]) > 60
    rows = [np.flatnonzero(mask.any(axis=1)) for mask in (orange, blue)]
    heights = [r[-1] - r[0] for r in rows]
    assert min(heights) > 20 and abs(heights[0] - heights[1]) <= 2
    # the floating shelf's shadow: the floor under it is dark with shadows, as bright as the floor
    # at the mirrored point without (pixel of a world point: the orthographic projection)
    ratio = {s: _luma(pics[s][:, :200], cam, (1.2, 1.2)) / _luma(pics[s][:, :200], cam, (-1.2, 1.2))
             for s in (True, False)}
    assert ratio[True] < 0.6 and ratio[False] > 0.9


def _luma(img: np.ndarray, cam, xy: tuple[float, float]) -> float:
    """Mean brightness of the 3 x 3 pixels showing floor point ``xy`` (z = 0)."""
    view, rc = cam
    _, right, up = _camera_axes(view.azimuth, view.elevation)
    d = np.array([*xy, 0.0]) - rc.lookat
    h, w = img.shape[:2]
    mpp = rc.m_per_px(h)
    c, r = int(round(w / 2 + d @ right / mpp)), int(round(h / 2 - d @ up / mpp))
    return float(img[r - 1:r + 2, c - 1:c + 2].mean())
