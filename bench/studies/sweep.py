"""Sweeps like the paper's user study (Sec. 9.5): one cell per size x yaw x method x params x clip.

Each cell builds the remote variant of the pair's local scene (bench.spaces.variants), runs
``bench.pipeline.adapt_clip`` in memory and stores one metrics row. Crash safety: every finished
cell is written to ``OUT/cells/<cell_id>.json`` (temp file + ``os.replace``: complete or absent);
``OUT/results.parquet`` (and ``results.csv``) are rebuilt from the sweep's own cell files at the
end of every run. A rerun with the same ``OUT`` skips the finished cells (an interrupted sweep
resumes, no cell is stored twice). The cell id hashes what decides the result: the axes, the
motion file's content, the reading flags (``--unit/--up/--height/--roles``) and the version.

One sweep per ``OUT`` at a time: :func:`run_sweep` holds an advisory lock on it (a second sweep
refuses at once, naming the holder's PID). Workers die with the sweep (``PR_SET_PDEATHSIG``, and
a watchdog on their parent's PID); the scratch folder of the variants is removed at exit, also
after an error (a SIGKILLed sweep's one is removed by the next sweep).

Row columns: the axes (``clip``, ``pair``, ``size``, ``yaw_deg``, ``object``, ``method``,
``param_<name>``, ``cp_count`` when swept, ``read_<flag>`` when given), ``status`` (ok |
invalid_variant | error) and ``message``, the avatar metrics under their metrics.json names, the
user's with ``user_``, ``frames``, ``fps``, adapter timing, ``cell_seconds``, ``version_*``, ``cell_id``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import multiprocessing as mp
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import mujoco
import numpy
from tqdm import tqdm

from adapter.config import AdapterConfig
from bench.clips.load import read_columns
from bench.io import remove_stale_temps
from bench.locks import folder_lock
from bench.spaces.variants import VariantError
from bench.studies.sweep_folder import (  # noqa: F401 - the cell store is re-exported
    AXES,
    SweepError,
    cells_dir,
    die_with_parent,
    drop_scratch,
    finished_ids,
    has_scratch,
    read_cell,
    read_cells,
    read_results,
    scratch_dir,
    write_cell,
    write_results,
)
from bench.studies.sweep_worker import (  # noqa: F401 - the cell functions are re-exported
    build_pair,
    flatten_metrics,
    load_clip,
    reference_cell,
    run_cell,
)
from mjcf_scenes.loader import load_scene, pair_dir

STATUS_OK = "ok"
STATUS_INVALID = "invalid_variant"
STATUS_ERROR = "error"
TIMING_COLUMNS = ("cell_seconds", "adapter_ms_median", "adapter_ms_p99", "adapter_cpu_ms_median",
                  "adapter_cpu_ms_p99")

CellFn = Callable[["Cell"], dict[str, Any]]
#: default of ``--max-cells``: a grid larger than this is refused before anything runs
DEFAULT_MAX_CELLS = 10_000

MSG_RANGE = "range {text!r}: expected START:STOP:STEP, a,b,c or a number"
MSG_RANGE_STEP = "range {text!r}: STEP must be non-zero, from START to STOP"
MSG_RANGE_FINITE = "range {text!r}: expected finite numbers"
MSG_RANGE_TOO_MANY = ("range {text!r}: {n} values, more than --max-cells {limit} (a coarser "
                      "STEP, or raise --max-cells)")
MSG_TOO_MANY_CELLS = ("the grid has {n} cells, more than --max-cells {limit} (fewer values, or "
                      "raise --max-cells)")
MSG_PARAM = "--param {item!r}: expected NAME=V1,V2,..."


def parse_range(text: str, limit: int = DEFAULT_MAX_CELLS) -> tuple[float, ...]:
    """Values of ``START:STOP:STEP`` (STOP included when on the grid), ``a,b,c`` or one number.

    Float steps are counted, not accumulated: ``-0.5:0.8:0.1`` gives 14 values, each rounded to
    12 decimals so that 0.1 * 3 prints as 0.3. Non-finite values and more than ``limit`` values
    (``0:1:1e-9``, a billion) are refused before any list is built.
    """
    s = text.strip()
    try:
        if ":" in s:
            parts = [float(p) for p in s.split(":")]
            if len(parts) != 3:
                raise ValueError
            if not all(math.isfinite(p) for p in parts):
                raise SweepError(MSG_RANGE_FINITE.format(text=text))
            start, stop, step = parts
            if step == 0 or (stop - start) * step < 0:
                raise SweepError(MSG_RANGE_STEP.format(text=text))
            span = (stop - start) / step
            if not span < limit:
                raise SweepError(MSG_RANGE_TOO_MANY.format(text=text, n=f"{span + 1:.3g}",
                                                           limit=limit))
            n = math.floor(span + 1e-9) + 1
            return tuple(round(start + i * step, 12) + 0.0 for i in range(n))
        values = tuple(float(p) for p in s.split(",") if p.strip())
    except ValueError as e:
        raise SweepError(MSG_RANGE.format(text=text)) from e
    if not values:
        raise SweepError(MSG_RANGE.format(text=text))
    if not all(math.isfinite(v) for v in values):
        raise SweepError(MSG_RANGE_FINITE.format(text=text))
    if len(values) > limit:
        raise SweepError(MSG_RANGE_TOO_MANY.format(text=text, n=len(values), limit=limit))
    return values


def parse_params(items: Sequence[str] | None) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """``["beta=0.05,0.1", "blend=true"]`` -> ``(("beta", (0.05, 0.1)), ("blend", (True,)))``."""
    out: list[tuple[str, tuple[Any, ...]]] = []
    for item in items or ():
        name, eq, vals = item.partition("=")
        if not eq or not name.strip() or not vals.strip():
            raise SweepError(MSG_PARAM.format(item=item))
        if ":" in vals:
            values: tuple[Any, ...] = parse_range(vals)
        else:
            values = tuple(_scalar(v) for v in vals.split(",") if v.strip())
        out.append((name.strip(), values))
    return tuple(out)


def config_params(path: str | Path) -> tuple[tuple[str, Any], ...]:
    """The fields an AdapterConfig TOML (``adapt --config``, tune's best.toml) sets to values
    other than the paper's defaults, as cell params sorted by name (tuples as lists, so a cell
    id is the same JSON whichever way the value was read)."""
    cfg, ref = AdapterConfig.from_toml(path), AdapterConfig()
    out = []
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if v != getattr(ref, f.name):
            out.append((f.name, list(v) if isinstance(v, tuple) else v))
    return tuple(sorted(out))


def _scalar(v: str) -> Any:
    v = v.strip()
    if v.lower() in ("true", "false"):
        return v.lower() == "true"
    try:
        return int(v)
    except ValueError:
        pass
    try:
        return float(v)
    except ValueError:
        return v


@dataclass(frozen=True)
class Cell:
    """One sweep cell: the inputs that decide its result (and hence its id)."""

    pair: str  # pair folder (absolute) whose local.xml the variant starts from
    clip: str  # "default" or a motion file path
    size: float = 0.0
    yaw_deg: float = 0.0
    object: str | None = None
    method: str = "tps"
    params: tuple[tuple[str, Any], ...] = ()
    cp_count: int | None = None  # keep this many of ``object``'s control points (Fig. 14)
    seat_raise_m: float = 0.0  # raise ``object``'s seat (bench.spaces.variants, non-affine)
    clip_hash: str = ""  # content hash of the motion file (and its ASF, labels): clip_digest
    read: tuple[tuple[str, Any], ...] = ()  # --unit/--up/--height/--roles: ReadOptions.key()

    @property
    def cell_id(self) -> str:
        """Stable 16-hex hash of the inputs (same inputs, same id, on every machine): the axes,
        the motion file's content hash and the project version (a new version recomputes)."""
        d: dict[str, Any] = {"pair": self.pair, "clip": self.clip, "size": float(self.size),
                             "yaw_deg": float(self.yaw_deg), "object": self.object,
                             "method": self.method, "params": [list(p) for p in self.params],
                             "clip_hash": self.clip_hash,
                             "version": versions()["version_package"]}
        if self.cp_count is not None:  # only when set, so older cell ids stay valid
            d["cp_count"] = int(self.cp_count)
        if self.seat_raise_m:
            d["seat_raise_m"] = float(self.seat_raise_m)
        d.update({"read": [list(p) for p in self.read]} if self.read else {})  # another unit
        key = json.dumps(d, sort_keys=True)
        return hashlib.sha256(key.encode()).hexdigest()[:16]

    def axes(self) -> dict[str, Any]:
        """The row's axis columns."""
        row: dict[str, Any] = {"clip": self.clip, "pair": self.pair, "size": float(self.size),
                               "yaw_deg": float(self.yaw_deg), "object": self.object or "",
                               "method": self.method}
        for k, v in self.params:
            row[f"param_{k}"] = v
        if self.cp_count is not None:
            row["cp_count"] = float(self.cp_count)
        if self.seat_raise_m:
            row["seat_raise_m"] = float(self.seat_raise_m)
        row.update(read_columns(self.read))
        return row


