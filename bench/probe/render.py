"""Offscreen MuJoCo rendering: the user in the local room beside the avatar in the remote room.

Headless OpenGL: ``MUJOCO_GL`` if set (egl or osmesa), else EGL, else OSMesa, each tried once
in a subprocess (a failed GL backend can leave a process unable to load another). Needs the
system packages libegl1 + libgl1-mesa-dri (EGL, also software via Mesa) or libosmesa6.
Frames are sampled from the motion at the output rate (default 30 fps) and written as MP4
(H.264 through imageio-ffmpeg) or as a PNG contact sheet.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from tqdm import tqdm

from adapter.motion.skeleton import Motion
from bench.errors import BenchError
from bench.io import output_atomic
from bench.probe.avatar_model import AvatarModel, build_avatar_model
from bench.probe.render_marks import (
    CAPTION_BAND,
    OFFENDING_RGBA,
    GeomDepth,
    RoomCamera,
    add_floor_grid,
    fit_points,
    frame_marks,
    room_camera,
    room_outline,
)
from metrics.penetration import DEEP_M

if TYPE_CHECKING:
    from adapter.motion.roles import Roles

USER_RGBA = (0.90, 0.55, 0.25, 1.0)
AVATAR_RGBA = (0.30, 0.50, 0.90, 1.0)
HEADLIGHT_SHADOWS = (0.25, 0.2)  # ambient, diffuse of the headlight when the scene casts shadows
# software GL (llvmpipe) is the common headless case; measured there (default clip, 640 x 480,
# CPU per view): shadow map 4096 px 125 ms, 1024 px 58 ms, + 16/8 capsule slices 41 ms, no
# shadows 25 ms; 1024 px shadows look the same as 4096 px at this size
SHADOW_MAP_PX = 1024
CAPSULE_SLICES = (16, 8)  # slices, stacks of spheres/capsules (MuJoCo's default 28, 16)
OFFENDING_EMISSION = 0.9  # offending furniture glows: red also on its unlit sides
_GL_CHOICES = ("egl", "osmesa")
_GL_TEST = """
import mujoco
from mujoco.{b} import GLContext
ctx = GLContext(16, 16); ctx.make_current()
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=".1"/></worldbody></mujoco>')
mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100)
"""


@functools.lru_cache(maxsize=1)
def select_gl() -> str:
    """The headless GL backend to use: ``MUJOCO_GL`` if egl/osmesa, else the first that works."""
    env = os.environ.get("MUJOCO_GL", "").lower().strip()
    if env in _GL_CHOICES:
        return env
    errors = []
    for b in _GL_CHOICES:
        e = dict(os.environ, MUJOCO_GL=b, PYOPENGL_PLATFORM=b)
        try:
            r = subprocess.run([sys.executable, "-c", _GL_TEST.format(b=b)], env=e,
                               capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            errors.append(f"{b}: timed out")
            continue
        if r.returncode == 0:
            return b
        last = (r.stderr.strip().splitlines() or ["failed"])[-1]
        errors.append(f"{b}: {last[:120]}")
    raise BenchError("no headless OpenGL for rendering (" + "; ".join(errors) + "); install "
                     "libegl1 libgl1-mesa-dri (EGL) or libosmesa6 (OSMesa), or set MUJOCO_GL")


def _gl_context(width: int, height: int) -> Any:
    backend = select_gl()
    os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    if backend == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    ctx = GLContext(width, height)
    ctx.make_current()
    return ctx


@dataclass(frozen=True)
class ViewConfig:
    """Camera and picture settings (bench choices)."""

    width: int = 640
    height: int = 480
    camera: str = "room"  # "room": both rooms at one scale (orthographic); "track": follows root
    azimuth: float | None = None  # deg; None: the local room's long side across the picture
    elevation: float = -35.0  # deg
    track_distance: float = 3.5  # m
    show_cp: bool = False
    cp_size: float = 0.035  # m, control-point sphere radius when shown
    shadows: bool = True  # the scene's lights cast shadows (floating and sinking show)
    grid: float = 0.5  # m between floor grid lines (whole metres darker); 0: no grid
    samples: int = 0  # MSAA samples of the offscreen buffer: 4 costs ~3x under software GL
    marks: bool = True  # captions with contacts, offending furniture tinted (runs the probe)


class SceneView:
    """One scene + avatar model with its own GL context, camera and offscreen buffer."""

    def __init__(self, avatar: AvatarModel, view: ViewConfig, title: str = "",
                 outline: np.ndarray | None = None, camera: RoomCamera | None = None) -> None:
        """``outline`` (K, 2): the floor polygon the grid covers; ``camera``: the room camera
        (:func:`bench.probe.render_marks.room_camera`; None: fitted to this room alone)."""
        self.mj = mujoco
        self.avatar, self.view, self.title = avatar, view, title
        m = self.model = avatar.model
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, view.width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, view.height)
        m.vis.quality.offsamples = view.samples
        m.vis.quality.shadowsize = SHADOW_MAP_PX
        m.vis.quality.numslices, m.vis.quality.numstacks = CAPSULE_SLICES
        m.vis.quality.numquads = 1
        _light(m, view.shadows)
        self.data = mujoco.MjData(m)
        mujoco.mj_kinematics(m, self.data)
        self._ctx = _gl_context(view.width, view.height)
        self.scene = mujoco.MjvScene(m, maxgeom=4000)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = view.shadows
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.con = mujoco.MjrContext(m, _font_scale(view.height))
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.opt = mujoco.MjvOption()
        self.opt.sitegroup[:] = 0
        if view.show_cp:
            self.opt.sitegroup[4] = 1
            for s in range(m.nsite):
                name = m.site(s).name
                if name.startswith("cp."):
                    m.site_size[s, 0] = view.cp_size
                else:
                    m.site_rgba[s, 3] = 0.0
        self.outline = outline if outline is not None else room_outline(None, avatar)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.cam.azimuth = view.azimuth if view.azimuth is not None else default_azimuth(
            self.outline)
        self.cam.elevation = view.elevation
        self.room_camera = camera or room_camera([fit_points(None, avatar)], [avatar.floor_z],
                                                 self.cam.azimuth, view.elevation,
                                                 view.width / view.height)[0]
        self._depth = GeomDepth(avatar, self.data) if view.marks else None
        self._rgb = np.empty((view.height, view.width, 3), dtype=np.uint8)
        self._rect = mujoco.MjrRect(0, 0, view.width, view.height)

    @property
    def m_per_px(self) -> float | None:
        """Metres per pixel of the room camera (None for the perspective track camera)."""
        return None if self.view.camera == "track" else self.room_camera.m_per_px(
            self.view.height)

    def render(self, qpos_block: np.ndarray, root_xy: np.ndarray | None = None,
               label: str = "", lines: Sequence[str] = (), tint: bool = True) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of the pose ``qpos_block`` (see AvatarModel.qpos_of),
        captioned with the title + ``label`` and the ``lines`` below it; furniture geoms the
        body is more than 1 cm inside are drawn red."""
        mj, m, d = self.mj, self.model, self.data
        a = self.avatar
        d.qpos[a.qpos_adr:a.qpos_adr + len(qpos_block)] = qpos_block
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_camlight(m, d)  # light poses (else a scene light has no direction: no shadow)
        if self.view.camera == "track" and root_xy is not None:
            self.cam.orthographic = 0
            self.cam.lookat[:] = [root_xy[0], root_xy[1], 0.9]
            self.cam.distance = self.view.track_distance
        else:
            self.cam.orthographic = 1
            self.cam.lookat[:] = self.room_camera.lookat
            self.cam.distance = self.room_camera.distance
        self._ctx.make_current()
        mj.mjv_updateScene(m, d, self.opt, None, self.cam, mj.mjtCatBit.mjCAT_ALL, self.scene)
        if self._depth is not None and tint:
            self._tint(self._depth.offending(d))
        if self.cam.orthographic:  # the picture's height in metres, whatever the release's fovy
            for c in self.scene.camera:
                c.frustum_top, c.frustum_bottom = (self.room_camera.height_m / 2,
                                                   -self.room_camera.height_m / 2)
        add_floor_grid(self.scene, self.outline, a.floor_z, self.view.grid)
        mj.mjr_render(self._rect, self.scene, self.con)
        text = "\n".join([" ".join(t for t in (self.title, label) if t), *lines]).strip()
        if text:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, mj.mjtGridPos.mjGRID_TOPLEFT, self._rect,
                           text, "", self.con)
        mj.mjr_readPixels(self._rgb, None, self._rect, self.con)
        return np.flipud(self._rgb).copy()

    def _tint(self, geom_ids: np.ndarray) -> None:
        """Draw these model geoms red and self-lit (visible in shadow too)."""
        if not len(geom_ids):
            return
        want = set(int(g) for g in geom_ids)
        for k in range(self.scene.ngeom):
            g = self.scene.geoms[k]
            if g.objtype == mujoco.mjtObj.mjOBJ_GEOM and g.objid in want:
                g.rgba[:] = OFFENDING_RGBA
                g.emission = OFFENDING_EMISSION

    def close(self) -> None:
        self.con.free()
        self._ctx.free()


