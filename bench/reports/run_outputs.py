"""The files of one adaptation run: avatar.bvh, metrics.json, frames.csv, paths.png and paths.json."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from adapter.motion.bvh import write_bvh
from bench.io import OutputDir, json_default
from bench.pipeline import AdaptResult, LoadedClip, lined_up
from bench.reports.paths import plot_paths


def write_outputs(result: AdaptResult, clip: LoadedClip, pair, roles, out: str | os.PathLike |
                  OutputDir, extra: dict | None = None, prefix: str = "", force: bool = False
                  ) -> Path:
    """Write avatar.bvh, metrics.json, frames.csv, paths.png and paths.json into ``out`` (a
    folder path, claimed for ``adapt``, or a claimed :class:`bench.io.OutputDir`; ``prefix`` a
    sub-folder such as ``tps/``). The files are staged as temporary files and renamed together
    at the end, so a failed run changes none of them; nothing else in the folder is touched."""
    od = out if isinstance(out, OutputDir) else OutputDir.claim(out, "adapt", force)
    metrics = dict(result.metrics)
    if extra:
        metrics.update(extra)
    avatar, lineup = lined_up(result.avatar, clip)  # replaces the input frame for frame
    metrics["avatar_bvh"] = lineup
    layout = lineup.pop("layout")
    with od.stage():
        with od.atomic(prefix + "avatar.bvh") as tmp:
            write_bvh(avatar, tmp, layout=layout)
        od.write_text(prefix + "metrics.json", json.dumps(metrics, indent=2,
                                                          default=json_default))
        with od.atomic(prefix + "frames.csv") as tmp:
            _write_frames_csv(result.per_frame, len(result.avatar), result.avatar.fps, tmp)
        with od.atomic(prefix + "paths.png") as tmp, od.atomic(prefix + "paths.json") as tmpj:
            # the plot draws the root and the feet: FK keeps only those three joints (a long
            # clip's two full (F, J, 3) position arrays were adapt's peak, ~40 MB each per 40k
            # frames); plot_paths reads .root and .foot, here rows 0 and 1, 2
            keep = (roles.root, *roles.foot)
            plot_paths(pair, clip.motion.positions(keep), result.avatar.positions(keep),
                       SimpleNamespace(root=0, foot=(1, 2)), tmp,
                       title=f"{clip.name}: {pair.name}, {result.metrics['method']}",
                       per_frame=result.per_frame, fps=result.avatar.fps, json_path=tmpj)
    return od.root / prefix if prefix else od.root


def _write_frames_csv(per_frame: dict[str, np.ndarray], n: int, fps: float, path: Path) -> None:

    cols = [k for k, v in per_frame.items() if np.ndim(v) == 1 and len(v) == n]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "time_s", *cols])
        for i in range(n):
            row = [i, f"{i / fps:.4f}"]
            for c in cols:
                v = per_frame[c][i]
                row.append(f"{v:.6g}" if isinstance(v, float | np.floating) else
                           (int(v) if isinstance(v, bool | np.bool_) else v))
            w.writerow(row)