@dataclass(frozen=True)
class SweepSpec:
    """The grid of a sweep; ``cells()`` is its product in a fixed order."""

    pair: str
    clips: tuple[str, ...] = ("default",)
    sizes: tuple[float, ...] = (0.0,)
    yaws: tuple[float, ...] = (0.0,)
    object: str | None = None
    methods: tuple[str, ...] = ("tps",)
    params: tuple[tuple[str, tuple[Any, ...]], ...] = field(default=())
    cp_counts: tuple[int | None, ...] = (None,)  # control points kept on ``object`` (Fig. 14)
    seat_raise_m: float = 0.0  # raise ``object``'s seat by this in every cell
    clip_hashes: tuple[str, ...] = ()  # clip_digest of each clip (same order), "" = none
    read: tuple[tuple[str, Any], ...] = ()  # how motion files are read (ReadOptions.key())

    def n_cells(self) -> int:
        """Number of cells, without building them."""
        n = len(self.clips) * len(self.methods) * len(self.cp_counts) * len(self.sizes)
        n *= len(self.yaws)
        for _, v in self.params:
            n *= len(v)
        return n

    def cells(self) -> list[Cell]:
        """Every combination clip x method x params x cp count x size x yaw, as cells."""

        names = [k for k, _ in self.params]
        combos = list(itertools.product(*[v for _, v in self.params])) if self.params else [()]
        hashes = dict(zip(self.clips, self.clip_hashes, strict=False))
        return [Cell(self.pair, clip, float(s), float(y), self.object, m,
                     tuple(zip(names, combo, strict=True)), n, self.seat_raise_m,
                     hashes.get(clip, ""), self.read if clip != "default" else ())
                for clip in self.clips for m in self.methods for combo in combos
                for n in self.cp_counts for s in self.sizes for y in self.yaws]