def _font_scale(height: int) -> Any:
    """Caption font for a picture ``height`` px tall: small pictures get small text."""
    fs = mujoco.mjtFontScale
    return fs.mjFONTSCALE_50 if height < 240 else (fs.mjFONTSCALE_100 if height < 400 else
                                                   fs.mjFONTSCALE_150)


def _light(m: Any, shadows: bool) -> None:
    """Lighting of a render model: with shadows and a scene light, the headlight dimmed so the
    scene's lights (casting shadows) dominate and a shadow is visibly darker than the floor;
    else the headlight bright enough on its own."""
    if shadows and m.nlight:
        m.vis.headlight.ambient[:] = HEADLIGHT_SHADOWS[0]
        m.vis.headlight.diffuse[:] = HEADLIGHT_SHADOWS[1]
        m.vis.headlight.specular[:] = 0.05
        m.light_castshadow[:] = 1
    else:
        m.vis.headlight.ambient[:] = np.maximum(m.vis.headlight.ambient, 0.35)
        m.vis.headlight.diffuse[:] = np.maximum(m.vis.headlight.diffuse, 0.5)


def default_azimuth(outline: np.ndarray) -> float:
    """Camera azimuth (deg) with the room's long side across the picture, seen obliquely."""
    ext = outline.max(axis=0) - outline.min(axis=0)
    return 90.0 + 20.0 if ext[0] >= ext[1] else 20.0


