"""The HTML report in a real headless browser (Debian's chromium): it renders offline, its index
anchors resolve and the gate verdict is marked per cell (issue 19).

Skips with a reason when chromium is absent, fails instead when AVATAR_ADAPT_REQUIRE_BROWSER=1
(as .ci/run sets, having installed it). The screenshot stays in the test's tmp dir."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bench.cli import main

WINDOW = (1280, 2000)  # px, width x height of the screenshot


def _browser(exe: str, tmp: Path, url: str, *args: str) -> subprocess.CompletedProcess:
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={tmp / 'profile'}", *args, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=240)


def _rows() -> list[dict]:
    rows = []
    k = 0
    for m in ("naive", "tps"):
        for s in (-0.2, 0.2):
            for y in (0.0, 30.0):
                k += 1
                rows.append({"cell_id": f"c{k:02d}", "status": "ok", "message": "", "method": m,
                             "size": s, "yaw_deg": y, "clip": "/data/07_01.bvh",
                             "pair": "/p/office", "object": "chair_1",
                             "penetration_furniture_max_m": 0.004 * k, "skate_mm": 0.3 * k,
                             "contact_recall": None if k == 3 else 1.0 - 0.01 * k,
                             "user_penetration_furniture_max_m": 0.0, "user_skate_mm": 0.1,
                             "user_contact_recall": 1.0, "float_mean_m": 1.034e-15})
    rows[-1].update(status="invalid_variant", message="object outside the room",
                    penetration_furniture_max_m=None, skate_mm=None, contact_recall=None,
                    float_mean_m=None)
    return rows


def test_report_in_headless_chromium(tmp_path: Path, chromium: str) -> None:
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    pq.write_table(pa.Table.from_pylist(_rows()), sweep / "results.parquet")
    (sweep / "sweep.json").write_text(json.dumps({"spec": {
        "pair": "/p/office", "clips": ["/data/07_01.bvh"], "sizes": [-0.2, 0.2],
        "yaws": [0.0, 30.0], "object": "chair_1", "methods": ["naive", "tps"],
        "params": [["beta", [0.1, 0.2]]], "cp_counts": [None], "seat_raise_m": 0.0}}))
    rules = tmp_path / "rules.toml"
    rules.write_text("[rules]\npenetration_furniture_max_m = { max_over_user = 0.02 }\n"
                     "contact_recall = { min = 0.9 }\n")
    out = tmp_path / "report"
    assert main(["report", "--results", str(sweep / "results.parquet"), "--out", str(out),
                 "--rules", str(rules)]) == 0
    page = (out / "index.html").read_text()
    # offline: no network reference, no script; every image a relative file that exists
    assert not re.search(r"(https?:)?//[a-z]", page, re.I) and "<script" not in page
    srcs = re.findall(r"<img src='([^']+)'", page)
    assert srcs and all((out / s).is_file() for s in srcs)
    assert "e-1" not in page and ">nan<" not in page  # 1.034e-15 m prints 0
    assert "parameter beta" in page and "0.1, 0.2" in page  # the settings from sweep.json

    exe = chromium
    url = (out / "index.html").resolve().as_uri()
    dom = _browser(exe, tmp_path, url, "--dump-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    html = dom.stdout
    targets = re.findall(r'<a href="#([^"]+)"', html)
    ids = set(re.findall(r' id="([^"]+)"', html))
    assert {"sweep-settings", "gate-verdict", "how-the-score-is-computed"} <= set(targets)
    assert targets and set(targets) <= ids  # every index entry has its anchor
    marks = re.findall(r'<td class="(pass|fail)[^"]*">([^<]*)</td>', html)
    verdicts = [t for c, t in marks if t.startswith(("\u2713", "\u2717"))]
    # 7 ok cells: penetration 4 mm x k exceeds user + 2 cm for k = 6, 7 (k = 5 is exactly
    # 2 cm: passes); recall 1 - 0.01 k >= 0.9 everywhere (k = 3: n/a, skipped); c08 invalid
    assert sum(v.startswith("\u2713") for v in verdicts) == 5
    assert sum(v.startswith("\u2717") for v in verdicts) == 2
    assert 'class="verdict fail"' in html

    shot = tmp_path / "report.png"
    r = _browser(exe, tmp_path, url, f"--screenshot={shot}",
                 f"--window-size={WINDOW[0]},{WINDOW[1]}")
    assert r.returncode == 0 and shot.is_file(), r.stderr[-2000:]
    img = imageio.imread(shot)
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    grey = np.asarray(img[..., :3], float).mean(axis=-1)
    assert grey.std() > 20  # text, tables and plots, not a blank page
    assert (grey < 128).mean() > 0.01