def resolve_pair(pair: str) -> str:
    """Absolute folder of a pair given as a folder or a shipped pair name (``pair_dir``)."""
    p = Path(pair)
    if not (p / "local.xml").exists():
        try:
            p = Path(pair_dir(pair))
        except Exception as e:  # noqa: BLE001 - any failure means "not a pair"
            raise SweepError(f"--pair {pair!r}: neither a folder with local.xml nor a shipped "
                             f"pair ({e})") from e
    if not (p / "local.xml").exists():
        raise SweepError(f"--pair {pair!r}: {p}/local.xml not found")
    return str(p.resolve())


# ---------------------------------------------------------------- production cell function

def pair_objects(pair_dir: str) -> tuple[str, ...]:
    """Object names of a pair folder's local scene (loading it: a broken MJCF is one
    SceneError line naming the file, once, instead of an error in every cell)."""
    return tuple(load_scene(Path(pair_dir) / "local.xml").object_names)


# ---------------------------------------------------------------- the runner

@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """Versions stored in every row."""


    out = {"version_numpy": numpy.__version__}
    try:
        out["version_package"] = metadata.version("avatar-adapt")
    except metadata.PackageNotFoundError:
        out["version_package"] = "unknown"
    out["version_mujoco"] = mujoco.__version__
    return out


