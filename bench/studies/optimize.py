"""Multi-parameter tuning as an Optuna study: each trial is a sweep with that trial's config.

A trial draws the searched parameters (bench.studies.search_space), adds them to the ``params``
of every training cell and runs those cells through the sweep engine
(``bench.studies.sweep.run_cells``) into one cell store, ``OUT/cells``: a cell is
content-addressed by its inputs, so a retried trial, a rerun or a second process finds the cells
already computed. The trial's value(s) and constraints come from bench.studies.objective; each
constraint is set with ``trial.set_constraint``, which Optuna's samplers (TPE, also for several
objectives) and ``best_trial`` use to tell feasible trials from infeasible ones.

Persistence and sharing (Optuna's RDB storage, SQLite by default): the study's name is a hash of
the training cells, the search space and the objective, so the same command finds its study
again and resumes until ``trials`` trials are COMPLETE; a different search on the same storage
gets its own study. Several ``tune`` processes on one storage work on the same study (Optuna's
storage hands each its own trials; they stop when finished + running trials reach the target).
A SIGKILL loses only the trials in flight: such a trial is left RUNNING in the storage; the
next process on the same host sees that its process is gone and fails it at once, any other one
after the heartbeat's grace period; either way it is retried with the same parameters (its
finished cells are in the store).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import math
import os
import socket
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

try:
    import fcntl  # POSIX; without it (Windows) a new SQLite storage is opened unlocked
except ImportError:  # pragma: no cover
    fcntl = None

from bench.io import pid_alive
from bench.studies.objective import StudyObjective
from bench.studies.search_space import SearchParam
from bench.studies.sweep import STATUS_ERROR, STATUS_OK, Cell, CellFn, run_cell, run_cells
from bench.studies.tune import TuneError

HEARTBEAT_S = 10  # a running trial's heartbeat period in the storage
GRACE_S = 60  # a trial silent this long is stale (its process died), failed and retried
MAX_RETRY = 3  # retries of a trial whose process died
SQLITE_TIMEOUT_S = 60  # wait this long for another process's write lock
OPEN_ATTEMPTS = 5  # opening a new storage that another process is creating
STORAGE_ERROR = "--storage {url}: cannot be opened ({why})"
OTHER_STUDY = ("--study {name} in {url} was made for another search (cells, --search or "
               "objective differ); use another --study or --out")


@dataclass(frozen=True)
class TuneSpec:
    """What a study searches: the training cells (with the base config's params), the searched
    parameters, the objective, the number of finished trials wanted and where it is stored."""

    train: tuple[Cell, ...]
    search: tuple[SearchParam, ...]
    objective: StudyObjective
    trials: int
    storage: str
    cache_dir: str  # the cell store (OUT)
    seed: int | None = None
    study_name: str | None = None

    def identity(self) -> dict[str, Any]:
        """What makes two runs the same study (stored with it, compared on resume)."""
        return {"cells": [c.cell_id for c in self.train],
                "search": [p.text() for p in self.search], "objective": self.objective.record()}

    def name(self) -> str:
        """``--study`` or ``tune-`` + 12 hex digits of the identity."""
        if self.study_name:
            return self.study_name
        key = json.dumps(self.identity(), sort_keys=True)
        return "tune-" + hashlib.sha256(key.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class TrialRecord:
    """One trial as read back from the storage."""

    number: int
    state: str  # COMPLETE, RUNNING, FAIL, WAITING, PRUNED
    params: dict[str, float | int]
    values: tuple[float, ...] | None
    constraints: dict[str, float] = field(default_factory=dict)
    ok_cells: int = 0
    cells: tuple[str, ...] = ()
    duration_s: float | None = None

    @property
    def feasible(self) -> bool:
        return self.state == "COMPLETE" and all(v <= 0 for v in self.constraints.values())

    @property
    def violation(self) -> float:
        """Cells breaking the gates, summed over the rules (0 = feasible)."""
        return sum(v for v in self.constraints.values() if v > 0)

    def broken(self) -> str:
        """``rule:cells`` of every broken rule, space-separated."""
        return " ".join(f"{k}:{v:g}" for k, v in sorted(self.constraints.items()) if v > 0)


@dataclass(frozen=True)
class Evaluation:
    """A config's objective value(s) and constraints on a set of cells."""

    values: tuple[float, ...]
    constraints: dict[str, float]
    ok_cells: int
    cells: int
    metrics: dict[str, float] = field(default_factory=dict)  # each objective metric, aggregated

    @property
    def feasible(self) -> bool:
        return all(v <= 0 for v in self.constraints.values())


def import_optuna():
    """optuna, with an install hint when it is missing."""
    try:
        import optuna
    except ImportError as e:  # pragma: no cover - a dependency of the package
        raise TuneError("tune --search needs optuna (pip install optuna)") from e
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # heartbeats and their retry callback are marked experimental since Optuna 2.8; we rely on
    # them knowingly, so their warning is not repeated to every user
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    return optuna


def open_storage(url: str):
    """Optuna's RDB storage at ``url`` with heartbeats and retry of dead trials; TuneError with
    one line when the URL cannot be opened (bad URL, missing driver, unreachable server, a
    folder that does not exist)."""
    optuna = import_optuna()
    engine = {"connect_args": {"timeout": SQLITE_TIMEOUT_S}} if url.startswith("sqlite") else {}
    with _creation_lock(url):
        for attempt in range(OPEN_ATTEMPTS):
            try:
                return optuna.storages.RDBStorage(
                    url, engine_kwargs=engine, heartbeat_interval=HEARTBEAT_S,
                    grace_period=GRACE_S,
                    heartbeat_stale_trial_callback=retry_trial)
            except Exception as e:  # noqa: BLE001 - SQLAlchemy, drivers, Optuna raise many types
                why = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
                # two processes creating the tables of a new server database at once: the
                # loser's CREATE fails and the tables exist a moment later
                if ("already exists" in why or "UNIQUE constraint" in why) and (
                        attempt + 1 < OPEN_ATTEMPTS):
                    time.sleep(0.2 * (attempt + 1))
                    continue
                raise TuneError(STORAGE_ERROR.format(url=url, why=f"{type(e).__name__}: {why}")
                                ) from e
    raise AssertionError("unreachable")


@contextlib.contextmanager
def _creation_lock(url: str) -> Iterator[None]:
    """For a SQLite file, an exclusive ``flock`` on ``FILE.lock`` while the storage is opened:
    Optuna creates its tables and stamps their schema version on first use, which two processes
    doing at once break (a table or version row created twice)."""
    db = url[len("sqlite:///"):].split("?", 1)[0] if url.startswith("sqlite:///") else ""
    if fcntl is None or not db or db == ":memory:" or not Path(db).parent.is_dir():
        yield
        return
    with open(f"{db}.lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def with_params(cells: tuple[Cell, ...] | list[Cell], params: dict[str, Any]) -> list[Cell]:
    """The cells with ``params`` set (replacing the same names), names sorted: the id of a cell
    depends only on its config, not on the order the parameters were given."""
    out = []
    for c in cells:
        merged = {**dict(c.params), **params}
        out.append(replace(c, params=tuple(sorted(merged.items()))))
    return out


def evaluate(cells: list[Cell], objective: StudyObjective, cache_dir: str | Path,
             cell_fn: CellFn = run_cell, **run: Any) -> tuple[Evaluation, list[dict[str, Any]]]:
    """Run (or read from the store) ``cells`` and score them: (Evaluation, rows)."""
    rows = run_cells(cells, cache_dir, cell_fn, progress=False, **run)
    objective.check_metrics(rows)
    ev = Evaluation(objective.values(rows), objective.constraints(rows),
                    sum(1 for r in rows if r.get("status") == STATUS_OK), len(rows),
                    objective.metric_values(rows))
    return ev, rows


def run_study(spec: TuneSpec, cell_fn: CellFn = run_cell, workers: int | None = None,
              backend: str = "local", ray_address: str | None = None,
              on_trial: Callable[[int], None] | None = None) -> list[TrialRecord]:
    """Run trials until ``spec.trials`` are COMPLETE in the study (resuming what the storage
    holds) and return every trial of the study. ``on_trial(n_complete)`` after each trial."""
    optuna = import_optuna()
    storage = open_storage(spec.storage)
    study, created = _load_or_create(optuna, storage, spec)
    n_before = len(study.get_trials(deepcopy=False))
    study.sampler = optuna.samplers.TPESampler(seed=_seed(spec.seed, created, n_before))
    retry = retry_trial
    run = {"workers": workers, "backend": backend, "ray_address": ray_address}

    def objective(trial) -> tuple[float, ...] | float:
        trial.set_user_attr("process", process_token(os.getpid()))
        params = {p.name: p.suggest(trial) for p in spec.search}
        cells = with_params(spec.train, params)
        trial.set_user_attr("cells", " ".join(c.cell_id for c in cells))
        ev, rows = evaluate(cells, spec.objective, spec.cache_dir, cell_fn, **run)
        for k, v in ev.constraints.items():
            trial.set_constraint(k, v)
        trial.set_user_attr("ok_cells", ev.ok_cells)
        trial.set_user_attr("error_cells", sum(1 for r in rows if r["status"] == STATUS_ERROR))
        return ev.values if spec.objective.multi else ev.values[0]

    def stop_when_done(study, _trial) -> None:
        fail_dead_trials(study, storage, retry)
        complete, running = _counts(study)
        if on_trial is not None:
            on_trial(complete)
        if complete >= spec.trials or complete + running >= spec.trials:
            study.stop()

    fail_dead_trials(study, storage, retry)
    complete, running = _counts(study)
    if complete < spec.trials and complete + running < spec.trials:
        study.optimize(objective, n_trials=None, callbacks=[stop_when_done],
                       gc_after_trial=False, show_progress_bar=False)
    return trial_records(study)


def _load_or_create(optuna, storage, spec: TuneSpec):
    """(study, whether this call created it); TuneError if ``--study`` names another search."""
    name = spec.name()
    directions = list(spec.objective.directions)
    try:
        study = optuna.create_study(storage=storage, study_name=name, directions=directions)
        study.set_user_attr("identity", spec.identity())
        return study, True
    except optuna.exceptions.DuplicatedStudyError:
        pass
    study = optuna.load_study(study_name=name, storage=storage)
    stored = study.user_attrs.get("identity")
    same_dirs = [d.name.lower() for d in study.directions] == directions
    if (stored is not None and stored != json.loads(json.dumps(spec.identity()))) or not same_dirs:
        raise TuneError(OTHER_STUDY.format(name=name, url=spec.storage))
    return study, False


def _seed(seed: int | None, created: bool, n_before: int) -> int | None:
    """The creating process samples with ``seed`` (a fresh single run is reproducible); a
    resumed or second process mixes in the trial count and its pid, so it does not redraw the
    first process's startup points."""
    if seed is None or created:
        return seed
    return (seed * 1_000_003 + n_before * 7_919 + os.getpid()) % 2**32


def _counts(study) -> tuple[int, int]:
    from optuna.trial import TrialState

    states = [t.state for t in study.get_trials(deepcopy=False)]
    return states.count(TrialState.COMPLETE), states.count(TrialState.RUNNING)


def process_token(pid: int) -> str:
    """``host:pid:start`` of a process (its start time in clock ticks since boot, from
    /proc, so a recycled pid is not mistaken for the process; ``-`` where /proc is absent)."""
    start = "-"
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        start = stat.rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        pass
    return f"{socket.gethostname()}:{pid}:{start}"


def _alive(token: str) -> bool:
    """Whether the process of ``token`` (this host only) is still running."""
    host, _, rest = token.partition(":")
    pid_text, _, start = rest.partition(":")
    if host != socket.gethostname() or not pid_text.isdigit():
        return True  # another machine: only the heartbeat can tell
    pid = int(pid_text)
    if not pid_alive(pid):
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state != "Z" and process_token(pid) == token


def retry_trial(study, trial) -> None:
    """Queue a dead trial again with its parameters (Optuna's RetryHeartbeatStaleTrialCallback,
    at most MAX_RETRY times), without the constraints it may have set before it died: the
    retry sets its own, and Optuna ignores a constraint set twice."""
    from optuna.storages import RetryHeartbeatStaleTrialCallback

    clean = copy.deepcopy(trial)
    clean.system_attrs = {k: v for k, v in trial.system_attrs.items()
                          if not k.startswith("constraints")}
    RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)(study, clean)


def fail_dead_trials(study, storage, retry) -> list[int]:
    """Fail the RUNNING trials whose process (on this host) has died, and queue their retries
    (the same parameters); the trial numbers failed."""
    from optuna.exceptions import UpdateFinishedTrialError
    from optuna.trial import TrialState

    failed = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        token = t.user_attrs.get("process")
        if not token or _alive(token):
            continue
        try:
            if storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL):
                failed.append(t.number)
                retry(study, copy.deepcopy(storage.get_trial(t._trial_id)))
        except UpdateFinishedTrialError:  # another process failed it first
            continue
    return failed


