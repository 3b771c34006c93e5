"""``avatar-suite-1``: a fixed, versioned benchmark of methods, and its leaderboard.

What it runs (change nothing here without bumping ``SUITE_ID``):

- clips: the embedded generated default clip (in the ``office`` pair it was made for) and every
  CMU clip (``*.bvh``, ``*.amc``) of the shared data folder (``AVATAR_ADAPT_DATA``), each in the
  ``office`` pair, moved rigidly into its local room when it does not fit as captured, or in its
  fitted pair (furniture under its own seat / raised-foot contacts, as ``corpus --fit auto``);
- grid: remote room size x object yaw, :data:`FULL` (5 x 5) or, with ``--quick``, :data:`QUICK`
  (3 x 2) on the default clip and the :data:`QUICK_CLIPS` (a walk, a fitted clip);
- per cell the method runs through :func:`bench.pipeline.adapt_clip` like every other command,
  on the sweep engine (:func:`bench.studies.sweep.run_sweep`: resumable cell files, local pool or
  Ray), with :func:`run_suite_cell` as the cell function.

Outputs in ``DIR``: ``results.parquet`` (the sweep table, a ``suite`` column on every row),
``leaderboard.md`` and ``leaderboard.html``: per method, the median and worst cell of every
gated metric (the rules of bench/gates.toml; worst = the cell farthest on the failing side),
the acceptable region (bench.studies.score: yaw range at size 0, size range at yaw 0, score >=
3 of 5, and the share of acceptable cells), latency (median over cells of the per-cell median
and p99), held frames, and a rank: most cells passing every gate first, then most acceptable
cells, then lower median latency.
"""

from __future__ import annotations

import functools
import html
import json
import math
import os
import statistics
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from bench.errors import BenchError
from bench.methods import parse_method_list
from bench.pipeline import adapt_clip, load_clip, place_clip
from bench.studies.corpus import find_clips, fitted_pair
from bench.studies.gate import Rule, load_rules
from bench.studies.score import ACCEPTABLE, acceptable_region, add_scores
from bench.studies.sweep import (
    STATUS_OK,
    Cell,
    build_pair,
    flatten_metrics,
    resolve_pair,
    run_sweep,
)
from bench.studies.sweep import load_clip as cached_clip
from mjcf_scenes.loader import load_pair

SUITE_ID = "avatar-suite-1"
BASE_PAIR = "office"
GATES = Path(__file__).resolve().parents[1] / "gates.toml"
QUICK_CLIPS = ("09_05", "75_17")  # CMU clip names in the --quick subset


@dataclass(frozen=True)
class SuiteGrid:
    """Remote-room variants of every clip: size differences (fractions) x object yaws (deg)."""

    sizes: tuple[float, ...]
    yaws: tuple[float, ...]


FULL = SuiteGrid(sizes=(-0.3, -0.15, 0.0, 0.15, 0.3), yaws=(-60.0, -30.0, 0.0, 30.0, 60.0))
QUICK = SuiteGrid(sizes=(-0.2, 0.0, 0.2), yaws=(0.0, 45.0))


class SuiteError(BenchError):
    """The suite cannot run (no data folder, unknown method) or its results are unusable."""


@dataclass(frozen=True)
class SuiteClip:
    """One clip of the suite: its name, the motion file (or "default") and its pair folder."""

    name: str
    clip: str
    pair: str
    fitted: bool = False


def data_folder(data: str | os.PathLike | None) -> Path:
    """The CMU clips: ``data`` or ``$AVATAR_ADAPT_DATA``; SuiteError if neither is a folder."""
    d = data or os.environ.get("AVATAR_ADAPT_DATA")
    if not d or not Path(d).is_dir():
        raise SuiteError(f"{SUITE_ID} needs the CMU clips: give --data DIR or set "
                         f"AVATAR_ADAPT_DATA (got {d or 'neither'})")
    return Path(d)


def suite_clips(data: str | os.PathLike | None, out: str | os.PathLike, quick: bool = False
                ) -> list[SuiteClip]:
    """The suite's clips with their pairs: the default clip, then the CMU clips by name.

    Fitted pairs are written to ``OUT/pairs/<clip>/`` (the same files on every run)."""
    base = resolve_pair(BASE_PAIR)
    clips = [SuiteClip("default", "default", base)]
    paths = find_clips(data_folder(data))
    if quick:
        paths = [p for p in paths if p.stem in QUICK_CLIPS]
        missing = sorted(set(QUICK_CLIPS) - {p.stem for p in paths})
        if missing:
            raise SuiteError(f"{SUITE_ID} --quick: clip(s) {', '.join(missing)} not in the data "
                             "folder")
    office = load_pair(base)
    for p in paths:
        clip = load_clip(p)
        fit = fitted_pair(clip, Path(out) / "pairs" / p.stem, "auto")
        if fit is None:
            try:
                place_clip(clip, office, "auto")
            except BenchError:  # no place for it in the office: its own fitted room
                fit = fitted_pair(clip, Path(out) / "pairs" / p.stem, "always")
        if fit is None:
            clips.append(SuiteClip(p.stem, str(p.resolve()), base))
        else:
            d = (Path(out) / "pairs" / p.stem).resolve()
            clips.append(SuiteClip(p.stem, str(d / "user.bvh"), str(d), fitted=True))
    return clips


