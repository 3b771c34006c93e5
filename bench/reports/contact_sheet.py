"""Contact sheets of a clip: stick figures (side and top views) with the furniture footprints.

Used to look at generated and fitted clips (``python -m bench.reports.contact_sheet [OUT_DIR]``
writes the default clip's sheet and top view, default /tmp). Every panel has the same scale and a
grid; the objects the body is more than 1 cm inside are red, the titles name the time, the
contacts and the penetration (MuJoCo probe). Matplotlib with the Agg backend; nothing here runs
in tests' hot paths.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.roles import KEY_JOINTS, roles_for
from adapter.motion.skeleton import Motion
from bench.io import atomic_path
from bench.motion_gen.pose import rig_for
from bench.pipeline import default_clip
from bench.probe.cache import probe_for
from metrics.contact import CONTACT_DIST_M, contacts_from_distance
from metrics.penetration import DEEP_M

GRID_M = 0.5  # m between grid lines in every panel (one scale: each panel spans WINDOW_M)
WINDOW_M = 2.0  # m, width of every panel, centred on the pelvis
SHADOW_COLOR = "0.55"  # the body's vertical projection on the floor (side view)


def _bones(motion: Motion) -> list[tuple[int, int]]:
    return [(int(p), j) for j, p in enumerate(motion.skeleton.parents) if p >= 0]


def _marks(motion: Motion, scene: Any) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]] | None:
    """(object_depth (F, n_obj) m, contacts (F, 5) object index or -1, object names) from the
    MuJoCo probe; None when the scene has no MJCF model to probe."""
    if getattr(scene, "path", None) is None and getattr(scene, "xml", None) is None:
        return None
    res = probe_for(scene, motion.skeleton, roles_for(motion.skeleton)).measure_motion(motion)
    return res.object_depth, contacts_from_distance(res.key_dist, CONTACT_DIST_M), \
        res.object_names


def contact_sheet(motion: Motion, scene: Any, path: str | Path, labels: Any = None,
                  n: int = 12) -> Path:
    """PNG of ``n`` evenly spaced frames: side view (x-z, with the object outlines' heights and
    the body's shadow on the floor) over top view (x-y with footprints), every panel at one scale
    (``WINDOW_M`` wide, grid every ``GRID_M``). Each frame's title: time, the active contacts
    (the labels' when given, else the probe's: key joint within 2 cm of an object) and any
    penetration deeper than 1 cm, whose objects are drawn red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = motion.positions()
    frames = np.linspace(0, len(motion) - 1, n).astype(int)
    bones = _bones(motion)
    marks = _marks(motion, scene)
    cols = min(n, 6)
    rows = 2 * int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.7 * rows), squeeze=False)
    half = WINDOW_M / 2
    for k, f in enumerate(frames):
        r, c = 2 * (k // cols), k % cols
        side, top = axes[r, c], axes[r + 1, c]
        P = pos[f]
        h = P[0]  # centre the views on the pelvis
        hit = set()
        if marks is not None:
            depth, _, names = marks
            hit = {names[i] for i in np.flatnonzero(depth[f] > DEEP_M)}
        floor = getattr(scene, "floor_z", 0.0)
        side.plot([P[:, 0].min(), P[:, 0].max()], [floor, floor], color=SHADOW_COLOR, lw=4,
                  solid_capstyle="round", zorder=1)
        for a, b in bones:
            side.plot(P[[a, b], 0], P[[a, b], 2], "k-", lw=1, zorder=3)
            top.plot(P[[a, b], 0], P[[a, b], 1], "k-", lw=1, zorder=3)
        for name, obj in scene.objects.items():
            red = name in hit
            fp = obj.footprint()
            fpc = np.vstack([fp, fp[:1]])
            top.fill(fpc[:, 0], fpc[:, 1], alpha=0.5 if red else 0.3,
                     color="red" if red else None)
            top.text(fp[:, 0].mean(), fp[:, 1].mean(), name, fontsize=6, clip_on=True)
            for g in obj.geoms:
                glo, ghi = g.world_aabb
                side.add_patch(plt.Rectangle((glo[0], glo[2]), ghi[0] - glo[0], ghi[2] - glo[2],
                                             alpha=0.5 if red else 0.25,
                                             color="red" if red else None))
        side.axhline(floor, color="g", lw=0.8)
        side.set_xlim(h[0] - half, h[0] + half)
        side.set_ylim(floor - 0.05, floor + WINDOW_M - 0.05)
        top.set_xlim(h[0] - half, h[0] + half)
        top.set_ylim(h[1] - half, h[1] + half)
        for ax in (side, top):
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            ax.xaxis.set_major_locator(plt.MultipleLocator(GRID_M))
            ax.yaxis.set_major_locator(plt.MultipleLocator(GRID_M))
            ax.grid(alpha=0.35, lw=0.5)
        side.set_title(_title(motion, f, labels, marks), fontsize=7)
        side.set_xlabel("x (m)", fontsize=6)
        side.set_ylabel("z (m)", fontsize=6)
        top.set_xlabel("x (m)", fontsize=6)
        top.set_ylabel("y (m)", fontsize=6)
    fig.tight_layout(h_pad=2.0)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return Path(path)


def _title(motion: Motion, f: int, labels: Any, marks: Any) -> str:
    """"f120 t=1.0 s / action / contacts / penetration" of frame ``f``."""
    lines = [f"f{f} t={f / motion.fps:.2f} s" + (f" {labels.actions[f]}" if labels else "")]
    if labels is not None:
        on = [f"{j}-{o}" for j, o in zip(KEY_JOINTS, labels.contacts[f], strict=True) if o]
    elif marks is not None:
        _, con, names = marks
        on = [f"{j}-{names[o]}" for j, o in zip(KEY_JOINTS, con[f], strict=True) if o >= 0]
    else:
        on = []
    lines.append("contacts: " + (", ".join(on) if on else "none"))
    if marks is not None:
        depth, _, names = marks
        deep = [f"{100 * depth[f, i]:.1f} cm {names[i]}" for i in np.flatnonzero(depth[f] > DEEP_M)]
        if deep:
            lines.append("penetration: " + ", ".join(deep))
    return "\n".join(lines)


def top_view(motion: Motion, scene: Any, path: str | Path) -> Path:
    """PNG of the whole clip from above: room, footprints, pelvis path and foot plants."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    rig = rig_for(motion.skeleton)
    pos = motion.positions()
    fig, ax = plt.subplots(figsize=(8, 7))
    room = getattr(scene, "room", None)
    if room is not None:
        rc = np.vstack([room, room[:1]])
        ax.plot(rc[:, 0], rc[:, 1], "k-")
    for name, obj in scene.objects.items():
        fp = obj.footprint()
        fpc = np.vstack([fp, fp[:1]])
        ax.fill(fpc[:, 0], fpc[:, 1], alpha=0.3)
        ax.text(fp[:, 0].mean(), fp[:, 1].mean(), name, fontsize=8)
    ax.plot(pos[:, rig.root, 0], pos[:, rig.root, 1], "b-", lw=1, label="pelvis")
    for s, col in ((0, "r"), (1, "g")):
        a = pos[:, rig.foot[s]]
        v = np.linalg.norm(np.diff(a, axis=0), axis=1) * motion.fps
        planted = np.concatenate([[True], v < 0.02]) & (a[:, 2] < 0.1)
        ax.plot(a[planted, 0], a[planted, 1], col + ".", ms=2,
                label=("left" if s == 0 else "right") + " foot planted")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=8)
    ax.set_title(f"{motion.source}: top view")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
    return Path(path)


if __name__ == "__main__":
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp")
    clip, pair = default_clip()
    print(contact_sheet(clip.motion, pair.local, out / "contact_sheet.png", clip.labels))
    print(top_view(clip.motion, pair.local, out / "top_view.png"))
