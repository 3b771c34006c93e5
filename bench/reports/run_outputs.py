"""The files of one adaptation run: avatar.bvh, metrics.json, frames.csv, paths.png and paths.json."""

from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from adapter.motion.bvh import write_bvh
from bench.pipeline import AdaptResult, LoadedClip, lined_up
from bench.reports.paths import plot_paths


def write_outputs(result: AdaptResult, clip: LoadedClip, pair, roles, out: str | os.PathLike,
                  extra: dict | None = None) -> Path:
    """Write avatar.bvh, metrics.json, frames.csv, paths.png and paths.json to ``out`` atomically
    (a temporary folder beside it, moved into place), so a failed run leaves no partial files."""

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        avatar, lineup = lined_up(result.avatar, clip)  # replaces the input frame for frame
        write_bvh(avatar, tmp / "avatar.bvh", layout=lineup.pop("layout"))
        metrics = dict(result.metrics)
        metrics["avatar_bvh"] = lineup
        if extra:
            metrics.update(extra)
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2, default=_json_default))
        _write_frames_csv(result.per_frame, len(result.avatar), result.avatar.fps,
                          tmp / "frames.csv")
        plot_paths(pair, clip.motion.positions(), result.avatar.positions(), roles,
                   tmp / "paths.png", title=f"{clip.name}: {pair.name}, {result.metrics['method']}",
                   per_frame=result.per_frame, fps=result.avatar.fps)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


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
