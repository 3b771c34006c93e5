"""Top view of both rooms with furniture footprints and root/foot paths (paper Figs. 6, 12, 13).

Both rooms are drawn at one scale (equal metres per pixel, by construction: each panel's size in
pixels is its room's extent times one pixels-per-metre factor), so a smaller remote room looks
smaller. The root path is coloured by time; the events that decide a verdict are marked on the
avatar's path and listed, with the scales, in ``paths.json`` beside the PNG:

- ``penetration``: the avatar's body more than ``PEN_EVENT_M`` (1 cm) inside furniture;
- ``locomotion_collision``: that, while the user is neither inside furniture by more than 1 cm
  nor touching any (the ``locomotion_collision_frames`` metric, frame by frame);
- ``contact_lost``: a key joint of the user touches an object and the avatar's does not;
- ``path_warp``: the user walks straight (within ``STRAIGHT_M`` of the chord over
  ``WARP_WINDOW_S``) while the avatar's root deviates from its own chord by ``WARP_M`` more than
  the user's does (a mapping that bends a straight walk into a wave).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.roles import KEY_JOINTS
from bench.clips.signals import runs
from bench.io import atomic_path

PEN_EVENT_M = 0.01  # m: furniture depth that makes a penetration event (the metrics' DEEP_M)
STRAIGHT_M = 0.10  # m: the user's path counts as straight within this of its chord (gait sway)
WARP_M = 0.10  # m: the avatar's path deviating this much more than the user's is a warp
WARP_WINDOW_S = 2.0  # s: window over which straightness is judged
PX_PER_M = 90.0  # pixels per metre in both panels
DPI = 100
_MARGIN_PX = (70, 30, 120, 40)  # left, right, bottom, top around each panel
_EVENT_STYLE = {
    "penetration": dict(marker="x", color="tab:red", ms=6, label="penetration > 1 cm"),
    "locomotion_collision": dict(marker="^", color="magenta", ms=5, label="locomotion collision"),
    "contact_lost": dict(marker="D", color="darkorange", ms=4, label="contact lost"),
    "path_warp": dict(color="black", lw=7, alpha=0.2, solid_capstyle="round",
                      label="straight walk warped"),
}


def _chord_deviation(xy: np.ndarray) -> float:
    """Largest distance (m) of the points (N, 2) from the chord joining the first and last."""
    a, b = xy[0], xy[-1]
    ab = b - a
    n = float(np.hypot(*ab))
    if n < 1e-9:
        return float(np.linalg.norm(xy - a, axis=1).max())
    return float(np.abs(ab[0] * (xy[:, 1] - a[1]) - ab[1] * (xy[:, 0] - a[0])).max() / n)


def _warp_mask(user_xy: np.ndarray, avatar_xy: np.ndarray, fps: float) -> np.ndarray:
    """Frames (F,) inside a window where the user walks straight and the avatar bends."""
    F = len(user_xy)
    w = max(2, int(round(WARP_WINDOW_S * fps)))
    mask = np.zeros(F, bool)
    step = max(1, w // 4)
    for s in range(0, max(F - w, 0) + 1, step):
        u, a = user_xy[s:s + w], avatar_xy[s:s + w]
        if np.hypot(*(u[-1] - u[0])) < 0.5:  # not walking: turning in place is no warp
            continue
        du = _chord_deviation(u)
        if du <= STRAIGHT_M and _chord_deviation(a) > du + WARP_M:
            mask[s:s + w] = True
    return mask


def path_events(per_frame: dict[str, np.ndarray], user_xy: np.ndarray, avatar_xy: np.ndarray,
                fps: float) -> list[dict[str, Any]]:
    """Event runs (see the module docstring) from a run's per-frame columns: each a dict with
    ``kind``, ``start_frame``, ``end_frame`` (inclusive), ``start_s``, ``end_s`` and, where it
    applies, ``joint`` and ``max_depth_m``."""
    F = len(avatar_xy)
    events: list[dict[str, Any]] = []

    def add(kind: str, mask: np.ndarray, **extra: Any) -> None:
        for s, e in runs(mask):
            ev = {"kind": kind, "start_frame": s, "end_frame": e, "start_s": round(s / fps, 4),
                  "end_s": round(e / fps, 4), **extra}
            if kind in ("penetration", "locomotion_collision"):
                ev["max_depth_m"] = round(float(depth[s:e + 1].max()), 4)
            events.append(ev)

    depth = np.asarray(per_frame.get("avatar_pen_furniture_m", np.zeros(F)), float)
    user_depth = np.asarray(per_frame.get("user_pen_furniture_m", np.zeros(F)), float)
    deep = depth > PEN_EVENT_M
    add("penetration", deep)
    user_touch = np.zeros(F, bool)
    for name in KEY_JOINTS:
        u = per_frame.get(f"user_contact_{name}")
        a = per_frame.get(f"avatar_contact_{name}")
        if u is None or a is None:
            continue
        u_on = np.array([bool(x) for x in u])
        a_on = np.array([bool(x) for x in a])
        user_touch |= u_on
        add("contact_lost", u_on & ~a_on, joint=name)
    add("locomotion_collision", deep & (user_depth <= PEN_EVENT_M) & ~user_touch)
    add("path_warp", _warp_mask(user_xy, avatar_xy, fps))
    return sorted(events, key=lambda ev: (ev["start_frame"], ev["kind"]))


def _extent(scene, pad: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    room = np.asarray(scene.room, float)
    return room.min(axis=0) - pad, room.max(axis=0) + pad


def _draw_room(ax, scene, title: str) -> None:
    from matplotlib.patches import Polygon

    room = np.asarray(scene.room)
    ax.add_patch(Polygon(room, closed=True, fill=False, lw=1.5, ec="0.2"))
    for name, obj in scene.objects.items():
        fp = np.asarray(obj.footprint())
        ax.add_patch(Polygon(fp, closed=True, fc="0.85", ec="0.4", lw=1.0))
        c = fp.mean(axis=0)
        ax.text(c[0], c[1], name, ha="center", va="center", fontsize=7, color="0.25")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_paths(pair, user_pos: np.ndarray, avatar_pos: np.ndarray, roles, path: str | Path,
               title: str = "", per_frame: dict[str, np.ndarray] | None = None,
               fps: float = 120.0, json_path: str | Path | None = None) -> dict[str, Any]:
    """Write the two-panel PNG at ``path`` (user in the local room, avatar in the remote room,
    one scale) and its ``.json`` (``paths.json``) beside it; return what the JSON holds: ``local_m_per_px``,
    ``remote_m_per_px`` (measured on the drawn axes), ``events`` (:func:`path_events`).

    ``user_pos``/``avatar_pos`` are world joint positions (F, J, 3); root path coloured by time,
    feet dotted and dashed, start a circle and end a square."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ext = [_extent(pair.local), _extent(pair.remote)]
    sizes = [(hi - lo) * PX_PER_M for lo, hi in ext]  # panel sizes in px, one scale
    ml, mr, mb, mt = _MARGIN_PX
    cbar_px = 100
    W = sum(s[0] + ml + mr for s in sizes) + cbar_px
    H = max(s[1] for s in sizes) + mb + mt + (30 if title else 0)
    fig = plt.figure(figsize=(W / DPI, H / DPI), dpi=DPI)
    F = len(avatar_pos)
    t = np.arange(F) / fps
    events = path_events(per_frame or {}, user_pos[:, roles.root, :2],
                         avatar_pos[:, roles.root, :2], fps) if per_frame is not None else []
    x0 = 0.0
    axes = []
    sc = None
    for k, (scene, pos, label, color) in enumerate((
        (pair.local, user_pos, "user (local room)", "tab:blue"),
        (pair.remote, avatar_pos, "avatar (remote room)", "tab:red"),
    )):
        (lo, hi), (w, h) = ext[k], sizes[k]
        ax = fig.add_axes([(x0 + ml) / W, mb / H, w / W, h / H])
        x0 += w + ml + mr
        _draw_room(ax, scene, label)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("auto")  # the axes box already has the room's proportions
        root = pos[:, roles.root, :2]
        ax.plot(root[:, 0], root[:, 1], color=color, lw=0.8, alpha=0.5)
        sc = ax.scatter(root[:, 0], root[:, 1], c=t[:len(root)], cmap="viridis", s=3, zorder=3,
                        label="root (colour: time)")
        for side, ls in ((0, ":"), (1, "--")):
            f = roles.foot[side]
            ax.plot(pos[:, f, 0], pos[:, f, 1], color=color, lw=0.8, ls=ls, alpha=0.7,
                    label=("left foot", "right foot")[side])
        ax.plot(*root[0], "o", color="k", mfc="w", ms=7, zorder=4, label="start")
        ax.plot(*root[-1], "s", color="k", mfc="w", ms=7, zorder=4, label="end")
        if k == 1:
            for kind, style in _EVENT_STYLE.items():
                idx = [f for ev in events if ev["kind"] == kind
                       for f in range(ev["start_frame"], ev["end_frame"] + 1)]
                if not idx:
                    continue
                style = dict(style)
                lab = f"{style.pop('label')} ({len(idx)} frames)"
                if kind == "path_warp":  # a band under the path, one stroke per run
                    for j, ev in enumerate(e for e in events if e["kind"] == kind):
                        seg = root[ev["start_frame"]:ev["end_frame"] + 1]
                        ax.plot(seg[:, 0], seg[:, 1], zorder=2, label=lab if j == 0 else None,
                                **style)
                    continue
                sub = idx[::max(1, len(idx) // 60)]  # at most ~60 markers per kind
                ax.plot(root[sub, 0], root[sub, 1], ls="none", zorder=5, label=lab, **style)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -60 / max(sizes[k][1], 1.0)), ncol=4,
                  fontsize=7, frameon=False)
        axes.append(ax)
    cax = fig.add_axes([(x0 + 10) / W, mb / H, 14 / W, max(s[1] for s in sizes) / H])
    fig.colorbar(sc, cax=cax, label="time (s)")
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 12 / H)
    fig.canvas.draw()
    scales = []
    for ax in axes:
        bb = ax.get_window_extent()
        x_lo, x_hi = ax.get_xlim()
        scales.append((x_hi - x_lo) / bb.width)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    info = {"local_m_per_px": scales[0], "remote_m_per_px": scales[1], "events": events}
    with atomic_path(json_path or path.with_suffix(".json")) as tmp:  # json_path: a staged temp
        tmp.write_text(json.dumps(info, indent=1))
    return info
