"""Gate rules on sweep tables and metrics.json: violations name rule and cells, unknown -> error."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.cli import main
from bench.gate import GateError, check, load_rows, load_rules
from bench.sweep import Cell, run_sweep


def _cell(cell: Cell) -> dict[str, float]:
    return {"penetration_furniture_max_m": 0.01 + 0.001 * abs(cell.yaw_deg),
            "contact_recall": 0.95, "user_contact_recall": 1.0}


@pytest.fixture()
def results(tmp_path: Path) -> Path:
    cells = [Cell(pair="/p", clip="default", size=s, yaw_deg=y)
             for s in (-0.2, 0.0, 0.2) for y in (-30.0, 0.0, 30.0)]
    run_sweep(cells, tmp_path / "sweep", cell_fn=_cell, workers=1, progress=False)
    return tmp_path / "sweep" / "results.parquet"


def _rules(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "rules.toml"
    p.write_text("[rules]\n" + text)
    return p


def test_violation_exits_1_naming_rule_and_cells(results: Path, tmp_path: Path, capsys) -> None:
    rules = _rules(tmp_path, "penetration_furniture_max_m = { max = 0.02 }\n"
                             "contact_recall = { min = 0.9 }\n")
    code = main(["gate", "--results", str(results), "--rules", str(rules)])
    out = capsys.readouterr().out
    assert code == 1
    assert "penetration_furniture_max_m <= 0.02" in out and "6 cells" in out
    assert "contact_recall" not in out.split("gate:")[0]  # that rule passes
    bad = [r for r in load_rows(results) if abs(r["yaw_deg"]) == 30.0]
    for r in bad:
        assert r["cell_id"] in out
    assert "yaw=+30" in out and "0.04" in out


def test_all_pass_exits_0(results: Path, tmp_path: Path, capsys) -> None:
    rules = _rules(tmp_path, "penetration_furniture_max_m = { max = 0.05 }\n"
                             "contact_recall = { min = 0.9, max = 1.0 }\n")
    assert main(["gate", "--results", str(results), "--rules", str(rules)]) == 0
    assert "all 2 rules pass on 9 cells" in capsys.readouterr().out


def test_unknown_metric_is_an_error_not_a_pass(results: Path, tmp_path: Path, capsys) -> None:
    rules = _rules(tmp_path, "penetraton_max = { max = 0.05 }\n")
    assert main(["gate", "--results", str(results), "--rules", str(rules)]) == 2
    assert "unknown metric(s) penetraton_max" in capsys.readouterr().err
    with pytest.raises(GateError, match="unknown key"):
        load_rules(_rules(tmp_path, "contact_recall = { minimum = 0.9 }\n"))
    with pytest.raises(GateError, match="needs min and/or max"):
        load_rules(_rules(tmp_path, "contact_recall = { allow_nan = true }\n"))


def test_metrics_json_avatar_block(tmp_path: Path, capsys) -> None:
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps({"method": "tps", "frames": 10, "avatar": {
        "penetration_furniture_max_m": 0.03, "contact_recall": float("nan")},
        "user": {"contact_recall": 1.0}}))
    rules = load_rules(_rules(tmp_path, "penetration_furniture_max_m = { max = 0.02 }\n"
                                        "contact_recall = { min = 0.9 }\n"
                                        "user_contact_recall = { min = 0.9 }\n"))
    v = check(load_rows(m), rules)
    assert [x.rule.metric for x in v] == ["penetration_furniture_max_m", "contact_recall"]
    assert v[0].cells[0][1] == pytest.approx(0.03)  # NaN recall fails unless allow_nan


def test_errored_cells_fail_the_gate(tmp_path: Path) -> None:
    def boom(cell: Cell) -> dict:
        if cell.yaw_deg > 0:
            raise RuntimeError("solver diverged")
        return {"contact_recall": 1.0}

    cells = [Cell(pair="/p", clip="default", yaw_deg=y) for y in (0.0, 10.0)]
    rows = run_sweep(cells, tmp_path / "s", cell_fn=boom, workers=1, progress=False)
    v = check(rows, [load_rules(_rules(tmp_path, "contact_recall = { min = 0.9 }\n"))[0]])
    assert len(v) == 1 and v[0].rule.metric == "status"
    assert "solver diverged" in v[0].cells[0][1]