def suite_cells(clips: Sequence[SuiteClip], methods: Sequence[str], grid: SuiteGrid
                ) -> list[Cell]:
    """Every clip x method x size x yaw, as sweep cells (object None: every object turned)."""
    return [Cell(c.pair, c.clip, float(s), float(y), None, m)
            for c in clips for m in methods for s in grid.sizes for y in grid.yaws]


@functools.lru_cache(maxsize=32)
def _placed_clip(clip: str, pair: str):
    """The clip as the suite runs it: a real clip without labels moved into the local room."""
    loaded = cached_clip(clip)
    if loaded.labels is not None:
        return loaded
    return place_clip(loaded, load_pair(pair), "auto")


def run_suite_cell(cell: Cell) -> dict[str, Any]:
    """The suite's cell function: placed clip -> variant pair -> adapt_clip -> flat row."""
    clip = _placed_clip(cell.clip, cell.pair)
    pair = build_pair(cell)
    result = adapt_clip(pair, clip, method=cell.method)
    row = flatten_metrics(result.metrics)
    row["suite"] = SUITE_ID
    row["suite_clip"] = (Path(cell.clip).parent.name if Path(cell.clip).name == "user.bvh"
                         else Path(cell.clip).stem)
    return row


def run_suite(methods: Sequence[str], out: str | os.PathLike, quick: bool = False,
              data: str | os.PathLike | None = None, grid: SuiteGrid | None = None,
              clips: Sequence[SuiteClip] | None = None, workers: int | None = None,
              backend: str = "local", ray_address: str | None = None, progress: bool = True
              ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run (or resume) the suite into ``out``; write the leaderboards. Returns (rows, board).

    ``grid`` / ``clips`` replace the fixed ones (tests): the outputs then say "custom"."""
    methods = parse_method_list(methods)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    custom = grid is not None or clips is not None
    grid = grid or (QUICK if quick else FULL)
    clips = list(clips) if clips is not None else suite_clips(data, out, quick)
    variant = f"{SUITE_ID}{' --quick' if quick else ''}{' (custom grid)' if custom else ''}"
    spec = {"suite": SUITE_ID, "variant": variant, "methods": list(methods),
            "grid": asdict(grid), "clips": [asdict(c) for c in clips]}
    (out / "suite.json").write_text(json.dumps(spec, indent=2))
    cells = suite_cells(clips, methods, grid)
    rows = run_sweep(cells, out, cell_fn=run_suite_cell, workers=workers, backend=backend,
                     progress=progress, ray_address=ray_address)
    ids = {c.cell_id for c in cells}
    rows = [r for r in rows if r["cell_id"] in ids]
    for r in rows:  # error rows carry the suite id too
        r.setdefault("suite", SUITE_ID)
    board = leaderboard(rows, methods)
    (out / "leaderboard.md").write_text(format_markdown(board, variant, len(clips), grid) + "\n")
    (out / "leaderboard.html").write_text(format_html(board, variant, len(clips), grid))
    return rows, board


# ------------------------------------------------------------------------------- leaderboard

def _num(v: Any) -> float | None:
    if v is None or isinstance(v, bool | str):
        return None
    v = float(v)
    return None if math.isnan(v) else v


def _worst(rule: Rule, vals: list[float]) -> float | None:
    if not vals:
        return None
    return max(vals) if rule.max is not None else min(vals)


def leaderboard(rows: Sequence[dict[str, Any]], methods: Sequence[str],
                rules: Sequence[Rule] | None = None) -> list[dict[str, Any]]:
    """One entry per method (ranked): gated metrics' median / worst, region, latency, passes."""
    rules = list(rules) if rules is not None else load_rules(GATES)
    scored = add_scores([dict(r) for r in rows])
    region = acceptable_region([r for r in scored if r.get("status") in (STATUS_OK,
                                                                          "invalid_variant")])
    board = []
    for m in methods:
        mine = [r for r in scored if r.get("method") == m]
        ok = [r for r in mine if r.get("status") == STATUS_OK]
        entry: dict[str, Any] = {"method": m, "cells": len(mine), "ok": len(ok),
                                 "errors": sum(r.get("status") == "error" for r in mine)}
        passing = [r for r in ok if all(rule.ok(r.get(rule.metric)) for rule in rules)]
        entry["gate_pass"] = len(passing) / len(mine) if mine else math.nan
        for rule in rules:
            vals = [v for v in (_num(r.get(rule.metric)) for r in ok) if v is not None]
            entry[f"{rule.metric}_median"] = statistics.median(vals) if vals else math.nan
            w = _worst(rule, vals)
            entry[f"{rule.metric}_worst"] = math.nan if w is None else w
        scores = [r["score"] for r in ok if _num(r.get("score")) is not None]
        entry["acceptable_frac"] = (sum(s >= ACCEPTABLE for s in scores) / len(mine)
                                    if mine else math.nan)
        reg = region.get(m, {})
        entry["yaw_range_deg"] = reg.get("yaw_range_deg")
        entry["size_range"] = reg.get("size_range")
        med = [v for v in (_num(r.get("adapter_ms_median")) for r in ok) if v is not None]
        p99 = [v for v in (_num(r.get("adapter_ms_p99")) for r in ok) if v is not None]
        entry["latency_ms_median"] = statistics.median(med) if med else math.nan
        entry["latency_ms_p99"] = statistics.median(p99) if p99 else math.nan
        entry["held_frames"] = sum(_num(r.get("method_fault_frames")) or 0.0 for r in ok)
        entry["rules"] = [r.text() for r in rules]
        board.append(entry)

    def key(e: dict[str, Any]) -> tuple[float, float, float]:
        def neg(v: float) -> float:
            return -v if not math.isnan(v) else math.inf
        lat = e["latency_ms_median"]
        return (neg(e["gate_pass"]), neg(e["acceptable_frac"]),
                lat if not math.isnan(lat) else math.inf)

    board.sort(key=key)
    for i, e in enumerate(board, 1):
        e["rank"] = i
    return board


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    n = _num(v)
    return "n/a" if n is None else f"{n * scale:.{digits}f}"


def _range(r: Any, unit: str, scale: float = 1.0) -> str:
    if not r:
        return "none"
    return f"{r[0] * scale:+.0f}..{r[1] * scale:+.0f} {unit}"


def _columns(board: Sequence[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    metrics = [t.split()[0] for t in board[0]["rules"]] if board else []
    head = ["rank", "method", "cells ok / all", "pass all gates", "acceptable cells",
            "yaw range (size 0)", "size range (yaw 0)", "latency ms median", "latency ms p99",
            "held frames", *(f"{m} median / worst" for m in metrics)]
    body = []
    for e in board:
        body.append([str(e["rank"]), e["method"], f"{e['ok']} / {e['cells']}",
                     _fmt(e["gate_pass"], 100, 0) + " %", _fmt(e["acceptable_frac"], 100, 0) + " %",
                     _range(e["yaw_range_deg"], "deg"), _range(e["size_range"], "%", 100),
                     _fmt(e["latency_ms_median"], 1, 2), _fmt(e["latency_ms_p99"], 1, 2),
                     f"{e['held_frames']:.0f}",
                     *(f"{_fmt(e[f'{m}_median'])} / {_fmt(e[f'{m}_worst'])}" for m in metrics)])
    return head, body


def _caption(variant: str, n_clips: int, grid: SuiteGrid) -> str:
    return (f"{variant}: {n_clips} clips x {len(grid.sizes)} sizes "
            f"({', '.join(f'{100 * s:+.0f}%' for s in grid.sizes)}) x {len(grid.yaws)} yaws "
            f"({', '.join(f'{y:+.0f}' for y in grid.yaws)} deg); gates: bench/gates.toml; "
            f"acceptable: plausibility score >= {ACCEPTABLE:g} of 5 (bench/studies/score.py)")


def format_markdown(board: Sequence[dict[str, Any]], variant: str, n_clips: int,
                    grid: SuiteGrid) -> str:
    """leaderboard.md: a caption line naming the suite, then one table row per method."""
    head, body = _columns(board)
    lines = [f"# Leaderboard {SUITE_ID}", "", _caption(variant, n_clips, grid), "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in body]
    return "\n".join(lines)


def format_html(board: Sequence[dict[str, Any]], variant: str, n_clips: int,
                grid: SuiteGrid) -> str:
    """leaderboard.html: the same table as a standalone page."""
    head, body = _columns(board)
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "\n".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
                    for row in body)
    return (f"<!doctype html>\n<html><head><meta charset='utf-8'><title>Leaderboard {SUITE_ID}"
            "</title><style>body{font-family:sans-serif}table{border-collapse:collapse}"
            "td,th{border:1px solid #999;padding:3px 6px;text-align:right}"
            "td:nth-child(2){text-align:left}</style></head><body>\n"
            f"<h1>Leaderboard {SUITE_ID}</h1>\n<p>{html.escape(_caption(variant, n_clips, grid))}"
            f"</p>\n<table>\n<tr>{th}</tr>\n{trs}\n</table>\n</body></html>\n")
