"""Sweep plots: size x orientation heatmaps per metric and method, and parameter-study curves.

Heatmaps (Sec. 9.5 grid): one PNG per metric with one panel per method; rows are room size
differences (%), columns object orientation differences (deg); each cell is the mean over clips and
parameter values; invalid variants are grey with an "x". Curves: a metric against a swept
AdapterConfig parameter (paper Figs. 11, 15) or against room size (Figs. 6, 16).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bench.io import atomic_path
from bench.studies.score import ACCEPTABLE, add_scores

# metric -> (label with unit, scale applied before plotting, higher is better)
METRIC_INFO: dict[str, tuple[str, float, bool]] = {
    "score": ("plausibility score (1-5)", 1.0, True),
    "penetration_furniture_max_m": ("furniture penetration max (cm)", 100.0, False),
    "penetration_furniture_mean_m": ("furniture penetration mean (cm)", 100.0, False),
    "penetration_floor_max_m": ("floor penetration max (cm)", 100.0, False),
    "float_mean_m": ("float mean (cm)", 100.0, False),
    "skate_mm": ("foot skate (mm)", 1.0, False),
    "skate_ratio": ("foot skating ratio", 1.0, False),
    "contact_precision": ("contact precision", 1.0, True),
    "contact_recall": ("contact recall", 1.0, True),
    "contact_error_mean_m": ("contact error mean (cm)", 100.0, False),
    "locomotion_collision_frames": ("locomotion collision frames", 1.0, False),
    "jerk_mean": ("jerk mean (m/s^3)", 1.0, False),
    "step_length_mean_m": ("step length mean (m)", 1.0, True),
    "heading_error_mean_deg": ("heading error mean (deg)", 1.0, False),
    "heading_error_max_deg": ("heading error max (deg)", 1.0, False),
    "root_onset_distance_m": ("onset: user root-object distance (m)", 1.0, True),
    "foot_overlap_frac": ("frames with ankles < 10 cm apart (fraction)", 1.0, False),
}
HEATMAP_METRICS = ("score", "penetration_furniture_max_m", "penetration_floor_max_m",
                   "float_mean_m", "skate_mm", "contact_recall", "jerk_mean",
                   "step_length_mean_m")


def _label(metric: str) -> tuple[str, float, bool]:
    return METRIC_INFO.get(metric, (metric, 1.0, False))


def _num(v: Any) -> float:
    if v is None or isinstance(v, bool | str):
        return float("nan")
    return float(v)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def grid(rows: list[dict[str, Any]], metric: str, method: str
         ) -> tuple[list[float], list[float], np.ndarray, np.ndarray]:
    """(sizes, yaws, values (S,Y) mean over clips/params, invalid mask (S,Y)) of one method."""
    mine = [r for r in rows if r.get("method") == method]
    sizes = sorted({float(r["size"]) for r in mine})
    yaws = sorted({float(r["yaw_deg"]) for r in mine})
    vals = np.full((len(sizes), len(yaws)), np.nan)
    invalid = np.zeros_like(vals, dtype=bool)
    si = {s: i for i, s in enumerate(sizes)}
    yi = {y: j for j, y in enumerate(yaws)}
    acc: dict[tuple[int, int], list[float]] = {}
    for r in mine:
        i, j = si[float(r["size"])], yi[float(r["yaw_deg"])]
        if r.get("status") == "invalid_variant":
            invalid[i, j] = True
        elif r.get("status", "ok") == "ok":
            acc.setdefault((i, j), []).append(_num(r.get(metric)))
    for (i, j), v in acc.items():
        invalid[i, j] = False
        finite = [x for x in v if not math.isnan(x)]
        vals[i, j] = sum(finite) / len(finite) if finite else np.nan
    return sizes, yaws, vals, invalid


def heatmap(rows: list[dict[str, Any]], metric: str, path: str | Path) -> Path:
    """One PNG: the metric over size x yaw, one panel per method."""
    plt = _plt()
    rows = add_scores(rows)
    methods = sorted({r["method"] for r in rows})
    label, scale, higher_better = _label(metric)
    grids = [grid(rows, metric, m) for m in methods]
    allv = np.concatenate([g[2].ravel() * scale for g in grids])
    finite = allv[np.isfinite(allv)]
    if metric == "score":
        vmin, vmax = 1.0, 5.0
    elif finite.size:
        vmin, vmax = float(finite.min()), float(finite.max())
        if vmax - vmin < 1e-12:
            vmin, vmax = vmin - 0.5, vmax + 0.5
    else:
        vmin, vmax = 0.0, 1.0
    cmap = plt.get_cmap("RdYlGn" if higher_better else "RdYlGn_r").copy()
    cmap.set_bad("0.8")
    w = max(4.5, 0.55 * max(len(g[1]) for g in grids) + 2.0)
    h = max(3.5, 0.38 * max(len(g[0]) for g in grids) + 1.8)
    fig, axes = plt.subplots(1, len(methods), figsize=(w * len(methods), h), squeeze=False)
    im = None
    for ax, m, (sizes, yaws, vals, invalid) in zip(axes[0], methods, grids, strict=True):
        im = ax.imshow(vals * scale, origin="lower", aspect="auto", cmap=cmap, vmin=vmin,
                       vmax=vmax, interpolation="nearest")
        ax.set_xticks(range(len(yaws)), [f"{y:+.0f}" for y in yaws], fontsize=8)
        ax.set_yticks(range(len(sizes)), [f"{100 * s:+.0f}" for s in sizes], fontsize=8)
        ax.set_xlabel("object orientation difference (deg)")
        ax.set_ylabel("room size difference (%)")
        ax.set_title(f"{m}", fontsize=10)
        for i in range(len(sizes)):
            for j in range(len(yaws)):
                if invalid[i, j]:
                    ax.text(j, i, "x", ha="center", va="center", fontsize=9, color="0.3")
                elif np.isfinite(vals[i, j]):
                    ax.text(j, i, f"{vals[i, j] * scale:.2g}", ha="center", va="center",
                            fontsize=7, color="black")
        if metric == "score" and len(sizes) > 1 and len(yaws) > 1:
            ax.contour(np.where(np.isfinite(vals), vals, 0.0), levels=[ACCEPTABLE],
                       colors="k", linewidths=1.2)
    fig.colorbar(im, ax=axes[0].tolist(), label=label, shrink=0.9)
    fig.suptitle(f"{label} over remote-space variants (grey x = invalid variant)", fontsize=11)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def curve(rows: list[dict[str, Any]], x: str, metrics: Sequence[str], path: str | Path,
          title: str, xlabel: str, user_reference: bool = False, diagonal: bool = False) -> Path:
    """Metrics (mean over the other axes, ok cells) against column ``x``, one line per method.

    ``user_reference`` draws the user's own value of each metric (``user_<metric>``) dashed;
    ``diagonal`` the line y = x (same units); points with no value (NaN) are marked on the axis.
    """
    plt = _plt()
    rows = [r for r in add_scores(rows) if r.get("status", "ok") == "ok"]
    methods = sorted({r["method"] for r in rows})
    fig, axes = plt.subplots(1, len(metrics), figsize=(max(6.4, 4.6 * len(metrics)), 3.8),
                             squeeze=False)
    xscale = 100.0 if x == "size" else 1.0
    for ax, metric in zip(axes[0], metrics, strict=True):
        label, scale, _ = _label(metric)
        for m in methods:
            xs = sorted({_num(r.get(x)) for r in rows if r["method"] == m} - {float("nan")})
            ys = []
            for xv in xs:
                v = [_num(r.get(metric)) for r in rows if r["method"] == m
                     and _num(r.get(x)) == xv]
                v = [t for t in v if not math.isnan(t)]
                ys.append(sum(v) / len(v) * scale if v else np.nan)
            ax.plot(np.array(xs) * xscale, ys, marker="o", label=m)
            miss = [xv * xscale for xv, yv in zip(xs, ys, strict=True) if math.isnan(yv)]
            if miss:
                ax.plot(miss, [0.0] * len(miss), ls="none", marker="x", color="0.3",
                        label="no value (NaN)")
            if user_reference:
                u = [_num(r.get(f"user_{metric}")) for r in rows if r["method"] == m]
                u = [t for t in u if not math.isnan(t)]
                if u:
                    ax.axhline(sum(u) / len(u) * scale, ls="--", color="0.4", lw=1,
                               label=f"user ({m})" if len(methods) > 1 else "user")
        if diagonal:
            allx = sorted({_num(r.get(x)) for r in rows} - {float("nan")})
            lim = [allx[0] * xscale, allx[-1] * xscale] if allx else [0.0, 1.0]
            ax.plot(lim, lim, ls=":", color="0.5", lw=1, label="y = x")
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


# Parameter studies of the paper: (swept column, metrics, title, x label); a study is drawn when
# the results have the column varying and at least one of the metrics.
STUDIES = (
    ("param_beta", ("heading_error_mean_deg", "heading_error_max_deg"),
     "Heading error vs beta (paper Fig. 15)", "beta (m)"),
    ("param_delta_root", ("root_onset_distance_m",),
     "Onset distance of the root reaction vs delta_root (paper Fig. 11)", "delta_root (m)"),
    ("param_delta_end_effector", ("contact_recall", "contact_error_mean_m"),
     "End-effector contacts vs delta_end_effector (Sec. 9.1)", "delta_end_effector (m)"),
    ("cp_count", ("contact_recall", "contact_error_mean_m"),
     "Chair contacts vs number of chair control points (paper Fig. 14)",
     "control points kept on the chair"),
    ("size", ("step_length_mean_m", "foot_overlap_frac"),
     "Step length and foot overlap vs room size (paper Figs. 6, 16)",
     "room size difference (%)"),
)
# studies with a reference line y = x (the root importance starts exactly at delta_root)
DIAGONAL = {"param_delta_root"}
# studies drawn with the user's own value (dashed)
USER_REFERENCE = {"size", "cp_count"}


def plot_all(rows: list[dict[str, Any]], out_dir: str | Path) -> list[Path]:
    """Every heatmap and every parameter study the results support; returns the PNG paths."""
    out = Path(out_dir)
    paths: list[Path] = []
    cols = set().union(*(r.keys() for r in rows)) if rows else set()
    gridded = all("size" in r and "yaw_deg" in r for r in rows)  # a metrics.json has no grid
    multi = gridded and len({(float(r["size"]), float(r["yaw_deg"])) for r in rows}) > 1
    if multi:
        for m in HEATMAP_METRICS:
            if m in cols or m == "score":
                paths.append(heatmap(rows, m, out / f"heatmap_{m}.png"))
    for x, metrics, title, xlabel in STUDIES:
        if x not in cols or len({_num(r.get(x)) for r in rows}) < 2:
            continue
        have = [m for m in metrics if m in cols]
        if have:
            paths.append(curve(rows, x, have, out / f"curve_{x}.png", title, xlabel,
                               user_reference=x in USER_REFERENCE, diagonal=x in DIAGONAL))
    return paths