def execute_cell(cell_fn: CellFn, cell: Cell) -> dict[str, Any]:
    """Run one cell, never raising: invalid variants and errors become the row's status."""

    t0 = time.perf_counter()
    row = cell.axes()
    try:
        metrics = cell_fn(cell)
        for k in list(metrics):
            if k in row:  # e.g. metrics' own clip/pair names: keep the axes, store as *_name
                metrics[f"{k}_name"] = metrics.pop(k)
        row.update(metrics)
        row["status"], row["message"] = STATUS_OK, ""
    except VariantError as e:
        row["status"], row["message"] = STATUS_INVALID, str(e)
    except Exception as e:  # noqa: BLE001 - a sweep reports a failing cell and goes on
        row["status"], row["message"] = STATUS_ERROR, f"{type(e).__name__}: {e}"
    row["cell_seconds"] = time.perf_counter() - t0
    row.update(versions())
    row["cell_id"] = cell.cell_id
    return row


def _init_worker(clips: tuple[tuple[str, tuple], ...], preload: bool, parent: int) -> None:
    die_with_parent(parent)
    if preload:
        for c in clips:  # (clip, read options)
            try:
                load_clip(*c)
            except Exception:  # noqa: BLE001 - the cell itself will report it
                pass


def run_sweep(cells: Iterable[Cell], out_dir: str | Path, cell_fn: CellFn = run_cell,
              workers: int | None = None, backend: str = "local", progress: bool = True,
              csv: bool = False, ray_address: str | None = None) -> list[dict[str, Any]]:
    """Run the cells not yet stored in ``out_dir``, persist each, rebuild the results table.

    ``workers`` defaults to all local cores; 1 runs in this process (backend ray: the CPUs of
    the local Ray instance). ``ray_address`` (or ``RAY_ADDRESS``) points the ray backend at an
    existing cluster instead. Returns the stored rows of ``cells`` (the table holds only
    them). One sweep process per ``out_dir`` at a time: the folder is locked while this runs
    (bench.locks.folder_lock; a second sweep refuses, naming this one's PID).
    """
    cells = list(cells)
    ids = [c.cell_id for c in cells]
    with folder_lock(out_dir, "sweep"):
        cells_dir(out_dir).mkdir(parents=True, exist_ok=True)
        remove_stale_temps(cells_dir(out_dir))  # half-written files of a killed run (PID gone)
        run_cells(cells, out_dir, cell_fn, workers, backend, progress, ray_address)
        write_results(out_dir, csv=csv, ids=ids)
        return read_cells(out_dir, ids)


def run_cells(cells: Iterable[Cell], out_dir: str | Path, cell_fn: CellFn = run_cell,
              workers: int | None = None, backend: str = "local", progress: bool = True,
              ray_address: str | None = None) -> list[dict[str, Any]]:
    """The engine of ``run_sweep``: run the cells not yet stored, persist each; the rows of
    ``cells`` in their order.

    No table rebuild and no clean-up of other runs' temp files, so several processes may share
    one cell store (``tune`` trials do): a cell is content-addressed and written atomically, so
    two processes computing the same cell store the same complete file.
    """
    cells = list(cells)
    ids = [c.cell_id for c in cells]
    if len(set(ids)) != len(ids):
        raise SweepError("the sweep lists the same cell twice")
    done = finished_ids(out_dir)
    todo = [c for c in cells if c.cell_id not in done]
    cells_dir(out_dir).mkdir(parents=True, exist_ok=True)
    bar = _bar(len(cells), len(cells) - len(todo), progress)
    made_scratch = not has_scratch()
    try:
        if backend == "ray":
            _run_ray(todo, out_dir, cell_fn, workers, ray_address, bar)
        elif backend == "local":
            if todo:
                scratch_dir()  # the root is made here, so forked workers share it
            _run_local(todo, out_dir, cell_fn, workers, bar)
        else:
            raise SweepError(f"--backend {backend!r}: expected local or ray")
    finally:
        if bar is not None:
            bar.close()
        if made_scratch:  # also after an error: no scratch folder left behind
            drop_scratch()
    return [read_cell(out_dir, i) for i in ids]


def _bar(total: int, initial: int, progress: bool):
    if not progress:
        return None

    return tqdm(total=total, initial=initial, unit="cell", desc="sweep", dynamic_ncols=True,
                mininterval=0.5)


