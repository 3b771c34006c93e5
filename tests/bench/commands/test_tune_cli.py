"""``avatar-bench tune --search``: a small real study (a CMU clip, 2 cells, 3 trials) whose files
agree with each other, with the stored cells and with ``sweep --config best.toml``; bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from adapter.config import AdapterConfig
from bench.cli import main
from bench.studies.gate import check, load_rules
from bench.studies.score import add_scores
from bench.studies.sweep import read_cell, read_results

OBJECTIVE = """
[objective]
penetration_furniture_max_m = 10.0
heading_error_mean_deg = 0.01
jerk_mean = 0.001
[constraints]
rules = "bench/gates.toml"
"""
# (not contact_recall: 75_18 touches no furniture, its recall is undefined, n/a, in every cell)
WEIGHTS = {"penetration_furniture_max_m": 10.0, "heading_error_mean_deg": 0.01,
           "jerk_mean": 0.001}


def _j(rows: list[dict]) -> float:
    """The objective recomputed from cell rows (mean over ok cells, weighted sum)."""
    ok = [r for r in rows if r["status"] == "ok"]
    total = 0.0
    for m, w in WEIGHTS.items():
        vals = [r[m] for r in ok if r.get(m) is not None and not math.isnan(r[m])]
        total += w * sum(vals) / len(vals)
    return total


def _args(clip: Path, out: Path, obj: Path, *extra: str) -> list[str]:
    return ["tune", "--pair", "office", "--motion", str(clip), "--size=0,-0.2",
            "--search", "beta=0.05:0.6", "--search", "delta_root=0.2:1.2",
            "--objective", str(obj), "--trials", "3", "--workers", "1", "--seed", "4",
            "--no-progress", "--out", str(out), *extra]


def test_small_real_study_outputs_agree(cmu_dir: Path, tmp_path: Path, capsys) -> None:
    clip = cmu_dir / "75_18.bvh"  # 75 frames at 30 fps: about a second per cell
    obj = tmp_path / "obj.toml"
    obj.write_text(OBJECTIVE)
    out = tmp_path / "out"
    rc = main(_args(clip, out, obj, "--validate-size", "0.1"))
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert rc == (0 if summary["best_feasible"] else 1)
    for f in ("best.toml", "trials.csv", "summary.json", "history.png", "study.db"):
        assert (out / f).stat().st_size > 100, f
    assert summary["storage"] == f"sqlite:///{out.resolve() / 'study.db'}"
    assert summary["trials"] == 3 and summary["train_cells"] == 2
    with open(out / "trials.csv") as f:
        trials = list(csv.DictReader(f))
    assert [int(t["number"]) for t in trials] == [0, 1, 2]
    rules = load_rules(Path(summary["rules"]))
    for t in trials:  # each trial's value and feasibility are those of its stored cells
        rows = [read_cell(out, cid) for cid in t["cell_ids"].split()]
        assert len(rows) == 2 and all(r["param_beta"] == float(t["param_beta"]) for r in rows)
        assert float(t["value"]) == pytest.approx(_j(rows), rel=1e-12)
        broken = check(add_scores(rows), rules)
        assert (t["feasible"] == "True") == (not broken)
    assert summary["feasible_trials"] == sum(t["feasible"] == "True" for t in trials)
    best = next(t for t in trials if int(t["number"]) == summary["best_trial"])
    assert summary["train_objective"] == pytest.approx(float(best["value"]), rel=1e-12)
    # best.toml is an AdapterConfig file holding the chosen trial's values exactly
    cfg = AdapterConfig.from_toml(out / "best.toml")
    assert {"beta": cfg.beta, "delta_root": cfg.delta_root} == summary["best_params"]
    assert cfg.beta == float(best["param_beta"])
    # sweep --config best.toml reproduces the trial's cells (same ids) and the validation cell
    sw = tmp_path / "sweep"
    assert main(["sweep", "--pair", "office", "--motion", str(clip), "--size=0,-0.2,0.1",
                 "--config", str(out / "best.toml"), "--workers", "1", "--no-progress",
                 "--out", str(sw)]) in (0, 1)
    rows = read_results(sw / "results.parquet")
    train_rows = [r for r in rows if r["size"] != 0.1]
    assert sorted(r["cell_id"] for r in train_rows) == sorted(best["cell_ids"].split())
    assert _j(train_rows) == pytest.approx(summary["train_objective"], rel=1e-12)
    val_rows = [r for r in rows if r["size"] == 0.1]
    assert _j(val_rows) == pytest.approx(summary["validation_objective"], rel=1e-12)
    assert isinstance(summary["baseline_validation_objective"], float)
    assert "validation (1/1 ok cells)" in printed and "base config: beta=0.2 delta_root=0.6" in printed
    # the same command again resumes: no trial and no cell is added
    n_cells = len(list((out / "cells").glob("*.json")))
    main(_args(clip, out, obj, "--validate-size", "0.1"))
    again = json.loads((out / "summary.json").read_text())
    assert again["trials"] == 3 and again["best_params"] == summary["best_params"]
    assert len(list((out / "cells").glob("*.json"))) == n_cells


@pytest.mark.parametrize("extra, needle", [
    (["--search", "gamma=0:1"], "--search 'gamma=0:1': unknown parameter 'gamma'"),
    (["--search", "beta=0.5:0.1"], "--search 'beta=0.5:0.1': LO must be < HI"),
    (["--search", "delta_root=0:1"], "--search 'delta_root=0:1': LO = 0 is outside what the "
                                     "config accepts"),
    (["--search", "blend_prev=0.1:2"], "--search 'blend_prev=0.1:2': HI = 2 is outside"),
    (["--search", "beta=0.1:0.3", "--storage", "sqlite:////no/such/dir/s.db"],
     "--storage sqlite:////no/such/dir/s.db: cannot be opened"),
    (["--search", "beta=0.1:0.3", "--storage", "nosuchdb://host/x"],
     "--storage nosuchdb://host/x: cannot be opened"),
    (["--search", "beta=0.1:0.3", "--trials", "0"], "--trials 0: expected a whole number >= 1"),
    (["--search", "beta=0.1:0.3", "--param", "beta"], "not both"),
])
def test_bad_input_is_one_line_exit_2(tmp_path: Path, capsys, extra, needle) -> None:
    obj = tmp_path / "obj.toml"
    obj.write_text(OBJECTIVE)
    out = tmp_path / "out"
    args = ["tune", "--pair", "office", "--objective", str(obj), "--trials", "2",
            "--no-progress", "--out", str(out)]
    # later flags win in argparse for --trials; --search accumulates
    rc = main(args + extra)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and len(err.splitlines()) == 1, err
    assert not (out / "cells").exists()  # nothing ran


def test_bad_objective_file_is_one_line(tmp_path: Path, capsys) -> None:
    obj = tmp_path / "obj.toml"
    obj.write_text('[objectives]\njerk_mean = "smaller"\n')
    rc = main(["tune", "--pair", "office", "--search", "beta=0.1:0.3", "--objective", str(obj),
               "--trials", "2", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and str(obj) in err and "jerk_mean" in err and len(err.splitlines()) == 1
