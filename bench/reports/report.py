"""A static HTML report of a sweep: settings, gate verdicts, summary tables and the plots, offline.

The page is OUT/index.html with the plots in OUT/plots/ referenced by relative links, so the
folder can be copied or zipped and opened anywhere: the CSS is inline and nothing is fetched
(no scripts, fonts or external URLs). Sections (each in the index at the top, with an anchor):
the sweep's settings (from the sweep.json beside the results), the gate verdict (``rules``: a
rules file's rules on every cell, pass/fail marked per cell and summarised), the acceptable
region, the score explained in a table, per-method summaries, the plots under titles in words,
invalid variants and errors, and every cell. Numbers are formatted by magnitude in the unit the
column's heading names (bench.reports.numbers); undefined values read "n/a".
"""

from __future__ import annotations

import html
import json
import math
import os
import re
from collections import Counter
from pathlib import Path
from typing import Any

from bench.io import OutputDir
from bench.reports.numbers import fmt_number
from bench.reports.plots import METRIC_INFO, STUDIES, plot_all
from bench.reports.scales import scale_for
from bench.studies.gate import Rule, cell_label
from bench.studies.score import ACCEPTABLE, COMPONENTS, acceptable_region, add_scores, format_region
from metrics.defined import NA

SUMMARY_METRICS = ("score", "penetration_furniture_max_m", "penetration_floor_max_m",
                   "float_mean_m", "skate_mm", "skate_ratio", "contact_precision",
                   "contact_recall", "jerk_mean", "step_length_mean_m", "adapter_ms_median")
CELL_COLUMNS = ("size", "yaw_deg", "method", "clip", "status", "gate", "score",
                "penetration_furniture_max_m", "contact_recall", "skate_mm", "float_mean_m",
                "step_length_mean_m", "message")
COLUMN_NAMES = {"size": "room size (%)", "yaw_deg": "orientation (deg)", "method": "method",
                "clip": "clip", "status": "status", "gate": "gate verdict",
                "message": "message", "adapter_ms_median": "adapter time median (ms)"}
MAX_CELL_ROWS = 2000
_NUMERIC = re.compile(r"^(n/a|[-+\d.,e ]+)( / (n/a|[-+\d.,e ]+))?$")  # right-aligned text
PASS, FAIL, SKIP = "\u2713 pass", "\u2717 fail", "\u2013"

CSS = """body{font-family:sans-serif;margin:2em;max-width:1400px;color:#222}
table{border-collapse:collapse;font-size:12px;margin:1em 0}td,th{border:1px solid #ccc;
padding:2px 6px;text-align:right}th{background:#eee}td.l,th.l{text-align:left}
img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}.bad{color:#a00}
nav{background:#f6f6f6;border:1px solid #ddd;padding:0.5em 1.5em;display:inline-block}
nav li{margin:0.15em 0}.pass{color:#070;font-weight:bold}.fail{color:#b00;font-weight:bold}
.verdict{font-size:1.2em;padding:0.3em 0.6em;display:inline-block;border:2px solid}
p.note{font-size:12px;color:#555;max-width:60em}"""


def _scale(metric: str) -> tuple[str, float, float]:
    """(heading, factor from the stored unit, resolution in the shown unit) of a column."""
    if metric in COLUMN_NAMES:
        return COLUMN_NAMES[metric], 1.0, 1e-4
    label, scale = METRIC_INFO.get(metric, (metric, 1.0, False))[:2]
    return label, scale, (1e-3 if scale == 100.0 else 1e-4)


def _fmt(v: Any, scale: float = 1.0, resolution: float = 1e-4) -> str:
    """A cell: numbers by magnitude (times ``scale``, the unit of the column's heading),
    undefined (None / NaN) as "n/a", text as is."""
    if v is None:
        return NA
    if isinstance(v, float | int) and not isinstance(v, bool):
        return NA if math.isnan(float(v)) else fmt_number(float(v) * scale, resolution)
    return str(v)