def _run_local(todo: list[Cell], out_dir, cell_fn: CellFn, workers: int | None, bar) -> None:
    n = workers or os.cpu_count() or 1
    if n <= 1 or len(todo) <= 1:
        for c in todo:
            write_cell(out_dir, execute_cell(cell_fn, c))
            if bar is not None:
                bar.update(1)
        return

    clips = tuple(dict.fromkeys((c.clip, c.read) for c in todo))
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=min(n, len(todo)), mp_context=ctx,
                             initializer=_init_worker,
                             initargs=(clips, cell_fn is run_cell, os.getpid())) as pool:
        pending = {pool.submit(execute_cell, cell_fn, c) for c in todo}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                write_cell(out_dir, f.result())
                if bar is not None:
                    bar.update(1)


def _ray_init(ray, workers: int | None, address: str | None) -> tuple[bool, str | None]:
    """Connect to ``address`` or start a private local instance.

    Returns (whether this call initialised Ray, the local instance's temp dir or None).

    The local instance gets ``workers`` CPUs (None: all cores), no dashboard, worker output kept
    out of the sweep's console, a small object store (rows are a few kB) and its own temp dir
    under /tmp (Ray's unix sockets must fit in 107 bytes, so not under a deep OUT), removed
    at shutdown.
    """
    if ray.is_initialized():  # the caller's instance or cluster: use it as it is
        return False, None
    if address:
        ray.init(address=address, log_to_driver=False, logging_level="WARNING")
        return True, None
    temp = tempfile.mkdtemp(prefix="avatar-ray-", dir="/tmp" if os.path.isdir("/tmp") else None)
    ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, include_dashboard=False,
             log_to_driver=False, object_store_memory=RAY_OBJECT_STORE_BYTES,
             logging_level="WARNING", _temp_dir=temp)
    return True, temp


RAY_OBJECT_STORE_BYTES = 128 * 1024 * 1024  # rows are small; Ray's default is 30% of RAM


def _import_ray():
    try:
        import ray
    except ImportError as e:
        raise SweepError("--backend ray: ray is not installed (pip install 'avatar-adapt[ray]')"
                         ) from e
    return ray


@contextlib.contextmanager
def ray_session(workers: int | None = None, address: str | None = None) -> Iterator[None]:
    """Ray up for the block: the caller's instance, the cluster at ``address`` (or
    ``RAY_ADDRESS``), or a private local instance with ``workers`` CPUs, shut down after.

    Sweeps inside the block reuse it instead of starting one each (``tune`` runs one sweep per
    trial).
    """
    ray = _import_ray()
    address = address or os.environ.get("RAY_ADDRESS") or None
    started, temp = _ray_init(ray, workers, address)
    try:
        yield
    finally:
        if started:
            ray.shutdown()
        if temp is not None:
            shutil.rmtree(temp, ignore_errors=True)


def _run_ray(todo: list[Cell], out_dir, cell_fn: CellFn, workers: int | None,
             address: str | None, bar) -> None:
    """The cells as Ray tasks; each row is persisted as soon as ``ray.wait`` reports it."""
    ray = _import_ray()
    if not todo:
        return
    with ray_session(workers, address):
        task = ray.remote(num_cpus=1)(execute_cell)
        fn_ref = ray.put(cell_fn)  # shipped once, not once per cell
        cell_of = {task.remote(fn_ref, c): c for c in todo}
        pending = list(cell_of)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            if pending:  # collect whatever else finished meanwhile, without blocking
                more, pending = ray.wait(pending, num_returns=len(pending), timeout=0)
                ready += more
            for ref in ready:
                try:
                    row = ray.get(ref)
                except ray.exceptions.RayError as e:
                    for r in pending:
                        ray.cancel(r, force=True)
                    c = cell_of[ref]
                    raise SweepError(f"--backend ray: cell {c.cell_id} (size={c.size} "
                                     f"yaw={c.yaw_deg} {c.method} {c.clip}) lost in Ray: "
                                     f"{type(e).__name__}; finished cells are stored, rerun "
                                     f"to resume") from e
                write_cell(out_dir, row)
                if bar is not None:
                    bar.update(1)
