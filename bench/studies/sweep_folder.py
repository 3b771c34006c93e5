"""A sweep folder and what keeps it and its processes safe: the cell store (one atomic JSON file
per cell, the results table rebuilt from them), the grid record (one grid per folder), the
motion files' content hashes (cell ids), workers that die with the sweep, and scratch folders
that never outlive it (bench.studies.sweep runs the cells)."""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import json
import os
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.csv as pcsv
import pyarrow.parquet as pq

from bench.errors import BenchError
from bench.io import atomic_path, check_text, pid_alive, write_json

SCRATCH_PREFIX = "avatar-sweep-"
AXES = ("clip", "pair", "size", "yaw_deg", "object", "method")


class SweepError(BenchError):
    """A sweep specification or result folder is unusable."""


def clip_digest(clip: str) -> str:
    """16-hex SHA-256 of what a clip's cells read: the motion file, the ASF of an AMC (beside
    it, as bench.pipeline.load_clip finds it) and a ``.labels.csv`` beside it; "" for default."""
    if clip == "default":
        return ""
    p = Path(clip)
    h = hashlib.sha256()
    extra = [p.with_suffix(".labels.csv")]
    if p.suffix.lower() == ".amc":
        extra.append(p.parent / (p.stem.split("_")[0] + ".asf"))
    for f in (p, *extra):
        if f.is_file():
            h.update(f.name.encode() + b"\0")
            with open(f, "rb") as fh:
                for chunk in iter(lambda fh=fh: fh.read(1 << 20), b""):
                    h.update(chunk)
    return h.hexdigest()[:16]


_SCRATCH: dict[str, Path] = {}  # "root": this sweep's scratch folder (inherited by workers)


def scratch_dir() -> Path:
    """This process's scratch folder for variant pairs: a sub-folder per process of the sweep's
    scratch root (made by the sweep process, removed by it at exit)."""
    root = _SCRATCH.get("root")
    if root is None or not root.exists():
        root = _SCRATCH["root"] = _new_scratch_root()
    d = root / f"p{os.getpid()}"
    d.mkdir(exist_ok=True)
    return d


def _new_scratch_root() -> Path:
    """A scratch root ``/tmp/avatar-sweep-PID-*``, removed at exit; the roots of sweeps that are
    gone (SIGKILL leaves them) are removed first. Nothing else in the temp folder is touched."""
    tmp = Path(tempfile.gettempdir())
    for old in tmp.glob(f"{SCRATCH_PREFIX}*-*"):
        pid = old.name[len(SCRATCH_PREFIX):].split("-")[0]
        if pid.isdigit() and old.is_dir() and not pid_alive(int(pid)):
            shutil.rmtree(old, ignore_errors=True)
    root = Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{os.getpid()}-"))
    atexit.register(_remove_scratch, root, os.getpid())
    return root


def _remove_scratch(root: Path, owner: int) -> None:
    if os.getpid() == owner:  # not in forked workers, whose parent owns the folder
        shutil.rmtree(root, ignore_errors=True)


def has_scratch() -> bool:
    """Whether this process has (or inherited) a scratch root."""
    return "root" in _SCRATCH


def drop_scratch() -> None:
    """Remove this process's scratch root now (a sweep's ``finally``: also after errors)."""
    root = _SCRATCH.pop("root", None)
    if root is not None:
        shutil.rmtree(root, ignore_errors=True)


def die_with_parent(parent: int) -> None:
    """Make this (forked worker) process end when ``parent`` does: Linux ``PR_SET_PDEATHSIG``
    (SIGKILL on the parent's death, SIGKILL of the parent included), and a watchdog thread on
    the parent's PID for other systems; exits at once if the parent is already gone."""
    try:

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the watchdog below does it
        pass
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="die-with-parent").start()


def grid_dict(spec: Any) -> dict[str, Any]:
    """The grid a sweep spec (a dataclass) describes, as JSON values, without the clips'
    content hashes (a clip edited at the same path is the same grid: its cells get new ids,
    the old ones leave the table)."""
    return _grid(json.loads(json.dumps(asdict(spec))))


def _grid(d: dict[str, Any]) -> dict[str, Any]:
    """A recorded spec without what is not the grid: the clips' content hashes, and the reading
    options when none are given (folders of sweeps older than ``--unit`` still resume)."""
    d = {k: v for k, v in d.items() if k != "clip_hashes"}
    if not d.get("read"):
        d.pop("read", None)
    return d


SPEC_FILE = "sweep.json"
MSG_OTHER_SPEC = ("{out}: holds a sweep of another grid ({diff}); a sweep folder keeps one "
                  "grid: use a new --out")
MSG_BAD_SPEC_FILE = "{path}: unreadable sweep record ({reason}); use a new --out"


