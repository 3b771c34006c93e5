"""A static HTML report of a sweep: summary tables and the PNG plots, offline (no network).

The page is OUT/index.html with the plots in OUT/plots/ referenced by relative links, so the
folder can be copied or zipped and opened anywhere.
"""

from __future__ import annotations

import html
import math
import os
from collections import Counter
from pathlib import Path
from typing import Any

from bench.io import OutputDir
from bench.reports.plots import METRIC_INFO, plot_all
from bench.studies.score import COMPONENTS, acceptable_region, add_scores, format_region
from metrics.defined import NA

SUMMARY_METRICS = ("score", "penetration_furniture_max_m", "penetration_floor_max_m",
                   "float_mean_m", "skate_mm", "skate_ratio", "contact_precision",
                   "contact_recall", "jerk_mean", "step_length_mean_m", "adapter_ms_median")
CELL_COLUMNS = ("size", "yaw_deg", "method", "clip", "status", "score",
                "penetration_furniture_max_m", "contact_recall", "skate_mm", "float_mean_m",
                "step_length_mean_m", "message")
MAX_CELL_ROWS = 2000

CSS = """body{font-family:sans-serif;margin:2em;max-width:1400px}
table{border-collapse:collapse;font-size:12px;margin:1em 0}td,th{border:1px solid #ccc;
padding:2px 6px;text-align:right}th{background:#eee}td.l{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}.bad{color:#a00}"""


def _fmt(v: Any, scale: float = 1.0) -> str:
    """A cell: numbers to 4 significant digits (times ``scale``, the unit of the column's label),
    undefined (None / NaN) as "n/a"."""
    if v is None:
        return NA
    if isinstance(v, float | int) and not isinstance(v, bool):
        return NA if math.isnan(float(v)) else f"{float(v) * scale:.4g}"
    return str(v)


def _table(header: list[str], rows: list[list[Any]]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = []
    for r in rows:
        cells = "".join(
            f"<td{' class=l' if isinstance(v, str) else ''}>"
            f"{html.escape(v if isinstance(v, str) else _fmt(v))}</td>"
            for v in r)
        body.append(f"<tr>{cells}</tr>")
    return f"<table><tr>{h}</tr>{''.join(body)}</table>"


def _stat(vals: list[float], how: str) -> float:
    v = [x for x in vals if x is not None and not math.isnan(float(x))]
    if not v:
        return float("nan")
    v = sorted(float(x) for x in v)
    return v[len(v) // 2] if how == "median" else v[-1]


def write_report(rows: list[dict[str, Any]], out_dir: str | Path, source: str = "",
                 force: bool = False) -> Path:
    """Write OUT/index.html and OUT/plots/*.png; returns the HTML path. OUT is claimed for
    ``report`` (bench.io.OutputDir: a non-empty folder that is not an earlier report is refused
    unless ``force``); every file is written atomically, nothing else is touched."""
    od = OutputDir.claim(out_dir, "report", force)
    out = od.root
    rows = add_scores(rows)
    pngs = plot_all(rows, od.subdir("plots"))
    counts = Counter(r.get("status", "ok") for r in rows)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>avatar-adapt sweep report"
             f"</title><style>{CSS}</style></head><body>",
             "<h1>avatar-adapt: remote-space variant sweep</h1>",
             f"<p>Results: {html.escape(source)}; {len(rows)} cells ("
             + ", ".join(f"{html.escape(k)} {v}" for k, v in sorted(counts.items())) + ").</p>"]
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    methods = sorted({str(r.get("method", "")) for r in rows})
    gridded = all("size" in r and "yaw_deg" in r for r in rows)  # a metrics.json has no grid
    if ok:
        if gridded:
            parts.append("<h2>Acceptable region (score &ge; 3) vs the paper (Sec. 9.5)</h2>")
            region = acceptable_region(rows)
            parts.append("<pre>" + html.escape(format_region(region)) + "</pre>")
        parts.append("<h2>Per method (ok cells): median / max</h2>")
        have = [m for m in SUMMARY_METRICS if any(m in r for r in ok)]
        table_rows = []
        for m in methods:
            mine = [r for r in ok if str(r.get("method", "")) == m]
            line: list[Any] = [m, len(mine)]
            for metric in have:
                vals = [r.get(metric) for r in mine]
                scale = METRIC_INFO.get(metric, (metric, 1.0))[1]  # the label's unit (cm: x100)
                line.append(f"{_fmt(_stat(vals, 'median'), scale)} / "
                            f"{_fmt(_stat(vals, 'max'), scale)}")
            table_rows.append(line)
        parts.append(_table(["method", "cells"] + [METRIC_INFO.get(h, (h,))[0] if h in
                                                   METRIC_INFO else h for h in have],
                            table_rows))
        parts.append("<p>Score: minimum over components (" + ", ".join(
            f"{c.name}: {c.kind} of {c.metric}, 5 at {c.good:g}, 1 at {c.bad:g}"
            for c in COMPONENTS) + "); see bench/score.py.</p>")
    if pngs:
        parts.append("<h2>Plots</h2>")
        for p in pngs:
            rel = os.path.relpath(p, out).replace(os.sep, "/")
            parts.append(f"<h3>{html.escape(p.stem)}</h3><img src='{html.escape(rel)}' "
                         f"alt='{html.escape(p.stem)}'>")
    bad = [r for r in rows if r.get("status") not in (None, "ok")]
    if bad:
        parts.append("<h2>Invalid variants and errors</h2>")
        parts.append(_table(["size", "yaw (deg)", "method", "status", "message"],
                            [[r.get("size"), r.get("yaw_deg"), r.get("method"), r["status"],
                              r.get("message", "")] for r in bad]))
    parts.append(f"<h2>Cells ({min(len(rows), MAX_CELL_ROWS)} of {len(rows)})</h2>")
    cols = [c for c in CELL_COLUMNS if any(c in r for r in rows)]
    parts.append(_table(cols, [[(Path(str(r[c])).name if c == "clip" and c in r else r.get(c))
                                for c in cols] for r in rows[:MAX_CELL_ROWS]]))
    parts.append("</body></html>")
    return od.write_text("index.html", "\n".join(parts))