def _even(n: int) -> int:
    return n + (n % 2)


class SideBySide:
    """Local room + user (left) and remote room + avatar (right), rendered frame by frame.

    The room camera looks at both rooms from the same direction with the same metres per pixel
    (orthographic, the height both rooms need), so the avatar is drawn at the user's scale and
    a smaller remote room looks smaller. With ``view.marks`` each half is captioned with the time,
    the active contacts and, on a penetration > 1 cm, its depth (and "LOCOMOTION COLLISION"),
    with the offending furniture geoms red."""

    def __init__(self, user: Motion, avatar: Motion, pair: Any, roles: Roles,
                 view: ViewConfig | None = None) -> None:
        view = view or ViewConfig()
        view = replace(view, width=_even(view.width), height=_even(view.height))
        if user.skeleton.n_joints != avatar.skeleton.n_joints:
            raise BenchError("render: user and avatar skeletons differ in joint count")
        self.user, self.avatar = user, avatar
        self.n = min(len(user), len(avatar))
        ua = build_avatar_model(pair.local, user.skeleton, roles, rgba=USER_RGBA)
        aa = build_avatar_model(pair.remote, avatar.skeleton, roles, rgba=AVATAR_RGBA)
        outlines = [room_outline(pair.local, ua), room_outline(pair.remote, aa)]
        az = view.azimuth if view.azimuth is not None else default_azimuth(outlines[0])
        cams = room_camera([fit_points(pair.local, ua), fit_points(pair.remote, aa)],
                           [ua.floor_z, aa.floor_z], az, view.elevation, view.width / view.height,
                           CAPTION_BAND if view.marks else 0.0)
        view = replace(view, azimuth=az)
        self.left = SceneView(ua, view, "local: user", outlines[0], cams[0])
        self.right = SceneView(aa, view, "remote: avatar", outlines[1], cams[1])
        self.marks = frame_marks(pair, user, avatar, roles) if view.marks else None
        self._qu = ua.qpos_of(user.root_pos[:self.n], user.rotations[:self.n])
        self._qa = aa.qpos_of(avatar.root_pos[:self.n], avatar.rotations[:self.n])

    def captions(self, i: int) -> tuple[list[str], list[str]]:
        """Caption lines below the title of frame ``i``: (user's, avatar's)."""
        if self.marks is None:
            return [], []
        out = []
        for side in (self.marks.local, self.marks.remote):
            lines = [f"contacts: {side.contact_text(i)}"]
            pen = side.penetration_text(i)
            if pen:
                lines.append(f"penetration {pen} (red)")
            out.append(lines)
        if self.marks.collision[i]:
            out[1].append("LOCOMOTION COLLISION")
        return out[0], out[1]

    def frame(self, i: int) -> np.ndarray:
        """(H, 2W, 3) picture of motion frame ``i``."""
        t = f"t={i / self.user.fps:.2f} s"
        cu, ca = self.captions(i)
        mk = self.marks  # the per-geom test only on frames the probe found > 1 cm deep
        deep = (True, True) if mk is None else (mk.local.depth[i] > DEEP_M,
                                                mk.remote.depth[i] > DEEP_M)
        lf = self.left.render(self._qu[i], self.user.root_pos[i, :2], t, cu, deep[0])
        rf = self.right.render(self._qa[i], self.avatar.root_pos[i, :2], t, ca, deep[1])
        return np.concatenate([lf, rf], axis=1)

    def close(self) -> None:
        self.left.close()
        self.right.close()