def check_spec(out: str | Path, spec: Any) -> None:
    """Refuse ``out`` when its sweep.json records another grid (the cells of two grids would
    mix in one folder); a folder without sweep.json is new."""
    path = Path(out) / SPEC_FILE
    if not path.exists():
        return
    try:
        old = _grid(json.loads(path.read_bytes().decode("utf-8"))["spec"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        raise SweepError(MSG_BAD_SPEC_FILE.format(path=path, reason=type(e).__name__)
                         ) from None
    new = grid_dict(spec)
    if old != new:
        diff = [f"{k} {json.dumps(old.get(k))} here, {json.dumps(new.get(k))} asked"
                for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
        raise SweepError(MSG_OTHER_SPEC.format(out=out, diff="; ".join(diff)))


def write_spec(out: str | Path, spec: Any, version: str) -> Path:
    """OUT/sweep.json: the spec (with the clips' content hashes), written atomically."""
    return write_json(Path(out) / SPEC_FILE, {"spec": json.loads(json.dumps(asdict(spec))),
                                             "n_cells": spec.n_cells(), "version": version},
                      indent=2)


# ------------------------------------------------------------------------------ cell store


def cells_dir(out_dir: str | Path) -> Path:
    return Path(out_dir) / "cells"


def finished_ids(out_dir: str | Path) -> set[str]:
    """Ids of the cells already stored (complete files only; temp files are ignored)."""
    d = cells_dir(out_dir)
    return {p.stem for p in _cell_files(d)} if d.exists() else set()


def _cell_files(d: Path) -> list[Path]:
    """The complete cell files of a cells folder (hidden names are temporary files)."""
    return sorted(p for p in d.glob("*.json") if not p.name.startswith("."))


def write_cell(out_dir: str | Path, row: dict[str, Any]) -> Path:
    """Persist one row atomically (bench.io: temp file in the same folder, fsync, rename)."""
    d = cells_dir(out_dir)
    final = d / f"{row['cell_id']}.json"
    with atomic_path(final) as tmp:
        tmp.write_text(json.dumps(row, sort_keys=True, allow_nan=True))
    return final


def read_cells(out_dir: str | Path, ids: Iterable[str] | None = None) -> list[dict[str, Any]]:
    """The stored rows (of the cells ``ids`` only, if given), in a deterministic order (axes,
    then parameters)."""
    rows = []
    paths = _cell_files(cells_dir(out_dir))
    if ids is not None:
        keep = set(ids)
        paths = [p for p in paths if p.stem in keep]
    for p in paths:
        try:
            rows.append(json.loads(p.read_text()))
        except json.JSONDecodeError as e:
            raise SweepError(f"{p}: corrupt cell file ({e.msg}); delete it to rerun") from e
    return sorted(rows, key=_sort_key)


def _sort_key(row: dict[str, Any]) -> tuple:
    params = json.dumps({k: row[k] for k in sorted(row) if k.startswith("param_")}, sort_keys=True)
    cp = row.get("cp_count")
    return (row.get("clip", ""), row.get("method", ""), params, row.get("object", ""),
            row.get("pair", ""), -1.0 if cp is None else float(cp), float(row.get("size", 0.0)),
            float(row.get("yaw_deg", 0.0)))


def write_results(out_dir: str | Path, csv: bool = False, ids: Iterable[str] | None = None
                  ) -> Path:
    """Rebuild OUT/results.parquet (and .csv) from the cell files (of ``ids`` only, if given:
    a sweep's table holds its own cells); returns the parquet path."""

    rows = read_cells(out_dir, ids)
    cols: list[str] = []
    for r in rows:
        cols.extend(k for k in r if k not in cols)
    front = [c for c in (*AXES, "status", "message") if c in cols]
    cols = front + sorted(c for c in cols if c not in front)
    data = {c: [r.get(c) for r in rows] for c in cols}
    arrays = {}
    for c, vals in data.items():
        kinds = {type(v) for v in vals if v is not None}
        if kinds and kinds <= {float, int} and bool not in kinds:
            arrays[c] = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        elif kinds == {bool}:
            arrays[c] = pa.array(vals, pa.bool_())
        else:
            arrays[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    table = pa.table(arrays) if arrays else pa.table({"cell_id": pa.array([], pa.string())})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    final = out / "results.parquet"
    with atomic_path(final) as tmp:
        pq.write_table(table, tmp)
    if csv:

        with atomic_path(out / "results.csv") as tmp:
            pcsv.write_csv(table, tmp)
    return final


MSG_RESULTS_DIR = ("{path}: is a folder without results.parquet; expected a sweep's results "
                   "file or its --out folder")


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a results.parquet (or results.csv) as dicts; a sweep's ``--out`` folder reads
    its results.parquet. A CSV must be UTF-8 text (one line naming the line otherwise)."""
    p = Path(path)
    if not p.exists():
        raise SweepError(f"{p}: results file not found")
    if p.is_dir():
        if not (p / "results.parquet").is_file():
            raise SweepError(MSG_RESULTS_DIR.format(path=p))
        p = p / "results.parquet"
    if p.suffix == ".csv":
        check_text(p, "results CSV file")
        return pcsv.read_csv(p).to_pylist()

    try:
        return pq.read_table(p).to_pylist()
    except Exception as e:  # noqa: BLE001 - pyarrow raises several types
        raise SweepError(f"{p}: not a readable parquet file ({e})") from e


def read_cell(out_dir: str | Path, cell_id: str) -> dict[str, Any]:
    """The stored row of one cell."""
    p = cells_dir(out_dir) / f"{cell_id}.json"
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise SweepError(f"{p}: corrupt cell file ({e.msg}); delete it to rerun") from e
    except OSError as e:
        raise SweepError(f"{p}: cannot read cell file ({e.strerror})") from e