def trial_records(study) -> list[TrialRecord]:
    """Every trial of the study, in trial order."""
    out = []
    for t in study.get_trials(deepcopy=False):
        dur = (t.datetime_complete - t.datetime_start).total_seconds() if (
            t.datetime_complete and t.datetime_start) else None
        cells = tuple(str(t.user_attrs.get("cells", "")).split())
        out.append(TrialRecord(t.number, t.state.name, dict(t.params),
                               tuple(t.values) if t.values is not None else None,
                               dict(t.constraints), int(t.user_attrs.get("ok_cells", 0)), cells,
                               dur))
    return out


def pareto_front(records: list[TrialRecord], directions: tuple[str, ...]) -> list[TrialRecord]:
    """The feasible COMPLETE trials no other feasible trial dominates."""
    pts = [r for r in records if r.feasible and r.values is not None]
    sign = [1.0 if d == "minimize" else -1.0 for d in directions]

    def key(r: TrialRecord) -> list[float]:
        return [s * v for s, v in zip(sign, r.values or (), strict=True)]

    def dominates(a: list[float], b: list[float]) -> bool:
        return all(x <= y for x, y in zip(a, b, strict=True)) and a != b

    return [r for r in pts if not any(dominates(key(o), key(r)) for o in pts if o is not r)]


