"""Sweep plots: size x orientation heatmaps per metric and method, and parameter-study curves.

Heatmaps (Sec. 9.5 grid): one PNG per metric with one panel per method; rows are room size
differences (%), columns object orientation differences (deg); each cell is the mean over clips and
parameter values; invalid variants are grey with an "x". Curves: a metric against a swept
AdapterConfig parameter (paper Figs. 11, 15) or against room size (Figs. 6, 16).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bench.io import atomic_path
from bench.reports.numbers import fmt_number
from bench.reports.scales import Scale, scale_for
from bench.studies.gate import Rule
from bench.studies.score import ACCEPTABLE, COMPONENTS, add_scores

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


def grid(rows: list[dict[str, Any]], metric: str, method: str,
         value: Callable[[dict[str, Any]], float] | None = None
         ) -> tuple[list[float], list[float], np.ndarray, np.ndarray]:
    """(sizes, yaws, values (S,Y) mean over clips/params, state (S,Y)) of one method.

    ``value`` turns a row into the plotted number (default: the metric's value); ``state`` is
    "ok" (a value), "na" (every value undefined), "invalid" (the variant cannot exist) or
    "error" (every cell failed)."""
    value = value or (lambda r: _num(r.get(metric)))
    mine = [r for r in rows if r.get("method") == method]
    sizes = sorted({float(r["size"]) for r in mine})
    yaws = sorted({float(r["yaw_deg"]) for r in mine})
    vals = np.full((len(sizes), len(yaws)), np.nan)
    state = np.full(vals.shape, "na", dtype=object)
    si = {s: i for i, s in enumerate(sizes)}
    yi = {y: j for j, y in enumerate(yaws)}
    acc: dict[tuple[int, int], list[float]] = {}
    for r in mine:
        i, j = si[float(r["size"])], yi[float(r["yaw_deg"])]
        status = r.get("status", "ok")
        if status == "ok":
            acc.setdefault((i, j), []).append(value(r))
        elif (i, j) not in acc:
            state[i, j] = "invalid" if status == "invalid_variant" else "error"
    for (i, j), v in acc.items():
        finite = [x for x in v if not math.isnan(x)]
        if finite:
            vals[i, j] = sum(finite) / len(finite)
            state[i, j] = "ok"
        else:
            state[i, j] = "na"
    return sizes, yaws, vals, state


def _names(rows: list[dict[str, Any]], *keys: str) -> str:
    """The distinct values of the first key rows have (file names shortened), joined."""
    for k in keys:
        vals = sorted({Path(str(r[k])).name for r in rows if r.get(k) not in (None, "")})
        if vals:
            return ", ".join(vals) if len(vals) <= 3 else f"{', '.join(vals[:3])} (+{len(vals) - 3})"
    return ""


def _two_sided_cmap(plt):
    from matplotlib.colors import ListedColormap

    base = plt.get_cmap("RdYlGn")
    return ListedColormap([base(1.0 - abs(2 * t - 1.0)) for t in np.linspace(0, 1, 256)])


def _norm_and_cmap(sc: Scale | None, finite: np.ndarray, plt):
    """(norm, cmap, note) of a heatmap: the fixed scale, else the data range (said in note)."""
    from matplotlib.colors import Normalize, TwoSlopeNorm

    if sc is None:
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        if hi - lo < 1e-12:
            lo, hi = lo - 0.5, hi + 0.5
        return Normalize(lo, hi), plt.get_cmap("viridis").copy(), " (colour: data range)"
    if sc.two_sided:
        cmap = _two_sided_cmap(plt)
    else:
        cmap = plt.get_cmap("RdYlGn" if sc.higher_better else "RdYlGn_r").copy()
    norm = (TwoSlopeNorm(sc.mid, sc.lo, sc.hi) if sc.lo < sc.mid < sc.hi
            else Normalize(sc.lo, sc.hi, clip=True))
    return norm, cmap, ""


def _caption(sc: Scale | None, metric: str, rows: list[dict[str, Any]]) -> str:
    n_clips = len({str(r.get("clip", "")) for r in rows})
    n_par = len({tuple(sorted((k, str(v)) for k, v in r.items() if k.startswith("param_")))
                 for r in rows})
    cell = (f"Each cell: mean over {n_clips} clip(s) x {n_par} parameter setting(s) of the ok "
            "cells. Hatched n/a: undefined (nothing to measure); grey: invalid variant or error.")
    if metric == "score":
        comps = ", ".join(c.name for c in COMPONENTS)
        return (f"Score = the worst of its components ({comps}), each 5 at its 'good' and 1 at "
                "its 'bad' bound, judged against the user's own motion (bench/studies/score.py)."
                f" Black line: between cells >= {ACCEPTABLE:g} ('neither natural nor unnatural' "
                "or better: acceptable, as the paper's viewers judged in Sec. 9.5) and cells below."
                " " + cell)
    if sc is None:
        return "Colours span this sweep's range (no fixed scale for this metric). " + cell
    unit = f" {sc.unit}" if sc.unit else ""
    marks = "; ".join(f"{t} at {fmt_number(v, 1e-3)}{unit}" for v, t in sc.marks)
    if sc.two_sided:
        how = f"green at {fmt_number(sc.mid)}, red both ways"
    else:
        gate = any(t == "gate" for _, t in sc.marks)
        how = f"yellow at the {'gate' if gate else 'score-3 value'}"
    return (f"Fixed colours: {how} ({marks}; bench/gates.toml, bench/studies/score.py), "
            "clipped beyond the bar. " + cell)


def _boundary(ax, ok: np.ndarray) -> None:
    """Thick lines between neighbouring cells on different sides of the acceptable score."""
    S, Y = ok.shape
    for i in range(S):
        for j in range(Y):
            if i + 1 < S and ok[i, j] != ok[i + 1, j]:
                ax.plot([j - 0.5, j + 0.5], [i + 0.5, i + 0.5], color="k", lw=2.2,
                        solid_capstyle="butt")
            if j + 1 < Y and ok[i, j] != ok[i, j + 1]:
                ax.plot([j + 0.5, j + 0.5], [i - 0.5, i + 0.5], color="k", lw=2.2,
                        solid_capstyle="butt")


def heatmap(rows: list[dict[str, Any]], metric: str, path: str | Path,
            rules: list[Rule] | None = None) -> Path:
    """One PNG: the metric over size x yaw, one panel per method, on the metric's fixed scale
    (bench.reports.scales; ``rules``: the gate rules it is tied to, default bench/gates.toml)."""
    plt = _plt()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    rows = add_scores(rows)
    methods = sorted({r["method"] for r in rows})
    has_user = any(f"user_{metric}" in r for r in rows)
    sc = scale_for(metric, rules, has_user)
    label = sc.label if sc is not None else _label(metric)[0]
    scale = 1.0 if sc is not None else _label(metric)[1]
    value = sc.value if sc is not None else (lambda r: _num(r.get(metric)) * scale)
    grids = [grid(rows, metric, m, value) for m in methods]
    allv = np.concatenate([g[2].ravel() for g in grids])
    norm, cmap, note = _norm_and_cmap(sc, allv[np.isfinite(allv)], plt)
    res = ((sc.hi - sc.lo) if sc is not None else float(norm.vmax - norm.vmin)) / 1000
    obj = _names(rows, "object") or "every object"
    n_y = max(len(g[1]) for g in grids)
    n_s = max(len(g[0]) for g in grids)
    pw, ph = max(3.2, 0.62 * n_y + 1.2), max(2.6, 0.42 * n_s + 1.3)
    fig, axes = plt.subplots(1, len(methods), figsize=(pw * len(methods) + 1.6, ph + 1.4),
                             squeeze=False, sharey=True, layout="constrained")
    im = None
    for k, (ax, m, (sizes, yaws, vals, state)) in enumerate(zip(axes[0], methods, grids,
                                                                strict=True)):
        im = ax.imshow(np.ma.masked_invalid(vals), origin="lower", aspect="auto", cmap=cmap,
                       norm=norm, interpolation="nearest")
        ax.set_xticks(range(len(yaws)), [f"{y:+.0f}" for y in yaws], fontsize=8)
        ax.set_yticks(range(len(sizes)), [f"{100 * s:+.0f}" for s in sizes], fontsize=8)
        ax.set_xlabel(f"orientation difference of {obj} (deg)", fontsize=8)
        if k == 0:
            ax.set_ylabel("room size difference (%)", fontsize=8)
        ax.set_title(f"method: {m}", fontsize=10)
        for i in range(len(sizes)):
            for j in range(len(yaws)):
                st = state[i, j]
                if st == "ok":
                    ax.text(j, i, fmt_number(vals[i, j], res, sig=3), ha="center", va="center",
                            fontsize=7, color="black")
                    continue
                na = st == "na"
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fc="0.93" if na else "0.6",
                                       ec="0.5", hatch="///" if na else None, lw=0.5))
                ax.text(j, i, {"na": "n/a", "invalid": "invalid", "error": "error"}[st],
                        ha="center", va="center", fontsize=7, color="0.15",
                        bbox=dict(fc="white", ec="none", pad=0.5, alpha=0.8) if na else None)
        if metric == "score":
            _boundary(ax, np.isfinite(vals) & (np.nan_to_num(vals, nan=0.0) >= ACCEPTABLE))
    cb = fig.colorbar(im, ax=axes[0].tolist(), shrink=0.95, extend="both" if sc else "neither")
    cb.set_label(label + note, fontsize=8)
    if sc is not None:
        for v, _ in sc.marks:
            cb.ax.axhline(v, color="k", lw=0.8)
        ticks = sorted({sc.lo, sc.hi, *(v for v, _ in sc.marks)})
        names: dict[float, str] = {}
        for v, t in sc.marks:  # one label per value ("gate, score 5" when they coincide)
            names[v] = f"{names[v]}, {t}" if v in names else t
        cb.set_ticks(ticks, labels=[f"{fmt_number(t, 1e-3)}" + (f" {names[t]}" if t in names
                                                                  else "") for t in ticks])
        cb.ax.tick_params(labelsize=7)
    handles = [Patch(fc="0.93", ec="0.5", hatch="///", label="n/a: undefined"),
               Patch(fc="0.6", ec="0.5", label="invalid variant / error")]
    if metric == "score":
        handles.insert(0, Line2D([], [], color="k", lw=1.4,
                                 label=f"score = {ACCEPTABLE:g} boundary (acceptable side: green)"))
    width_in = fig.get_size_inches()[0]
    caption = textwrap.wrap(_caption(sc, metric, rows), int(width_in * 72 / (6.5 * 0.5)))
    band_in = 0.35 + 0.12 * len(caption)  # legend row + caption lines below the panels
    height_in = fig.get_size_inches()[1] + band_in
    fig.set_size_inches(width_in, height_in)
    fig.get_layout_engine().set(rect=(0.0, band_in / height_in, 1.0, 1.0 - band_in / height_in))
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=7,
               frameon=False, bbox_to_anchor=(0.5, band_in / height_in))
    fig.text(0.01, (band_in - 0.3) / height_in, "\n".join(caption), fontsize=6.5, va="top",
             ha="left")
    pair = _names(rows, "pair_name", "pair")
    clips = _names(rows, "clip_name", "clip")
    fig.suptitle(f"{label}\npair {pair or '?'} - clip {clips or '?'} - yawed: {obj} - "
                 f"rows: room size, columns: orientation", fontsize=9)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _user_lines(ax, rows: list[dict[str, Any]], methods: list[str], metric: str,
                scale: float) -> None:
    """The user's own value dashed: one line when every method saw the same user (the usual
    case: the user does not depend on the method), else one per method."""
    means = {}
    for m in methods:
        u = [_num(r.get(f"user_{metric}")) for r in rows if r["method"] == m]
        u = [t for t in u if not math.isnan(t)]
        if u:
            means[m] = sum(u) / len(u) * scale
    if not means:
        return
    vals = list(means.values())
    if max(vals) - min(vals) <= 1e-9 * max(1.0, abs(vals[0])):
        ax.axhline(vals[0], ls="--", color="0.3", lw=1.2, label="user")
        return
    for m, v in means.items():
        ax.axhline(v, ls="--", lw=1, color="0.4", label=f"user ({m})")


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
            _user_lines(ax, rows, methods, metric, scale)
        if diagonal:
            allx = sorted({_num(r.get(x)) for r in rows} - {float("nan")})
            lim = [allx[0] * xscale, allx[-1] * xscale] if allx else [0.0, 1.0]
            ax.plot(lim, lim, ls=":", color="0.5", lw=1, label="y = x")
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    obj = _names(rows, "object")
    fig.suptitle(f"{title}\npair {_names(rows, 'pair_name', 'pair') or '?'} - clip "
                 f"{_names(rows, 'clip_name', 'clip') or '?'}"
                 + (f" - object {obj}" if obj else "") + f" - methods: {', '.join(methods)}",
                 fontsize=10)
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


def plot_all(rows: list[dict[str, Any]], out_dir: str | Path,
             rules: list[Rule] | None = None) -> list[Path]:
    """Every heatmap and every parameter study the results support; returns the PNG paths.
    ``rules``: the gate rules the heatmaps' colours are tied to (default bench/gates.toml)."""
    out = Path(out_dir)
    paths: list[Path] = []
    cols = set().union(*(r.keys() for r in rows)) if rows else set()
    gridded = all("size" in r and "yaw_deg" in r for r in rows)  # a metrics.json has no grid
    multi = gridded and len({(float(r["size"]), float(r["yaw_deg"])) for r in rows}) > 1
    if multi:
        for m in HEATMAP_METRICS:
            if m in cols or m == "score":
                paths.append(heatmap(rows, m, out / f"heatmap_{m}.png", rules))
    for x, metrics, title, xlabel in STUDIES:
        if x not in cols or len({_num(r.get(x)) for r in rows}) < 2:
            continue
        have = [m for m in metrics if m in cols]
        if have:
            paths.append(curve(rows, x, have, out / f"curve_{x}.png", title, xlabel,
                               user_reference=x in USER_REFERENCE, diagonal=x in DIAGONAL))
    return paths