def _table(header: list[str], rows: list[list[Any]], classes: list[list[str]] | None = None
           ) -> str:
    """An HTML table; str cells are text (left-aligned), numbers formatted; ``classes`` per
    cell (e.g. "pass"/"fail")."""
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = []
    for k, r in enumerate(rows):
        cells = []
        for j, v in enumerate(r):
            cls = [classes[k][j]] if classes and classes[k][j] else []
            if isinstance(v, str) and not _NUMERIC.match(v):
                cls.append("l")
            attr = f" class='{' '.join(cls)}'" if cls else ""
            cells.append(f"<td{attr}>{html.escape(v if isinstance(v, str) else _fmt(v))}</td>")
        body.append(f"<tr>{''.join(cells)}</tr>")
    return f"<table><tr>{h}</tr>{''.join(body)}</table>"


def _stat(vals: list[float], how: str) -> float:
    v = [x for x in vals if x is not None and not math.isnan(float(x))]
    if not v:
        return float("nan")
    v = sorted(float(x) for x in v)
    return v[len(v) // 2] if how == "median" else v[-1]


def read_settings(results: str | Path) -> dict[str, Any] | None:
    """The ``spec`` of the sweep.json beside a results file (None when there is none)."""
    p = Path(results).parent / "sweep.json"
    try:
        return json.loads(p.read_text(encoding="utf-8")).get("spec")
    except (OSError, ValueError, AttributeError):
        return None


def _settings_rows(spec: dict[str, Any] | None, rows: list[dict[str, Any]]) -> list[list[str]]:
    """(setting, value) lines: from sweep.json when there is one, else from the rows."""
    def vals(key: str) -> list[Any]:
        return sorted({r[key] for r in rows if r.get(key) not in (None, "")}, key=str)

    if spec is None:
        spec = {"pair": ", ".join(str(v) for v in vals("pair")),
                "clips": vals("clip"), "sizes": vals("size"), "yaws": vals("yaw_deg"),
                "object": ", ".join(str(v) for v in vals("object")) or None,
                "methods": vals("method"),
                "params": [[k[6:], vals(k)] for k in sorted({k for r in rows for k in r
                                                            if k.startswith("param_")})]}
    num = lambda xs, k=1.0: ", ".join(fmt_number(float(x) * k) for x in xs)  # noqa: E731
    out = [["scene pair", str(spec.get("pair", ""))],
           ["clips", ", ".join(Path(str(c)).name for c in spec.get("clips", []))],
           ["room size differences (%)", num(spec.get("sizes", []), 100.0)],
           ["orientation differences (deg)", num(spec.get("yaws", []))],
           ["object yawed", str(spec.get("object") or "every object")],
           ["methods", ", ".join(str(m) for m in spec.get("methods", []))]]
    for name, values in spec.get("params", []) or []:
        out.append([f"parameter {name}", ", ".join(
            fmt_number(v) if isinstance(v, int | float) else str(v) for v in values)])
    cps = [c for c in spec.get("cp_counts", []) or [] if c is not None]
    if cps:
        out.append(["control points kept on the object", ", ".join(str(c) for c in cps)])
    if spec.get("seat_raise_m"):
        out.append(["seat raised (cm)", fmt_number(100 * float(spec["seat_raise_m"]))])
    out.append(["cells", f"{len(rows)}"])
    return out


def _verdicts(rows: list[dict[str, Any]], rules: list[Rule]) -> list[tuple[str, list[str]]]:
    """Per row: (PASS / FAIL / SKIP, the rules it breaks); an error cell fails, an invalid
    variant is skipped (the gate's own convention, bench.studies.gate)."""
    out = []
    for r in rows:
        status = r.get("status", "ok")
        if status == "error":
            out.append((FAIL, ["status (error)"]))
        elif status != "ok":
            out.append((SKIP, []))
        else:
            broken = [rule.metric for rule in rules if rule.verdict(r) is False]
            out.append((FAIL if broken else PASS, broken))
    return out


def _gate_section(rows: list[dict[str, Any]], rules: list[Rule], rules_name: str,
                  verdicts: list[tuple[str, list[str]]]) -> list[str]:
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    n_fail = sum(1 for v, _ in verdicts if v == FAIL)
    n_pass = sum(1 for v, _ in verdicts if v == PASS)
    cls, word = ("fail", "FAIL") if n_fail else ("pass", "PASS")
    parts = [f"<p><span class='verdict {cls}'>{word}</span> rules of "
             f"{html.escape(rules_name)}: {n_pass} cell(s) pass, {n_fail} fail, "
             f"{len(rows) - n_pass - n_fail} not checked (invalid variants).</p>"]
    lines, classes = [], []
    for rule in rules:
        v = [rule.verdict(r) for r in ok]
        bad = sum(1 for x in v if x is False)
        lines.append([rule.text(), sum(1 for x in v if x is True), bad,
                      sum(1 for x in v if x is None)])
        classes.append(["", "", "fail" if bad else "", ""])
    parts.append(_table(["rule", "cells passing", "cells failing", "skipped (n/a)"], lines,
                        classes))
    failing = [(cell_label(r), ", ".join(b)) for r, (v, b) in zip(rows, verdicts, strict=True)
               if v == FAIL]
    if failing:
        parts.append(_table(["failing cell", "broken rules"], [list(f) for f in failing[:200]]))
    return parts


def _score_table() -> str:
    what = {"excess": "avatar - user", "deficit": "user - avatar", "ratio": "avatar / user",
            "logratio": "|ln(avatar / user)|"}
    lines = []
    for c in COMPONENTS:
        label, scale, _ = _scale(c.metric)
        unit = "" if c.kind in ("ratio", "logratio", "deficit") else label[label.rfind("("):]
        k = 1.0 if c.kind in ("ratio", "logratio", "deficit") else scale
        good, bad = c.good * k, c.bad * k
        if c.kind == "logratio":
            good, bad = math.exp(c.good), math.exp(c.bad)
            lines.append([c.name, f"{c.metric}: avatar / user", f"within x{fmt_number(good)}",
                          f"beyond x{fmt_number(bad)}"])
            continue
        lines.append([c.name, f"{c.metric}: {what[c.kind]} {unit}".strip(),
                      fmt_number(good, 1e-4), fmt_number(bad, 1e-4)])
    return (_table(["component", "defect", "score 5 (hardly visible) at", "score 1 (clearly "
                    "wrong) at"], lines)
            + f"<p class='note'>Each component is linear between its bounds and clipped; the "
              f"score is the <b>minimum</b> over the components (one clearly wrong aspect makes "
              f"a motion look wrong), components without values are left out. Score &ge; "
              f"{ACCEPTABLE:g} is acceptable ('neither natural nor unnatural' or better on the "
              f"paper's 5-point scale, Sec. 9.5). Defined in bench/studies/score.py.</p>")


def _plot_title(p: Path, rows: list[dict[str, Any]]) -> str:
    """A plot's heading in words (file names are not headings)."""
    stem = p.stem
    if stem.startswith("heatmap_"):
        metric = stem[len("heatmap_"):]
        sc = scale_for(metric, [], any(f"user_{metric}" in r for r in rows))
        label = sc.label if sc is not None else METRIC_INFO.get(metric, (metric,))[0]
        return f"{label[0].upper()}{label[1:]} over room size and orientation"
    for x, _, title, _ in STUDIES:
        if stem == f"curve_{x}":
            return title
    return stem.replace("_", " ")


def _anchor(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text.lower()).strip("-")


def write_report(rows: list[dict[str, Any]], out_dir: str | Path, source: str = "",
                 force: bool = False, rules: list[Rule] | None = None, rules_name: str = "",
                 settings: dict[str, Any] | None = None) -> Path:
    """Write OUT/index.html and OUT/plots/*.png; returns the HTML path. OUT is claimed for
    ``report`` (bench.io.OutputDir: a non-empty folder that is not an earlier report is refused
    unless ``force``); every file is written atomically, nothing else is touched. ``rules``:
    gate rules whose verdict is marked per cell (none: no verdicts); ``settings``: the sweep's
    spec (sweep.json), else the settings are read off the rows."""
    od = OutputDir.claim(out_dir, "report", force)
    out = od.root
    rows = add_scores(rows)
    pngs = plot_all(rows, od.subdir("plots"), rules)
    counts = Counter(r.get("status", "ok") for r in rows)
    verdicts = _verdicts(rows, rules) if rules else None
    sections: list[tuple[str, list[str]]] = []
    sections.append(("Sweep settings", [_table(["setting", "value"],
                                               _settings_rows(settings, rows))]))
    if rules:
        sections.append(("Gate verdict", _gate_section(rows, rules, rules_name or "the rules",
                                                       verdicts)))
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    methods = sorted({str(r.get("method", "")) for r in rows})
    gridded = all("size" in r and "yaw_deg" in r for r in rows)  # a metrics.json has no grid
    if ok and gridded:
        region = acceptable_region(rows)
        sections.append((f"Acceptable region (score \u2265 {ACCEPTABLE:g}) vs the paper",
                         ["<pre>" + html.escape(format_region(region)) + "</pre>"]))
    sections.append(("How the score is computed", [_score_table()]))
    if ok:
        have = [m for m in SUMMARY_METRICS if any(m in r for r in ok)]
        table_rows = []
        for m in methods:
            mine = [r for r in ok if str(r.get("method", "")) == m]
            line: list[Any] = [m, len(mine)]
            for metric in have:
                vals = [r.get(metric) for r in mine]
                _, scale, res = _scale(metric)
                line.append(f"{_fmt(_stat(vals, 'median'), scale, res)} / "
                            f"{_fmt(_stat(vals, 'max'), scale, res)}")
            table_rows.append(line)
        sections.append(("Per method: median / max over the ok cells",
                         [_table(["method", "cells"] + [_scale(h)[0] for h in have],
                                 table_rows)]))
    if pngs:
        figs = []
        for p in pngs:
            rel = os.path.relpath(p, out).replace(os.sep, "/")
            title = _plot_title(p, rows)
            figs.append(f"<h3 id='{_anchor(title)}'>{html.escape(title)}</h3>"
                        f"<img src='{html.escape(rel)}' alt='{html.escape(title)}'>")
        sections.append(("Plots", figs))
    bad = [r for r in rows if r.get("status") not in (None, "ok")]
    if bad:
        sections.append(("Invalid variants and errors", [_table(
            ["room size (%)", "orientation (deg)", "method", "status", "message"],
            [[_pct(r.get("size")), r.get("yaw_deg"), r.get("method"), r["status"],
              str(r.get("message", ""))] for r in bad])]))
    sections.append((f"Cells ({min(len(rows), MAX_CELL_ROWS)} of {len(rows)})",
                     [_cells_table(rows, verdicts)]))
    nav = "".join(f"<li><a href='#{_anchor(t)}'>{html.escape(t)}</a></li>" for t, _ in sections)
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>avatar-adapt sweep report"
             f"</title><style>{CSS}</style></head><body>",
             "<h1>avatar-adapt: remote-space variant sweep</h1>",
             f"<p>Results: {html.escape(source)}; {len(rows)} cells ("
             + ", ".join(f"{html.escape(k)} {v}" for k, v in sorted(counts.items())) + ").</p>",
             f"<nav id='index'><b>Contents</b><ul>{nav}</ul></nav>"]
    for title, body in sections:
        parts.append(f"<h2 id='{_anchor(title)}'>{html.escape(title)}</h2>")
        parts.extend(body)
    parts.append("</body></html>")
    return od.write_text("index.html", "\n".join(parts))


def _pct(v: Any) -> Any:
    return v if v is None or isinstance(v, str) else 100.0 * float(v)


def _cells_table(rows: list[dict[str, Any]], verdicts: list[tuple[str, list[str]]] | None
                 ) -> str:
    cols = [c for c in CELL_COLUMNS if (c == "gate" and verdicts) or any(c in r for r in rows)]
    body, classes = [], []
    for k, r in enumerate(rows[:MAX_CELL_ROWS]):
        line, cls = [], []
        for c in cols:
            if c == "gate":
                v, broken = verdicts[k]
                line.append(v + (f" ({', '.join(broken)})" if broken else ""))
                cls.append({PASS: "pass", FAIL: "fail"}.get(v, ""))
                continue
            v = r.get(c)
            if c == "clip" and v is not None:
                v = Path(str(v)).name
            elif c == "size":
                v = _pct(v)
            elif isinstance(v, float | int) and not isinstance(v, bool) and c in METRIC_INFO:
                _, scale, res = _scale(c)
                v = _fmt(v, scale, res)
            line.append(v if v is not None else NA)
            cls.append("")
        body.append(line)
        classes.append(cls)
    return _table([_scale(c)[0] for c in cols], body, classes)
