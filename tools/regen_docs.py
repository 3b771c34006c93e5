"""Regenerate the measured figures of docs/STUDIES.md, docs/CORPUS.md and README's corpus blocks.

Every number in those documents comes from a command; this script runs the commands (each a
resumable ``avatar-bench`` run, so a rerun after an interruption continues) and writes what they
measured between ``<!-- NAME:start -->`` / ``<!-- NAME:end -->`` markers, so the documents cannot
silently drift from the code::

    python tools/regen_docs.py studies [--out out/docs]   # docs/STUDIES.md + figures, README's region
    python tools/regen_docs.py corpus  [--out out/docs]   # README.md + docs/CORPUS.md corpus blocks
    python tools/regen_docs.py perf    [--out out/docs]   # README.md's performance table

``--check`` prints what would change and exits 1 if anything differs, writing nothing. The prose
around the blocks interprets the numbers: reread it after a regeneration.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.studies.score import acceptable_region, add_scores  # noqa: E402
from bench.studies.sweep_folder import read_results  # noqa: E402
from tools.long_clip import long_clip  # noqa: E402

BENCH = [sys.executable, "-m", "bench"]
PAIR = ["--pair", "office", "--motion", "default"]

# name -> (sweep arguments, figure copied from the report's plots/ -> docs/figures/)
STUDIES: dict[str, tuple[list[str], dict[str, str]]] = {
    "beta": (["--object", "chair_1", "--yaw", "45", "--param", "beta=0.05,0.1,0.2,0.4,0.8"],
             {"curve_param_beta.png": "fig15_heading_vs_beta.png"}),
    "delta": (["--object", "chair_1", "--yaw", "45",
               "--param", "delta_root=0.2,0.4,0.6,0.8,1.0"],
              {"curve_param_delta_root.png": "fig11_onset_vs_delta_root.png"}),
    "cp": (["--object", "chair_1", "--seat-raise", "0.1", "--cp-count", "4,6,8,10,12,14"],
           {"curve_cp_count.png": "fig14_contacts_vs_cp_count.png"}),
    "size": (["--size=-0.5:0.8:0.1"], {"curve_size.png": "fig6_16_stride_overlap_vs_size.png"}),
    "grid": (["--size=-0.4:0.8:0.2", "--yaw=-90:90:30", "--object", "chair_1",
              "--method", "tps,affine,naive"], {"heatmap_score.png": "grid_score.png"}),
}
CORPUS_PAIRS = ("corridor", "office")


def run(cmd: list[str]) -> None:
    """Run one avatar-bench command, echoing it; stop on failure."""
    print("$ " + " ".join(cmd[2:] if cmd[:2] == BENCH[:2] else cmd), flush=True)
    subprocess.run(cmd, check=True, cwd=REPO)


def fmt(v: Any, nd: int = 2) -> str:
    """A number as the docs print it; n/a for an undefined value."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{float(v):.{nd}f}"


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the block between NAME's markers replaced by ``body``."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    pat = re.compile(re.escape(start) + r".*?" + re.escape(end), re.S)
    if not pat.search(text):
        raise SystemExit(f"marker {start} not found")
    return pat.sub(lambda _: f"{start}\n{body.rstrip()}\n{end}", text)


def by(rows: list[dict[str, Any]], key: str) -> dict[float, dict[str, Any]]:
    """One row per value of ``key`` (a one-method, one-clip sweep)."""
    return {float(r[key]): r for r in rows if r.get("status") == "ok"}


def study_blocks(out: Path, workers: str) -> dict[str, str]:
    """Run every study sweep and its report; return the markdown blocks and copy the figures."""
    blocks: dict[str, str] = {}
    figures = REPO / "docs" / "figures"
    for name, (extra, figs) in STUDIES.items():
        sweep_out = out / f"s_{name}"
        run([*BENCH, "sweep", *PAIR, *extra, "--workers", workers, "-q", "--out", str(sweep_out)])
        rows = read_results(sweep_out / "results.parquet")
        rep = out / f"rep_{name}"
        run([*BENCH, "report", "--results", str(sweep_out / "results.parquet"), "--out", str(rep),
             "--force"])
        for src, dst in figs.items():
            shutil.copyfile(rep / "plots" / src, figures / dst)
        blocks[f"study-{name}"] = globals()[f"_block_{name}"](rows)
        if name == "grid":
            blocks["study-region"] = _block_region(rows)
    return blocks


def _table(header: list[str], body: list[list[str]]) -> str:
    """A markdown table: one header row, then ``body``'s rows."""
    lines = [f"| {' | '.join(header)} |", f"|{' --- |' * len(header)}"]
    return "\n".join(lines + [f"| {' | '.join(cells)} |" for cells in body])


def _block_beta(rows: list[dict[str, Any]], *_: Any) -> str:
    return _table(["beta", "heading error mean (deg)", "heading error max (deg)"],
                  [[f"{b:g}", fmt(r.get("heading_error_mean_deg"), 1),
                    fmt(r.get("heading_error_max_deg"), 1)]
                   for b, r in sorted(by(rows, "param_beta").items())])


