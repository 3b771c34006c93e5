"""Gate rules on sweep tables and metrics.json: violations name rule and cells, unknown -> error."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.cli import main
from bench.studies.gate import GateError, check, load_rows, load_rules
from bench.studies.sweep import Cell, run_sweep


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
    with pytest.raises(GateError, match="needs a bound"):
        load_rules(_rules(tmp_path, "contact_recall = { require = true }\n"))


def test_metrics_json_avatar_block(tmp_path: Path, capsys) -> None:
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps({"method": "tps", "frames": 10, "avatar": {
        "penetration_furniture_max_m": 0.03, "contact_recall": float("nan")},
        "user": {"contact_recall": 1.0}}))
    rules = load_rules(_rules(tmp_path, "penetration_furniture_max_m = { max = 0.02 }\n"
                                        "contact_recall = { min = 0.9 }\n"
                                        "user_contact_recall = { min = 0.9 }\n"))
    v = check(load_rows(m), rules)
    assert [x.rule.metric for x in v] == ["penetration_furniture_max_m"]  # NaN recall: skipped
    assert v[0].cells[0][1] == pytest.approx(0.03)
    required = load_rules(_rules(tmp_path, "contact_recall = { min = 0.9, require = true }\n"))
    assert [x.rule.metric for x in check(load_rows(m), required)] == ["contact_recall"]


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


def test_null_metric_is_skipped_unless_required(tmp_path: Path, capsys) -> None:
    m = tmp_path / "metrics.json"
    m.write_text(json.dumps({"method": "tps", "avatar": {"contact_recall": None,
                                                          "jerk_mean": 40.0},
                             "user": {"contact_recall": None, "jerk_mean": 50.0}}))
    ok = _rules(tmp_path, "contact_recall = { min = 0.95 }\njerk_mean = { max_ratio_to_user = 1.3 }\n")
    assert main(["gate", "--results", str(m), "--rules", str(ok)]) == 0
    out = capsys.readouterr().out
    assert "skipped: contact_recall undefined (n/a) in 1 cell" in out
    req = _rules(tmp_path, "contact_recall = { min = 0.95, require = true }\n")
    assert main(["gate", "--results", str(m), "--rules", str(req)]) == 1


def test_relative_rules_against_the_user(tmp_path: Path, capsys) -> None:
    rows = [{"status": "ok", "cell_id": f"c{i}", "penetration_furniture_max_m": a,
             "user_penetration_furniture_max_m": u, "jerk_mean": j, "user_jerk_mean": uj}
            for i, (a, u, j, uj) in enumerate([(0.05, 0.045, 60.0, 50.0),   # user's own fault
                                               (0.025, 0.0, 70.0, 50.0),    # avatar +2.5 cm
                                               (0.0, 0.0, 40.0, 0.0)])]     # user jerk 0
    rules = [*load_rules(_rules(tmp_path, "penetration_furniture_max_m = { max_over_user = 0.01 }\n"
                                          "jerk_mean = { max_ratio_to_user = 1.3 }\n"))]
    v = {x.rule.metric: [c[0] for c in x.cells] for x in check(rows, rules)}
    assert v["penetration_furniture_max_m"] == ["c1"]
    assert v["jerk_mean"] == ["c1", "c2"]  # 70 > 1.3 x 50; 40 > 1.3 x 0
    assert "user + 0.01" in rules[0].text() and "1.3 x user" in rules[1].text()
    # absolute and relative together
    both = load_rules(_rules(tmp_path, "jerk_mean = { max = 65.0, max_ratio_to_user = 2.0 }\n"))
    assert [c[0] for c in check(rows[:2], both)[0].cells] == ["c1"]
    with pytest.raises(GateError, match="user_jerk_mean"):
        check([{"status": "ok", "jerk_mean": 1.0}], rules[1:])


@pytest.mark.parametrize("text, message", [
    ("jerk_mean = { min = 5.0, max = 1.0 }", "min 5 > max 1"),
    ("jerk_mean = { max = inf }", "must be finite"),
    ("jerk_mean = { max = nan }", "must be finite"),
    ("jerk_mean = { max = '3' }", "must be a number"),
    ("jerk_mean = { max = 1.0, require = 1 }", "true or false"),
    ("jerk_mean = { max_ratio_to_user = 0 }", "must be > 0"),
    ("user_jerk_mean = { max_over_user = 1 }", "relative to the user"),
    ("jerk_mean = 3", "inline table"),
])
def test_bad_rules_are_one_line_exit_2(results: Path, tmp_path: Path, capsys, text, message):
    rules = _rules(tmp_path, text + "\n")
    assert main(["gate", "--results", str(results), "--rules", str(rules)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_string_column_and_bad_results_files_exit_2(results: Path, tmp_path: Path, capsys):
    rules = _rules(tmp_path, "clip = { max = 1.0 }\n")
    assert main(["gate", "--results", str(results), "--rules", str(rules)]) == 2
    assert "not a numeric metric" in capsys.readouterr().err
    ok_rules = _rules(tmp_path, "contact_recall = { min = 0.5 }\n")
    lst = tmp_path / "list.json"
    lst.write_text("[1, 2, 3]")
    garbage = tmp_path / "garbage.csv"
    garbage.write_bytes(b"\x00\xff\xfe not,a\n\"csv\n1,2,3,4\n")
    text = tmp_path / "notes.csv"
    text.write_text("hello,world\n1,2\n")
    for bad in (lst, garbage, text, tmp_path / "missing.parquet"):
        assert main(["gate", "--results", str(bad), "--rules", str(ok_rules)]) == 2
        err = capsys.readouterr().err.strip()
        assert str(bad.name) in err and len(err.splitlines()) == 1, err


# ------------------------------------------------------------ plausibility score and tuning

def _row(**kw) -> dict:
    base = {"status": "ok", "method": "tps", "size": 0.0, "yaw_deg": 0.0}
    for m, a, u in (("penetration_furniture_max_m", 0.0, 0.0), ("penetration_floor_max_m", 0, 0),
                    ("float_mean_m", 0.01, 0.01), ("skate_mm", 0.5, 0.5),
                    ("contact_recall", 1.0, 1.0), ("jerk_mean", 50.0, 50.0),
                    ("step_length_mean_m", 0.6, 0.6)):
        base[m], base[f"user_{m}"] = float(a), float(u)
    base.update(kw)
    return base


def test_score_components_known_answers() -> None:
    from bench.studies.score import score_row

    s = score_row(_row())
    assert s["score"] == 5.0 and s["score_mean"] == 5.0
    # furniture: 5 at 1 cm excess, 1 at 10 cm: 5.5 cm is halfway -> 3
    assert score_row(_row(penetration_furniture_max_m=0.055))["score"] == pytest.approx(3.0)
    # relative to the user: the user's own penetration is not held against the avatar
    r = _row(penetration_furniture_max_m=0.06, user_penetration_furniture_max_m=0.05)
    assert score_row(r)["score"] == 5.0
    # stride 80 % longer than the user's -> 1; 15 % -> 5
    assert score_row(_row(step_length_mean_m=0.6 * 1.8))["score_stride"] == pytest.approx(1.0)
    assert score_row(_row(step_length_mean_m=0.6 * 1.15))["score_stride"] == pytest.approx(5.0)
    # recall lost halfway between 0.05 and 0.5 -> 3; min combination
    s = score_row(_row(contact_recall=1.0 - 0.275, skate_mm=0.5 + 5.5))
    assert s["score_recall"] == pytest.approx(3.0) and s["score_skate"] == pytest.approx(3.0)
    assert s["score"] == pytest.approx(3.0) and s["score_mean"] > 3.0


def test_acceptable_region_is_contiguous_around_zero() -> None:
    from bench.studies.score import acceptable_region

    rows = []
    for y in (-90.0, -45.0, 0.0, 45.0, 90.0):
        pen = 0.0 if -45 <= y <= 45 else 0.2
        rows.append(_row(yaw_deg=y, penetration_furniture_max_m=pen))
    for s in (-0.6, -0.3, 0.3, 0.6):
        rows.append(_row(size=s, step_length_mean_m=0.6 * (1 + s)))
    rows.append({"status": "invalid_variant", "method": "tps", "size": -0.9, "yaw_deg": 0.0})
    reg = acceptable_region(rows)["tps"]
    assert reg["yaw_range_deg"] == (-45.0, 45.0)
    # stride ratio |ln| vs bounds ln 1.15 = 0.140 .. ln 1.8 = 0.588: 0.7 -> 0.357 -> 3.06,
    # 1.3 -> 0.262 -> 3.91, 0.4 -> 0.916 -> 1, 1.6 -> 0.470 -> 2.05
    assert reg["size_range"] == (-0.3, 0.3)
    assert reg["size_scores"][-0.3] == pytest.approx(3.06, abs=0.01)
    assert reg["size_scores"][0.6] == pytest.approx(2.05, abs=0.01)
    assert reg["paper_yaw_range_deg"] == (-90.0, 60.0)


def test_tune_picks_the_minimum(tmp_path: Path) -> None:
    from bench.studies.tune import TuneError, choose, evaluate_values, load_objective

    def cell(c: Cell) -> dict:
        b = dict(c.params)["beta"]
        return {"heading_error_mean_deg": (b - 0.15) ** 2 * 100, "contact_recall": 1.0}

    cells = [Cell(pair="/p", clip="default", yaw_deg=y, params=(("beta", b),))
             for b in (0.05, 0.1, 0.2, 0.4) for y in (0.0, 30.0)]
    rows = run_sweep(cells, tmp_path / "s", cell_fn=cell, workers=1, progress=False)
    obj = tmp_path / "obj.toml"
    obj.write_text("[objective]\nheading_error_mean_deg = 1.0\ncontact_recall = -1.0\n")
    table = evaluate_values(rows, "beta", load_objective(obj))
    assert [t.value for t in table] == [0.05, 0.1, 0.2, 0.4]
    assert table[1].objective == pytest.approx(0.25 - 1.0)
    best = choose(table, "beta")  # 0.1 and 0.2 tie (0.25 each): the paper's default wins
    assert best.value == 0.2
    obj.write_text("[objective]\nnot_a_metric = 1.0\n")
    with pytest.raises(TuneError, match="not in the results"):
        evaluate_values(rows, "beta", load_objective(obj))


def test_shipped_gates_toml_parses_and_names_real_metrics() -> None:
    from bench.commands.gate import DEFAULT_RULES
    from bench.reports.plots import METRIC_INFO

    rules = load_rules(DEFAULT_RULES)
    assert len(rules) >= 6
    known = set(METRIC_INFO) | {"adapter_ms_median", "adapter_ms_p99"}
    assert {r.metric for r in rules} <= known


def test_values_exactly_on_the_bounds_pass(tmp_path: Path) -> None:
    """min and max are inclusive (as documented): a value on the bound passes, the next float
    beyond it fails, and a rules file's bounds read the same way through the CLI."""
    import math

    from bench.studies.gate import Rule

    hi, lo = Rule("m", max=0.02), Rule("m", min=0.9)
    assert hi.ok(0.02) and not hi.ok(math.nextafter(0.02, 1.0))
    assert lo.ok(0.9) and not lo.ok(math.nextafter(0.9, 0.0))
    both = Rule("m", min=0.9, max=0.9)
    # undefined (NaN / None) is skipped, so it passes, unless the rule requires a value
    assert both.ok(0.9) and both.ok(float("nan")) and not Rule("m", 0, 1, require=True).ok(None)
    rows = [{"cell_id": "a", "status": "ok", "m": 0.02, "r": 0.9},
            {"cell_id": "b", "status": "ok", "m": math.nextafter(0.02, 1.0), "r": 0.9}]
    rules = load_rules(_rules(tmp_path, "m = { max = 0.02 }\nr = { min = 0.9 }\n"))
    bad = check(rows, rules)
    assert [v.rule.metric for v in bad] == ["m"] and [c[0] for c in bad[0].cells] == ["b"]
    m = {"avatar": {"penetration_furniture_max_m": 0.02}, "method": "tps"}
    (tmp_path / "metrics.json").write_text(json.dumps(m))
    on = _rules(tmp_path, "penetration_furniture_max_m = { max = 0.02 }\n")
    assert main(["gate", "--results", str(tmp_path / "metrics.json"), "--rules", str(on)]) == 0
