"""Multi-parameter tuning (bench.studies.optimize, objective, search_space) on closed-form cells:
consistency of trials and cells, constraints, resume after SIGKILL, two processes on one SQLite."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.studies import search_space as ss
from bench.studies.objective import load_study_objective
from bench.studies.optimize import (
    STORAGE_ERROR,
    TuneSpec,
    choose_best,
    open_storage,
    pareto_front,
    run_study,
    with_params,
)
from bench.studies.sweep import Cell, read_cell
from bench.studies.tune import TuneError

TESTS = Path(__file__).resolve().parent
BETA_BAD = 0.5  # fake jerk_mean = 50 + 100 beta breaks the rule jerk_mean <= 100 above this


def fake_cell(cell: Cell) -> dict[str, float]:
    """Closed-form metrics of a cell's config: heading is least at beta = 0.3, delta_root = 0.8;
    jerk grows with beta (the gate makes beta > 0.5 infeasible); size 0.3 with beta > 0.55
    errors (a config that crashes a cell)."""
    time.sleep(float(os.environ.get("FAKE_CELL_SLEEP", "0")))
    p = dict(cell.params)
    beta, dr = p.get("beta", 0.2), p.get("delta_root", 0.6)
    if cell.size == 0.3 and beta > 0.55:
        raise RuntimeError("synthetic crash")
    return {"heading_error_mean_deg": 100.0 * (beta - 0.3) ** 2 + 10.0 * (dr - 0.8) ** 2
            + abs(cell.size),
            "penetration_furniture_max_m": 0.01 * dr + 0.001 * abs(cell.yaw_deg),
            "jerk_mean": 50.0 + 100.0 * beta, "contact_recall": 1.0,
            "user_penetration_furniture_max_m": 0.0}


def cells(sizes=(0.0, 0.1), yaws=(0.0, 30.0)) -> tuple[Cell, ...]:
    return tuple(Cell(pair="/p", clip="default", size=s, yaw_deg=y) for s in sizes for y in yaws)


def write_objective(tmp: Path, multi: bool = False) -> Path:
    """The objective file (written once: subprocesses of a test read the parent's)."""
    p = tmp / ("multi.toml" if multi else "obj.toml")
    if p.exists():
        return p
    (tmp / "rules.toml").write_text("[rules]\njerk_mean = { max = 100.0 }\n")
    body = ('[objectives]\nheading_error_mean_deg = "minimize"\n'
            'penetration_furniture_max_m = "minimize"\n' if multi else
            "[objective]\nheading_error_mean_deg = 1.0\npenetration_furniture_max_m = 10.0\n")
    p.write_text(body + '[constraints]\nrules = "rules.toml"\n')
    return p


def spec(tmp: Path, trials: int, multi: bool = False, grid=None, seed: int | None = 3
         ) -> TuneSpec:
    search = ss.parse_search(["beta=0.05:0.6", "delta_root=0.2:1.2"])
    out = tmp / "out"
    out.mkdir(exist_ok=True)
    return TuneSpec(grid or cells(), search, load_study_objective(write_objective(tmp, multi)),
                    trials, f"sqlite:///{out / 'study.db'}", str(out), seed)


def expected_j(c: tuple[Cell, ...], params: dict) -> float:
    rows = [fake_cell(x) for x in with_params(c, params)]
    return (sum(r["heading_error_mean_deg"] for r in rows) / len(rows)
            + 10.0 * sum(r["penetration_furniture_max_m"] for r in rows) / len(rows))


# ---------------------------------------------------------------- search space and objective

def test_search_space_parses_and_names_bad_input() -> None:
    got = ss.parse_search(["beta=0.05:0.6:log", "max_iter_limb=4:20", "delta_root=0.2:1.2"])
    assert got[0] == ss.SearchParam("beta", 0.05, 0.6, log=True, integer=False)
    assert got[1].integer and got[1].text() == "max_iter_limb=4:20"
    cases = {
        "nope=0:1": ss.UNKNOWN_PARAM.format(item="nope=0:1", name="nope",
                                            names=", ".join(sorted(ss.searchable()))),
        "use_Er=0:1": ss.UNKNOWN_PARAM.format(item="use_Er=0:1", name="use_Er",
                                              names=", ".join(sorted(ss.searchable()))),
        "beta=0.4:0.1": ss.LO_NOT_BELOW_HI.format(item="beta=0.4:0.1"),
        "beta=0.2:0.2": ss.LO_NOT_BELOW_HI.format(item="beta=0.2:0.2"),
        "beta=0:1:log": ss.LOG_NEEDS_POSITIVE.format(item="beta=0:1:log"),
        "beta=0.1": ss.BAD_FORMAT.format(item="beta=0.1"),
        "beta=0.1:0.2:lin": ss.BAD_FORMAT.format(item="beta=0.1:0.2:lin"),
        "beta=a:1": ss.NOT_A_NUMBER.format(item="beta=a:1", which="LO", text="a"),
        "beta=0:nan": ss.NOT_A_NUMBER.format(item="beta=0:nan", which="HI", text="nan"),
        "max_iter_limb=2.5:9": ss.NOT_WHOLE.format(item="max_iter_limb=2.5:9",
                                                   name="max_iter_limb"),
    }
    for item, msg in cases.items():
        with pytest.raises(TuneError) as e:
            ss.parse_search([item])
        assert str(e.value) == msg
    # ends the config refuses: beta >= 0, delta_root > 0, blend_prev < 1, iterations >= 1
    for item, which in (("beta=-0.1:0.5", "LO"), ("delta_root=0:1", "LO"),
                        ("blend_prev=0.2:1.5", "HI"), ("max_iter_root=0:5", "LO")):
        with pytest.raises(TuneError, match=rf"^--search '{item}': {which} = .* is outside what "
                                            r"the config accepts \(.+\)$"):
            ss.parse_search([item])
    with pytest.raises(TuneError, match="given twice"):
        ss.parse_search(["beta=0.1:0.2", "beta=0.2:0.3"])
    with pytest.raises(TuneError, match="corner lambda_g=0, lambda_o_root=0"):
        ss.parse_search(["lambda_g=0:1", "lambda_o_root=0:1"])


def test_objective_values_and_constraints(tmp_path: Path) -> None:
    obj = load_study_objective(write_objective(tmp_path))
    assert obj.names == ("J",) and not obj.multi and obj.rules[0].metric == "jerk_mean"
    rows = [{"status": "ok", "heading_error_mean_deg": 2.0, "penetration_furniture_max_m": 0.01,
             "jerk_mean": 120.0},
            {"status": "ok", "heading_error_mean_deg": 4.0, "penetration_furniture_max_m": 0.03,
             "jerk_mean": 80.0},
            {"status": "invalid_variant"}, {"status": "error", "message": "x"}]
    assert obj.values(rows) == pytest.approx((3.0 + 10.0 * 0.02,))
    assert obj.constraints(rows) == {"jerk_mean": 1.0, "status": 1.0}
    assert obj.metric_values(rows) == pytest.approx({"heading_error_mean_deg": 3.0,
                                                     "penetration_furniture_max_m": 0.02})
    multi = load_study_objective(write_objective(tmp_path, multi=True))
    assert multi.directions == ("minimize", "minimize")
    assert multi.values(rows) == pytest.approx((3.0, 0.02))
    nan_rows = [{"status": "ok", "heading_error_mean_deg": float("nan"),
                 "penetration_furniture_max_m": 0.0, "jerk_mean": 1.0}]
    assert obj.values(nan_rows) == (math.inf,)  # undefined is the worst, never a perfect 0
    bad = {
        "[objective]\nx = 1\n[objectives]\ny = \"minimize\"\n": "exactly one of",
        "[objectives]\nx = \"up\"\n": "must be \"minimize\" or \"maximize\"",
        "[objective]\nx = 1\n[constraints]\nrules = \"missing.toml\"\n": "file not found",
        "[objective]\nx = 1\n[constraint]\nrules = \"r.toml\"\n": "unknown table(s) constraint",
        "[objective]\nx = 1\n[options]\naggregate = \"median\"\n": "aggregate",
    }
    for text, msg in bad.items():
        p = tmp_path / "bad.toml"
        p.write_text(text)
        with pytest.raises(TuneError, match=msg.replace("(", r"\(").replace(")", r"\)")):
            load_study_objective(p)


def test_storage_that_cannot_be_opened() -> None:
    for url in ("sqlite:////no/such/folder/study.db", "nosuchdialect://x", "not a url"):
        with pytest.raises(TuneError) as e:
            open_storage(url)
        msg = str(e.value)
        assert msg.startswith(STORAGE_ERROR.format(url=url, why="")[:-1]) and "\n" not in msg


# ---------------------------------------------------------------- a small study

def test_small_study_is_consistent_with_its_cells(tmp_path: Path) -> None:
    calls: list[str] = []

    def counting(c: Cell) -> dict:
        calls.append(c.cell_id)
        return fake_cell(c)

    s = spec(tmp_path, trials=8)
    records = run_study(s, cell_fn=counting, workers=1)
    done = [r for r in records if r.state == "COMPLETE"]
    assert len(done) == 8 == len(records)
    assert len(calls) == len(set(calls)) == 8 * 4  # every trial's 4 cells, none twice
    for r in done:
        assert set(r.params) == {"beta", "delta_root"} and r.ok_cells == 4
        assert 0.05 <= r.params["beta"] <= 0.6 and 0.2 <= r.params["delta_root"] <= 1.2
        assert r.values[0] == pytest.approx(expected_j(s.train, r.params), rel=1e-12)
        # the cells named by the trial are the stored rows of exactly this config
        assert sorted(r.cells) == sorted(c.cell_id for c in with_params(s.train, r.params))
        for cid in r.cells:
            row = read_cell(s.cache_dir, cid)
            assert row["param_beta"] == r.params["beta"]
        assert r.feasible == (r.params["beta"] <= BETA_BAD)
        assert r.constraints["jerk_mean"] == (0.0 if r.feasible else 4.0)
    best = choose_best(records, ("minimize",))
    feas = [r for r in done if r.feasible]
    assert best.feasible and best.values[0] == min(r.values[0] for r in feas)
    # the same spec again: nothing to do, no cell recomputed
    calls.clear()
    again = run_study(s, cell_fn=counting, workers=1)
    assert calls == [] and [r.number for r in again] == [r.number for r in records]
    # more trials: the study continues from 8 to 10
    calls.clear()
    more = run_study(spec(tmp_path, trials=10), cell_fn=counting, workers=1)
    assert sum(r.state == "COMPLETE" for r in more) == 10 and len(calls) == 2 * 4


def test_infeasible_and_errored_trials_are_reported(tmp_path: Path) -> None:
    grid = cells(sizes=(0.0, 0.3), yaws=(0.0,))
    s = spec(tmp_path, trials=12, grid=grid, seed=11)
    records = run_study(s, cell_fn=fake_cell, workers=1)
    crashed = [r for r in records if r.params.get("beta", 0) > 0.55]
    assert crashed, "seed 11 should draw a beta above 0.55 in 12 trials"
    for r in crashed:  # one cell errored: the trial is COMPLETE, infeasible, 'status' broken
        assert r.state == "COMPLETE" and not r.feasible
        assert r.constraints["status"] == 1.0 and r.ok_cells == 1
        assert "status:1" in r.broken()
    for r in records:
        if r.params["beta"] <= BETA_BAD:
            assert r.feasible and r.broken() == ""


def test_pareto_front_of_two_objectives(tmp_path: Path) -> None:
    s = spec(tmp_path, trials=10, multi=True)
    records = run_study(s, cell_fn=fake_cell, workers=1)
    front = pareto_front(records, s.objective.directions)
    feas = [r for r in records if r.feasible]
    assert front and all(r.feasible for r in front)
    for r in feas:  # every feasible trial is on the front or dominated by a front trial
        on = r in front
        dominated = any(all(a <= b for a, b in zip(f.values, r.values, strict=True))
                        and f.values != r.values for f in front)
        assert on != dominated
    best = choose_best(records, s.objective.directions)
    assert best in front


# ---------------------------------------------------------------- SIGKILL, resume, sharing

SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from pathlib import Path
from test_optimize import fake_cell, spec
from bench.studies.optimize import run_study
run_study(spec(Path({tmp!r}), trials={trials}, seed={seed}), cell_fn=fake_cell, workers=1)
"""


def _start(tmp: Path, trials: int, seed: int, sleep: str) -> subprocess.Popen:
    env = dict(os.environ, FAKE_CELL_SLEEP=sleep)
    script = SCRIPT.format(tests=str(TESTS), tmp=str(tmp), trials=trials, seed=seed)
    return subprocess.Popen([sys.executable, "-c", script], env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _trials(tmp: Path) -> list:
    import optuna

    storage = f"sqlite:///{tmp / 'out' / 'study.db'}"
    names = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    if not names:
        return []
    return optuna.load_study(study_name=names[0], storage=storage).get_trials(deepcopy=False)


def test_sigkill_loses_only_the_trial_in_flight_and_a_rerun_resumes(tmp_path: Path) -> None:
    spec(tmp_path, trials=6)  # the files the subprocess reads
    proc = _start(tmp_path, trials=6, seed=5, sleep="0.15")
    deadline = time.monotonic() + 120
    complete = []
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            ts = _trials(tmp_path)
        except Exception:  # noqa: BLE001 - the database may not exist yet
            ts = []
        complete = [t for t in ts if t.state.name == "COMPLETE"]
        # kill inside a trial's cells: its parameters drawn and its cells named (a trial killed
        # before it drew them has nothing to keep, and its retry draws afresh)
        if len(complete) >= 2 and any(t.state.name == "RUNNING" and "cells" in t.user_attrs
                                      for t in ts):
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {t.number: t.params for t in _trials(tmp_path) if t.state.name == "COMPLETE"}
    running = [t for t in _trials(tmp_path) if t.state.name == "RUNNING"]
    assert len(before) >= 2 and len(running) == 1
    killed = running[0]
    calls: list[str] = []

    def counting(c: Cell) -> dict:
        calls.append(c.cell_id)
        return fake_cell(c)

    records = run_study(spec(tmp_path, trials=6, seed=5), cell_fn=counting, workers=1)
    by = {r.number: r for r in records}
    assert sum(r.state == "COMPLETE" for r in records) == 6
    for n, params in before.items():  # the finished trials survive as they were
        assert by[n].state == "COMPLETE" and by[n].params == params
    assert by[killed.number].state == "FAIL"  # its process is gone: failed at once...
    retry = [r for r in records if r.number > killed.number and r.params == killed.params]
    assert len(retry) == 1 and retry[0].state == "COMPLETE"  # ...and retried, same params
    # only the cells of unfinished trials ran again (the killed trial's finished cells were kept)
    assert len(calls) <= (6 - len(before)) * 4


def test_two_processes_share_one_sqlite_study(tmp_path: Path) -> None:
    spec(tmp_path, trials=8)  # the files the subprocesses read
    procs = [_start(tmp_path, trials=8, seed=7, sleep="0.05") for _ in range(2)]
    for p in procs:
        out, err = p.communicate(timeout=240)
        assert p.returncode == 0, err
    ts = _trials(tmp_path)
    complete = [t for t in ts if t.state.name == "COMPLETE"]
    assert 8 <= len(complete) <= 9  # each stops at 8 finished + running; one in flight may finish
    workers = {t.user_attrs["process"] for t in complete}
    assert len(workers) == 2  # both processes ran trials of the one study
    assert len({t.number for t in ts}) == len(ts)
    s = spec(tmp_path, trials=8)
    for t in complete:
        assert t.values[0] == pytest.approx(expected_j(s.train, t.params), rel=1e-12)
    params = [json.dumps(t.params, sort_keys=True) for t in complete]
    assert len(set(params)) == len(params)  # the second process did not redraw the first's