def _block_delta(rows: list[dict[str, Any]], *_: Any) -> str:
    return _table(["delta_root (m)", "onset distance mean (m)", "approaches"],
                  [[f"{d:g}", fmt(r.get("root_onset_distance_m")), fmt(r.get("root_onset_count"), 0)]
                   for d, r in sorted(by(rows, "param_delta_root").items())])


def _block_cp(rows: list[dict[str, Any]], *_: Any) -> str:
    lines = ["| chair control points | contact recall | contact error (cm) | furniture pen. max (cm) |",
             "| --- | --- | --- | --- |"]
    for n, r in sorted(by(rows, "cp_count").items()):
        err = r.get("contact_error_mean_m")
        pen = r.get("penetration_furniture_max_m")
        lines.append(f"| {n:g} | {fmt(r.get('contact_recall'))} | "
                     f"{fmt(None if err is None else 100 * err)} | "
                     f"{fmt(None if pen is None else 100 * pen, 1)} |")
    user = next(iter(by(rows, "cp_count").values()), {})
    err = user.get("user_contact_error_mean_m")
    lines.append(f"| user (local chair) | {fmt(user.get('user_contact_recall'))} | "
                 f"{fmt(None if err is None else 100 * err)} | "
                 f"{fmt(100 * (user.get('user_penetration_furniture_max_m') or 0), 1)} |")
    return "\n".join(lines)


def _block_size(rows: list[dict[str, Any]], *_: Any) -> str:
    return _table(["size", "step length (m)", "ratio to user", "steps (user)", "foot overlap (user)"],
                  [[f"{100 * s:+.0f} %", fmt(r.get("step_length_mean_m"), 3),
                    fmt(r.get("step_length_ratio")),
                    f"{fmt(r.get('steps'), 0)} ({fmt(r.get('user_steps'), 0)})",
                    f"{fmt(r.get('foot_overlap_frac'), 3)} ({fmt(r.get('user_foot_overlap_frac'), 3)})"]
                   for s, r in sorted(by(rows, "size").items())])


def _block_grid(rows: list[dict[str, Any]], *_: Any) -> str:
    region = acceptable_region(rows)
    scored = add_scores(rows)
    lines = ["| method | yaw range at size 0 (score >= 3) | size range at yaw 0 (score >= 3) | "
             "cells >= 3 | scores at size 0, yaw -90..+90 | scores at yaw 0, size -40..+80 % |",
             "| --- | --- | --- | --- | --- | --- |",
             "| paper (its method, viewers' ratings) | -90..+60 deg | -40..+70 % | - | - | - |"]
    for m, reg in region.items():
        yr, sr = reg["yaw_range_deg"], reg["size_range"]
        n_ok = sum(1 for r in scored if r["method"] == m and (r.get("score") or 0) >= 3)
        n = sum(1 for r in scored if r["method"] == m)
        ys = ", ".join(fmt(v) for _, v in sorted(reg["yaw_scores"].items()))
        ss = ", ".join(fmt(v) for _, v in sorted(reg["size_scores"].items()))
        lines.append(f"| {m} | {f'{yr[0]:+.0f}..{yr[1]:+.0f} deg' if yr else 'none'} | "
                     f"{f'{100 * sr[0]:+.0f}..{100 * sr[1]:+.0f} %' if sr else 'none'} | "
                     f"{n_ok} of {n} | {ys} | {ss} |")
    return "\n".join(lines)


def _range(r: tuple[float, float] | None, scale: float, unit: str) -> str:
    return f"{scale * r[0]:+.0f}..{scale * r[1]:+.0f} {unit}" if r else "none"


def _block_region(rows: list[dict[str, Any]]) -> str:
    """README's short form of the grid: each method's acceptable ranges next to the paper's."""
    body = [["paper (Sec. 9.5)", "-90..+60 deg", "-40..+70 %"]]
    for m, reg in sorted(acceptable_region(rows).items()):
        body.append([m, _range(reg["yaw_range_deg"], 1, "deg"), _range(reg["size_range"], 100, "%")])
    return _table(["", "orientation (size 0)", "room size (yaw 0)"], body)


def corpus_blocks(out: Path, workers: str) -> dict[str, str]:
    """Run the corpus through each pair; return README's summary blocks and CORPUS.md's tables."""
    data = os.environ.get("AVATAR_ADAPT_DATA") or str(REPO.parent / "shared" / "mocap" / "cmu")
    blocks: dict[str, str] = {}
    for pair in CORPUS_PAIRS:
        dst = out / f"corpus_{pair}"
        run([*BENCH, "corpus", "--data", data, "--pair", pair, "--workers", workers, "-q",
             "--out", str(dst)])
        md = (dst / "corpus.md").read_text()
        per_clip, _, summary = md.partition("Per method over the clips")
        blocks[f"corpus-{pair}-summary"] = summary.split("\n", 1)[1].strip()
        blocks[f"corpus-{pair}-clips"] = per_clip.strip()
    return blocks


