"""The report of a tuning study with two objectives: pareto.csv is the non-dominated set of the
feasible trials, the files agree with each other, the plots are drawn."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
from test_optimize import cells, fake_cell, spec  # noqa: E402

from bench.reports.tune_report import format_report, study_outcome, write_report  # noqa: E402
from bench.studies.optimize import run_study  # noqa: E402


def test_two_objective_report(tmp_path: Path) -> None:
    s = spec(tmp_path, trials=10, multi=True, seed=2)
    records = run_study(s, cell_fn=fake_cell, workers=1)
    val = list(cells(sizes=(0.2,), yaws=(0.0, 30.0)))
    outcome = study_outcome(s, records, val, cell_fn=fake_cell, workers=1)
    paths = write_report(s.cache_dir, outcome)
    out = Path(s.cache_dir)
    assert {p.name for p in paths} == {"best.toml", "trials.csv", "summary.json", "pareto.csv",
                                       "history.png", "pareto.png"}
    summ = json.loads((out / "summary.json").read_text())
    assert set(summ["train_objective"]) == {"heading_error_mean_deg",
                                            "penetration_furniture_max_m"}
    assert summ["trials"] == 10 and summ["best_trial"] == outcome.best.number
    with open(out / "pareto.csv") as f:
        front = list(csv.DictReader(f))
    with open(out / "trials.csv") as f:
        trials = list(csv.DictReader(f))
    keys = ("value_heading_error_mean_deg", "value_penetration_furniture_max_m")
    feas = [tuple(float(t[k]) for k in keys) for t in trials if t["feasible"] == "True"]
    pts = [tuple(float(t[k]) for k in keys) for t in front]
    for p in feas:  # on the front exactly when nothing dominates it
        dominated = any(q[0] <= p[0] and q[1] <= p[1] and q != p for q in feas)
        assert (p in pts) != dominated
    assert str(outcome.best.number) in {t["number"] for t in front}
    # validation: the fake heading grows with |size| by exactly (0.2 - mean train |size| 0.05)
    train_h = summ["train_objective"]["heading_error_mean_deg"]
    assert summ["validation_objective"]["heading_error_mean_deg"] == pytest.approx(
        train_h + 0.2 - 0.05, rel=1e-9)
    assert summ["metrics"]["validation"]["heading_error_mean_deg"] == pytest.approx(
        summ["validation_objective"]["heading_error_mean_deg"], rel=1e-12)
    text = format_report(outcome)
    assert "validation (2/2 ok cells)" in text and "heading_error_mean_deg" in text
    for png in ("history.png", "pareto.png"):
        assert (out / png).stat().st_size > 10_000