def sample_frames(n_frames: int, src_fps: float, out_fps: float) -> np.ndarray:
    """Motion frame indices shown at ``out_fps`` (nearest earlier frame, no interpolation)."""
    duration = (n_frames - 1) / src_fps
    k = np.arange(int(np.floor(duration * out_fps + 1e-9)) + 1)
    return np.minimum(np.round(k * src_fps / out_fps).astype(int), n_frames - 1)


def render_video(user: Motion, avatar: Motion, pair: Any, roles: Roles, out: str | Path,
                 fps: float = 30.0, view: ViewConfig | None = None, progress: bool = True
                 ) -> int:
    """Write an MP4 of user | avatar side by side at ``fps``; returns the number of frames."""
    import imageio.v2 as imageio

    sbs = SideBySide(user, avatar, pair, roles, view)
    idx = sample_frames(sbs.n, user.fps, fps)
    try:
        with output_atomic(out, "render") as tmp, imageio.get_writer(
                tmp, fps=fps, codec="libx264", macro_block_size=1, pixelformat="yuv420p",
                quality=7) as w:
            for i in tqdm(idx, desc="render", unit="frame", disable=not progress):
                w.append_data(sbs.frame(int(i)))
    finally:
        sbs.close()
    return len(idx)


def render_frames_png(user: Motion, avatar: Motion, pair: Any, roles: Roles, out: str | Path,
                      frames: Sequence[int] | int = 6, view: ViewConfig | None = None,
                      columns: int = 2) -> list[int]:
    """Contact sheet PNG: ``frames`` (indices, or a count spread over the clip) of user | avatar
    pictures in a grid of ``columns`` pairs per row. Returns the frame indices drawn."""
    import imageio.v2 as imageio

    sbs = SideBySide(user, avatar, pair, roles, view)
    try:
        if isinstance(frames, int):
            frames = np.linspace(0, sbs.n - 1, max(1, frames)).round().astype(int).tolist()
        idx = [int(i) for i in frames]
        bad = [i for i in idx if not 0 <= i < sbs.n]
        if bad:
            raise BenchError(f"render: frame {bad[0]} outside 0..{sbs.n - 1}")
        pics = [sbs.frame(i) for i in idx]
    finally:
        sbs.close()
    h, w, _ = pics[0].shape
    rows = (len(pics) + columns - 1) // columns
    sheet = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for k, p in enumerate(pics):
        r, c = divmod(k, columns)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = p
    with output_atomic(out, "render") as tmp:
        imageio.imwrite(tmp, sheet)
    return idx