LONG_PASSES = 17  # issue 17's long clip: CMU 13_10 forward, backward, ... 17 passes (40,749 frames)


def peak_rss_mb(cmd: list[str]) -> float:
    """Peak resident memory (MB) of one avatar-bench command run as the only child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    run(cmd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    if after <= before:
        raise SystemExit("peak RSS not measurable: an earlier child used more memory")
    return after / 1024.0  # Linux reports KiB


def perf_blocks(out: Path, _workers: str) -> dict[str, str]:
    """Run ``avatar-bench perf`` and ``adapt`` on the long clip; return README's performance table."""
    data = Path(os.environ.get("AVATAR_ADAPT_DATA") or REPO.parent / "shared" / "mocap" / "cmu")
    clip = out / "long_13_10x17.bvh"
    long_clip(data / "13_10.bvh", clip, LONG_PASSES)
    rss = peak_rss_mb([*BENCH, "adapt", "--motion", str(clip), "--pair", "office", "-q", "--force",
                       "--out", str(out / "adapt_long")])
    js = out / "perf.json"
    run([*BENCH, "perf", "-q", "--force", "--json", str(js)])
    d = json.loads(js.read_text())
    it, st = d["interaction"], d["interaction"]["stage_ms_median"]
    sw = d.get("sweep", {})
    stages = ", ".join(f"{k} {v:.2f}" for k, v in st.items())
    rows = [
        ("machine", d["machine"]),
        (f"adapter per frame, generated office interaction clip ({it['frames']} frames, "
         f"{it['joints']} joints, {it['objects']} objects)",
         f"wall median {fmt(it['adapter_ms_median'])} ms, p99 {fmt(it['adapter_ms_p99'])} ms; CPU "
         f"median {fmt(it['adapter_cpu_ms_median'])} ms, p99 {fmt(it['adapter_cpu_ms_p99'])} ms"),
        ("stages, median ms", stages),
        ("lower bound (FK + compiled mappings + compiled signed distances, no optimisation)",
         f"{fmt(it['lower_bound_ms_median'], 3)} ms (`adapter_over_lower_bound` "
         f"{fmt(d['adapter_over_lower_bound'], 1)})"),
        ("first step of a new Adapter (`first_step_ms`)", f"{fmt(d['first_step_ms'], 1)} ms"),
        ("500 objects (2 + far clutter) vs 2 (`objects_500_ratio`)", fmt(d.get("objects_500_ratio"))),
        ("200,000 streamed frames: RSS growth (`stream_rss_growth_mb`) / p99 over median",
         f"{fmt(d.get('stream_rss_growth_mb'), 1)} MB / {fmt(d.get('stream_ms_p99_over_median'))} "
         f"wall, {fmt(d.get('stream_cpu_ms_p99_over_median'))} CPU"),
        ("16-cell sweep, 2 workers (`sweep_cells_per_min`)",
         f"{fmt(d.get('sweep_cells_per_min'), 1)} cells/min ({fmt(sw.get('sweep_wall_s'), 1)} s; "
         f"the 676-cell paper grid {fmt(sw.get('paper_grid_minutes'), 1)} min)"),
        ("probe / evaluate (both probes + metrics)",
         f"{fmt(d['probe']['probe_frames_per_s'], 0)} frames/s / "
         f"{fmt(d['metrics']['evaluate_us_per_frame'], 0)} us per frame"),
        (f"`adapt` on the {clip.stat().st_size / 1e6:.0f} MB long clip (CMU 13_10 x {LONG_PASSES}), "
         "peak RSS", f"{rss:.0f} MB"),
    ]
    return {"perf-table": _table(["what", "figure"], [list(r) for r in rows])}


def write(blocks: dict[str, str], files: list[Path], check: bool) -> int:
    """Put each block into every file that has its markers; with ``check`` only compare."""
    changed = 0
    for name, body in blocks.items():
        print(f"\n<!-- {name} -->\n{body}")
    for f in files:
        text = f.read_text()
        new = text
        for name, body in blocks.items():
            if f"<!-- {name}:start -->" in new:
                new = replace_block(new, name, body)
        if new != text:
            changed += 1
            print(f"{'differs' if check else 'updated'}: {f.relative_to(REPO)}")
            if not check:
                f.write_text(new)
    return 1 if check and changed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("studies", "corpus", "perf"))
    ap.add_argument("--out", default=str(REPO / "out" / "docs"), help="run folders (resumable)")
    ap.add_argument("--workers", default="2")
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 if a block differs")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.what == "studies":
        return write(study_blocks(out, a.workers), [REPO / "docs" / "STUDIES.md", REPO / "README.md"],
                     a.check)
    if a.what == "perf":
        return write(perf_blocks(out, a.workers), [REPO / "README.md"], a.check)
    return write(corpus_blocks(out, a.workers), [REPO / "README.md", REPO / "docs" / "CORPUS.md"],
                 a.check)


if __name__ == "__main__":
    raise SystemExit(main())
