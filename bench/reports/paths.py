"""Top view of both rooms with furniture footprints and root/foot paths (paper Figs. 6, 12, 13)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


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
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    pad = 0.3
    ax.set_xlim(room[:, 0].min() - pad, room[:, 0].max() + pad)
    ax.set_ylim(room[:, 1].min() - pad, room[:, 1].max() + pad)


def plot_paths(pair, user_pos: np.ndarray, avatar_pos: np.ndarray, roles, path: str | Path,
               title: str = "") -> Path:
    """Write a two-panel PNG: user in the local room, avatar in the remote room.

    ``user_pos``/``avatar_pos`` are world joint positions (F, J, 3); root path solid, feet dotted.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    for ax, scene, pos, label, color in (
        (axes[0], pair.local, user_pos, "user (local room)", "tab:blue"),
        (axes[1], pair.remote, avatar_pos, "avatar (remote room)", "tab:red"),
    ):
        _draw_room(ax, scene, label)
        ax.plot(pos[:, roles.root, 0], pos[:, roles.root, 1], color=color, lw=1.8, label="root")
        for side, ls in ((0, ":"), (1, "--")):
            f = roles.foot[side]
            ax.plot(pos[:, f, 0], pos[:, f, 1], color=color, lw=0.8, ls=ls, alpha=0.7,
                    label=("left foot", "right foot")[side])
        ax.plot(*pos[0, roles.root, :2], "o", color=color, ms=5)
        ax.plot(*pos[-1, roles.root, :2], "s", color=color, ms=5)
        ax.legend(loc="upper right", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=11)
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
