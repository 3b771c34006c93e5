"""Contact sheets of a clip: stick figures (side and top views) with the furniture footprints.

Used to look at generated and fitted clips (``python -m bench.reports.contact_sheet`` writes the default
clip's sheets to /tmp). Matplotlib with the Agg backend; nothing here runs in tests' hot paths.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.skeleton import Motion
from bench.io import atomic_path
from bench.motion_gen.pose import rig_for


def _bones(motion: Motion) -> list[tuple[int, int]]:
    return [(int(p), j) for j, p in enumerate(motion.skeleton.parents) if p >= 0]


def contact_sheet(motion: Motion, scene: Any, path: str | Path, labels: Any = None,
                  n: int = 12) -> Path:
    """PNG of ``n`` evenly spaced frames: side view (x-z, with the object outlines' heights)
    over top view (x-y with footprints), the label of each frame in its title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = motion.positions()
    frames = np.linspace(0, len(motion) - 1, n).astype(int)
    bones = _bones(motion)
    cols = min(n, 6)
    rows = 2 * int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.6 * rows), squeeze=False)
    for k, f in enumerate(frames):
        r, c = 2 * (k // cols), k % cols
        side, top = axes[r, c], axes[r + 1, c]
        P = pos[f]
        h = P[0]  # centre the views on the pelvis
        # side view in the body's sagittal plane: horizontal axis = distance along x
        for a, b in bones:
            side.plot(P[[a, b], 0], P[[a, b], 2], "k-", lw=1)
            top.plot(P[[a, b], 0], P[[a, b], 1], "k-", lw=1)
        for name, obj in scene.objects.items():
            fp = obj.footprint()
            fpc = np.vstack([fp, fp[:1]])
            top.fill(fpc[:, 0], fpc[:, 1], alpha=0.3)
            top.text(fp[:, 0].mean(), fp[:, 1].mean(), name, fontsize=6, clip_on=True)
            for g in obj.geoms:
                glo, ghi = g.world_aabb
                side.add_patch(plt.Rectangle((glo[0], glo[2]), ghi[0] - glo[0], ghi[2] - glo[2],
                                             alpha=0.25))
        side.axhline(0, color="g", lw=0.8)
        side.set_xlim(h[0] - 1.0, h[0] + 1.0)
        side.set_ylim(-0.05, 1.95)
        top.set_xlim(h[0] - 1.0, h[0] + 1.0)
        top.set_ylim(h[1] - 1.0, h[1] + 1.0)
        for ax in (side, top):
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
        title = f"f{f} t={f / motion.fps:.1f}s"
        if labels is not None:
            cont = ",".join(f"{j}:{o}" for j, o in zip(("R", "lh", "rh", "lf", "rf"),
                                                         labels.contacts[f], strict=True) if o)
            title += f"\n{labels.actions[f]} {cont}"
        side.set_title(title, fontsize=7)
        side.set_xlabel("x (m)", fontsize=6)
        side.set_ylabel("z (m)", fontsize=6)
        top.set_xlabel("x (m)", fontsize=6)
        top.set_ylabel("y (m)", fontsize=6)
    fig.tight_layout(h_pad=2.0)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80)
    plt.close(fig)
    return Path(path)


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
