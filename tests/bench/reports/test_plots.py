"""Plots that diagnose (issue 19): fixed colour scales tied to the gate and score thresholds,
numbers by magnitude, n/a cells, one user line when every method saw the same user."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from bench.reports.numbers import fmt_metric, fmt_number
from bench.reports.plots import _norm_and_cmap, _plt, _user_lines, grid, heatmap
from bench.reports.scales import default_rules, scale_for
from bench.studies.score import ACCEPTABLE


@pytest.mark.parametrize("v, res, text", [
    (1.034e-15, 1e-4, "0"), (0.0123, 1e-4, "0.0123"), (4.56789, 1e-4, "4.57"),
    (789.4, 1e-4, "789"), (12345.6, 1e-4, "12,346"), (None, 1e-4, "n/a"),
    (float("nan"), 1e-4, "n/a"), (2.5e-5, 1e-4, "0"), (0.0004, 1e-4, "0.0004"),
    (1098, 1e-4, "1,098"), (-0.5, 1e-4, "-0.5"), (2.5e7, 1e-4, "2.50e+07"),
])
def test_numbers_by_magnitude(v, res, text) -> None:
    assert fmt_number(v, res) == text


def test_metric_units() -> None:
    assert fmt_metric("penetration_furniture_max_m", 0.025) == "2.5"  # cm
    assert fmt_metric("user_penetration_floor_max_m", 7.8e-16) == "0"
    assert fmt_metric("user_penetrate_mm", 1.6e-13) == "0"
    assert fmt_metric("heading_error_max_deg", 46.297) == "46.3"


def test_scales_tied_to_gates_and_score() -> None:
    rules = default_rules()  # bench/gates.toml
    gate = {r.metric: r for r in rules}
    pen = scale_for("penetration_furniture_max_m", rules)
    assert pen.kind == "excess" and pen.unit == "cm"
    assert (pen.lo, pen.mid, pen.hi) == pytest.approx(
        (0.0, 100 * gate["penetration_furniture_max_m"].max_over_user, 10.0))
    assert dict((t, v) for v, t in pen.marks) == pytest.approx(
        {"score 5": 1.0, "gate": 100 * gate["penetration_furniture_max_m"].max_over_user,
         "score 1": 10.0})
    rec = scale_for("contact_recall", rules)
    assert rec.higher_better and (rec.lo, rec.mid, rec.hi) == pytest.approx(
        (0.5, gate["contact_recall"].min, 1.0))
    jerk = scale_for("jerk_mean", rules)
    assert jerk.kind == "ratio" and jerk.mid == pytest.approx(gate["jerk_mean"].max_ratio_to_user)
    assert scale_for("score", rules).mid == ACCEPTABLE
    # without a gate rule the yellow sits at the score's midpoint (score 3): 1 mm .. 10 mm
    assert scale_for("skate_mm", []).mid == pytest.approx(5.5)
    assert scale_for("penetration_furniture_max_m", []).mid == pytest.approx(5.5)
    assert scale_for("adapter_ms_median", rules) is None  # no physical anchors: data range


def test_colours_do_not_depend_on_the_data_range() -> None:
    """A 0.6 mm skate is green whether the sweep's worst is 0.7 mm or 9 mm (it was deep red)."""
    plt = _plt()
    sc = scale_for("skate_mm", [])
    colours = []
    for data in (np.array([0.6, 0.7]), np.array([0.6, 9.0])):
        norm, cmap, note = _norm_and_cmap(sc, data, plt)
        assert note == ""
        colours.append(cmap(norm(0.6)))
        r, g, _, _ = cmap(norm(12.0))
        assert r > 0.5 > g  # beyond the score-1 bound: red
    assert colours[0] == colours[1]
    assert colours[0][1] > colours[0][0]  # green


def _rows() -> list[dict]:
    rows = []
    for k, (s, y) in enumerate([(s, y) for s in (-0.2, 0.0) for y in (0.0, 30.0)]):
        for m in ("naive", "tps"):
            rows.append({"status": "ok", "size": s, "yaw_deg": y, "method": m, "clip": "c.bvh",
                         "pair": "/p/office", "object": "chair_1", "cell_id": f"{m}{k}",
                         "skate_mm": 0.6 + k, "user_skate_mm": 0.1,
                         "contact_recall": None if k == 1 else 0.9,
                         "user_contact_recall": 1.0,
                         "step_length_mean_m": 0.3, "user_step_length_mean_m": 0.3})
    rows[-1] = dict(rows[-1], status="invalid_variant")
    return rows


def test_grid_states_and_heatmap_png(tmp_path: Path) -> None:
    rows = _rows()
    sizes, yaws, vals, state = grid(rows, "contact_recall", "tps")
    assert sizes == [-0.2, 0.0] and yaws == [0.0, 30.0]
    assert state.tolist() == [["ok", "na"], ["ok", "invalid"]]
    assert np.isnan(vals[0, 1]) and vals[0, 0] == pytest.approx(0.9)
    sc = scale_for("skate_mm", [])
    _, _, ex, _ = grid(rows, "skate_mm", "naive", sc.value)
    assert ex[0, 0] == pytest.approx(0.5)  # avatar - user, mm
    for metric in ("score", "skate_mm", "contact_recall"):
        p = heatmap(rows, metric, tmp_path / f"{metric}.png", rules=[])
        img = imageio.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 600 and img.std() > 10


def test_one_user_line_when_the_user_is_the_same() -> None:
    plt = _plt()
    rows = _rows()
    fig, ax = plt.subplots()
    _user_lines(ax, rows, ["naive", "tps"], "step_length_mean_m", 1.0)
    assert [ln.get_label() for ln in ax.get_lines()] == ["user"]
    rows[0] = dict(rows[0], user_step_length_mean_m=0.9)  # a different user in one method
    ax.cla()
    _user_lines(ax, rows, ["naive", "tps"], "step_length_mean_m", 1.0)
    assert sorted(ln.get_label() for ln in ax.get_lines()) == ["user (naive)", "user (tps)"]
    plt.close(fig)