def choose_best(records: list[TrialRecord], directions: tuple[str, ...]) -> TrialRecord | None:
    """The tuned trial. One objective: the feasible trial of least J (none feasible: the least
    infeasible, then least J). Several: on the Pareto front the trial nearest the ideal point,
    each objective scaled to [0, 1] over the front (the compromise; pareto.csv has the rest)."""
    done = [r for r in records if r.state == "COMPLETE" and r.values is not None]
    if not done:
        return None
    sign = [1.0 if d == "minimize" else -1.0 for d in directions]
    feasible = [r for r in done if r.feasible]
    if len(directions) == 1 or not feasible:
        pool = feasible or done
        return min(pool, key=lambda r: (r.violation, sign[0] * _finite(r.values[0]), r.number))
    front = pareto_front(records, directions)
    scaled = []
    for i, s in enumerate(sign):
        col = [s * _finite(r.values[i]) for r in front]
        lo, hi = min(col), max(col)
        scaled.append([(v - lo) / (hi - lo) if hi > lo else 0.0 for v in col])
    dist = [math.fsum(scaled[i][j] ** 2 for i in range(len(sign))) for j in range(len(front))]
    return min(zip(dist, (r.number for r in front), front, strict=True))[2]


def _finite(v: float) -> float:
    return v if math.isfinite(v) else math.copysign(1e300, v)


def param_importances(spec: TuneSpec) -> dict[str, dict[str, float]]:
    """Per objective, each searched parameter's importance (Optuna's PED-ANOVA over the
    feasible COMPLETE trials; normalised to sum 1); {} per objective when there are too few
    trials to tell (PED-ANOVA needs a top quantile of several trials)."""
    optuna = import_optuna()
    study = optuna.load_study(study_name=spec.name(), storage=open_storage(spec.storage))
    out: dict[str, dict[str, float]] = {}
    for i, name in enumerate(spec.objective.names):
        def target(t, i=i) -> float:
            return t.values[i]

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                imp = optuna.importance.get_param_importances(
                    study, evaluator=optuna.importance.PedAnovaImportanceEvaluator(),
                    target=target if spec.objective.multi else None)
        except (ValueError, RuntimeError, ZeroDivisionError):
            imp = {}
        out[name] = {k: float(v) for k, v in imp.items() if math.isfinite(float(v))}
    return out
