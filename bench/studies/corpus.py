"""A whole folder of real clips through the pipeline: one metrics row per clip x method.

Every ``*.bvh`` and every ``*.amc`` (with its subject's ASF beside it, ``16_11.amc`` -> ``16.asf``)
of a folder is loaded by :func:`bench.pipeline.load_clip` (T-pose dropped, grounded, sanity
anomalies attached) and adapted by :func:`bench.pipeline.adapt_clip` with each method, so a number
in the corpus table is the number ``avatar-bench adapt`` writes for the same clip and pair.

Which pair a clip runs in (``fit``):

- ``never``: the given pair, the clip moved rigidly into its local room by
  :func:`bench.pipeline.place_clip` when it does not fit as captured;
- ``auto``: clips whose fitted scene (:func:`bench.spaces.fit_scene.fit_scene`) has a sustained seat or
  raised-foot contact on furniture run in that fitted pair (a sit needs a seat under it); the
  others as ``never``;
- ``always``: every clip in its fitted pair.

A fit that raises falls back to the given pair (the row's ``notes`` say so). A clip or method that
fails gives rows with ``status = "error"`` and the one-line error, and the run goes on.

Resumable: each finished clip is stored as ``OUT/clips/<clip>.json`` (temp file + ``os.replace``)
with a key of its settings, reading options, content hash and the project version (as a sweep
cell id); a rerun with the same settings skips it. The tables
``OUT/corpus.csv``, ``OUT/corpus.json`` and ``OUT/corpus.md`` are rebuilt from those files, rows
sorted by clip name then method order.
"""

from __future__ import annotations

import atexit
import csv
import dataclasses
import functools
import hashlib
import json
import math
import multiprocessing as mp
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from adapter.motion.roles import roles_for
from bench.clips.load import ReadOptions
from bench.errors import BenchError
from bench.evaluation.tables import KEY_METRICS
from bench.io import OutputDir, remove_stale_temps, write_json
from bench.locks import folder_lock
from bench.methods import DEFAULT_METHODS, parse_method_list
from bench.pipeline import LoadedClip, adapt_clip, load_clip, load_pair_arg, place_clip
from bench.spaces.fit_scene import fit_scene, write_pair
from bench.studies.compare import format_method_summary, method_summary
from bench.studies.sweep import versions
from bench.studies.sweep_folder import clip_digest
from mjcf_scenes.loader import load_pair, pair_dir

FIT_MODES = ("auto", "always", "never")
STATUS_OK = "ok"
STATUS_ERROR = "error"
#: contact kinds of bench.spaces.fit_scene that need furniture under them (--fit auto)
FIT_CONTACT_KINDS = ("seat", "foot")
FLAVOURS = {"cmu_daz": "Daz BVH", "cmu_motionbuilder": "MotionBuilder BVH",
            "cmu_asf": "ASF-AMC"}
FRONT_COLUMNS = ("clip", "method", "status", "error", "flavour", "frames", "fps", "pair",
                 "placement", "anomalies", "adapter_ms_median", "adapter_ms_p99")
#: (metric, header, format, scale) of the compact markdown table
MD_METRICS = (
    ("locomotion_collision_frames", "loco. collisions (frames)", "{:.0f}", 1.0),
    ("penetration_furniture_max_m", "furniture pen. max (cm)", "{:.1f}", 100.0),
    ("skate_ratio", "skate ratio", "{:.2f}", 1.0),
    ("contact_recall", "contact recall", "{:.2f}", 1.0),
)


class CorpusError(BenchError):
    """A corpus folder or result folder is unusable."""


@dataclass(frozen=True)
class ClipJob:
    """One clip of the corpus and the settings it runs with (picklable for the process pool)."""

    path: str
    pair: str  # a pair folder or a shipped pair name
    methods: tuple[str, ...] = DEFAULT_METHODS
    fit: str = "auto"
    out: str = ""  # corpus output folder (fitted pairs go to OUT/pairs/<clip>/)
    read: tuple[tuple[str, Any], ...] = ()  # --unit/--up/--height/--roles: ReadOptions.key()

    @property
    def name(self) -> str:
        return Path(self.path).stem

    def key(self) -> str:
        """Hash of everything the clip's rows depend on, like a sweep cell id: the content of
        the motion file (and of its ASF and labels: sweep_folder.clip_digest), the settings,
        the reading options and the project version (a new version recomputes)."""
        h = hashlib.sha256(clip_digest(self.path).encode())
        settings = [self.pair, list(self.methods), self.fit, versions()["version_package"]]
        if self.read:  # only when given, so keys of runs without reading flags stay as they are
            settings.append([list(p) for p in self.read])
        h.update(json.dumps(settings).encode())
        return h.hexdigest()


def find_clips(data: str | os.PathLike) -> list[Path]:
    """The motion files of a folder, sorted by name: ``*.bvh`` and ``*.amc`` (skeletons, READMEs
    and other files are skipped)."""
    d = Path(data)
    if not d.is_dir():
        raise CorpusError(f"{d}: not a folder of clips")
    clips = sorted(p for p in d.iterdir()
                   if p.is_file() and p.suffix.lower() in (".bvh", ".amc"))
    if not clips:
        raise CorpusError(f"{d}: no .bvh or .amc clips in it")
    return clips


def compact_anomaly(text: str) -> str:
    """``"flip LeftFoot frames 38-92 local rotation ..."`` -> ``"flip LeftFoot 38-92"``."""
    t = text.split()
    if len(t) >= 4 and t[2] == "frames":
        return f"{t[0]} {t[1]} {t[3]}"
    return " ".join(t)


def _flavour(path: Path, skeleton=None) -> str:
    if path.suffix.lower() == ".amc":
        return "ASF-AMC"
    if skeleton is None:
        return "BVH"
    try:
        preset = roles_for(skeleton).preset
    except Exception:  # noqa: BLE001 - an unknown skeleton is still a BVH
        return "BVH"
    return FLAVOURS.get(preset, f"BVH ({preset})")


def _placement(notes: dict[str, Any]) -> str:
    pl = notes.get("placement")
    if not pl:
        return "none"
    if not pl.get("moved", True):  # checked and kept where it was captured
        return "as captured"
    sx, sy = pl["shift_m"][:2]
    return f"yaw {pl['yaw_deg']:+.0f} deg, shift ({sx:+.2f}, {sy:+.2f}) m"


def _one_line(e: BaseException) -> str:
    msg = " ".join(str(e).split())
    return f"{type(e).__name__}: {msg}" if msg else type(e).__name__


_PAIRS: dict[str, Any] = {}


def _given_pair(arg: str):
    """The --pair scene pair, loaded once per process."""

    if arg not in _PAIRS:
        _PAIRS[arg] = load_pair_arg(arg)
    return _PAIRS[arg]


def _fitted(job: ClipJob, clip) -> tuple[Any, Any, list[str]] | None:
    """(pair, clip, notes) of the clip's fitted scene, or None when ``fit`` does not ask for one.

    The pair folder is OUT/pairs/<clip>/ (local.xml, remote.xml, user.bvh, user.labels.csv)."""
    out = Path(job.out) if job.out else Path(_scratch())
    return fitted_pair(clip, out / "pairs" / job.name, job.fit)


@functools.lru_cache(maxsize=1)
def _scratch() -> str:
    """A temporary folder for fitted pairs of jobs without an output folder, removed at exit."""
    d = tempfile.mkdtemp(prefix=f"avatar-corpus-{os.getpid()}-")
    atexit.register(shutil.rmtree, d, True)
    return d


def fitted_pair(clip: LoadedClip, folder: str | os.PathLike, fit: str = "auto"
                ) -> tuple[Any, LoadedClip, list[str]] | None:
    """(pair, clip, notes) of ``clip`` in the scene fitted under its contacts, written to
    ``folder`` (local.xml, remote.xml, user.bvh, user.labels.csv), or None when ``fit`` does not
    ask for one: "never", or "auto" and the clip has no seat or raised-foot contact on
    furniture (``FIT_CONTACT_KINDS``; a sit needs a seat under it)."""
    if fit == "never":
        return None
    res = fit_scene(clip.motion)
    kinds = sorted({c.kind for c in res.contacts if c.obj})
    if fit == "auto" and not set(kinds) & set(FIT_CONTACT_KINDS):
        return None
    d = Path(folder)
    write_pair(res, d / "local.xml")
    pair = load_pair(d)
    objs = ", ".join(f"{o.name} ({o.kind}, top {o.top_z:.2f} m)" for o in res.objects)
    notes = [f"fitted pair {d}: {objs}", *res.notes]
    fitted = LoadedClip(res.motion, res.labels(), clip.name,
                        dict(clip.notes, fit={"contacts": kinds, "objects": objs,
                                              "floor_shift_m": res.floor_shift}))
    return pair, fitted, notes


def run_clip(job: ClipJob) -> list[dict[str, Any]]:
    """All rows (one per method) of one clip; never raises: failures become error rows."""

    path = Path(job.path)
    base: dict[str, Any] = {"clip": job.name, "file": path.name, "flavour": _flavour(path),
                            "pair": "", "placement": "", "anomalies": "", "notes": ""}
    notes: list[str] = []
    try:
        clip = load_clip(path, options=ReadOptions.from_key(job.read) if job.read else None)
        roles = roles_for(clip.motion.skeleton)
        base["flavour"] = _flavour(path, clip.motion.skeleton)
        base["anomalies"] = "; ".join(compact_anomaly(a) for a in clip.notes.get("anomalies", []))
        fitted = None
        try:
            fitted = _fitted(job, clip)
        except Exception as e:  # noqa: BLE001 - a failing fit falls back to the given pair
            notes.append(f"fit-scene failed ({_one_line(e)}): fell back to the given pair")
        if fitted is None:
            given = _given_pair(job.pair)
            try:
                placed = place_clip(clip, given, "auto")
            except BenchError as e:
                if job.fit != "auto":
                    raise
                # --fit auto: a clip that has no place in the given room (a 90-degree turn in a
                # corridor) runs in its own fitted room rather than not at all
                fitted = _fitted(dataclasses.replace(job, fit="always"), clip)
                notes.append(f"no placement in {given.name} ({_one_line(e)}): fitted pair")
            else:
                pair, clip = given, placed
                base["pair"], base["placement"] = given.name, _placement(clip.notes)
        if fitted is not None:
            pair, clip, fit_notes = fitted
            notes += fit_notes
            base["pair"], base["placement"] = "fitted", "none"
            if any(n.startswith("no placement") for n in notes):
                base["pair"] = f"fitted (no room in {_given_pair(job.pair).name})"
        base["frames"], base["fps"] = len(clip.motion), float(clip.motion.fps)
    except Exception as e:  # noqa: BLE001 - a broken clip is an error row, the corpus goes on
        base["notes"] = "; ".join(notes)
        return [dict(base, method=m, status=STATUS_ERROR, error=_one_line(e))
                for m in job.methods]
    base["notes"] = "; ".join(notes)
    rows = []
    for m in job.methods:
        t0 = time.perf_counter()
        try:
            res = adapt_clip(pair, clip, method=m, roles=roles)
        except Exception as e:  # noqa: BLE001 - one failing method does not stop the others
            rows.append(dict(base, method=m, status=STATUS_ERROR, error=_one_line(e)))
            continue
        rows.append(dict(base, **metrics_row(res.metrics), method=m, status=STATUS_OK, error="",
                         seconds=time.perf_counter() - t0))
    return rows


def metrics_row(metrics: dict[str, Any]) -> dict[str, Any]:
    """The flat numbers of an adapt_clip metrics dict: timing, ``avatar_*`` and ``user_*``."""
    def num(v: Any) -> float | None:
        return None if v is None else float(v)

    row: dict[str, Any] = {"adapter_ms_median": num(metrics["adapter_ms_median"]),
                           "adapter_ms_p99": num(metrics["adapter_ms_p99"]),
                           "adapter_cpu_ms_median": num(metrics.get("adapter_cpu_ms_median")),
                           "adapter_cpu_ms_p99": num(metrics.get("adapter_cpu_ms_p99")),
                           "method_fault_frames": float(metrics.get("method_fault_frames", 0)),
                           "method_faults": "; ".join(metrics.get("method_faults", [])),
                           "pair_name": metrics.get("pair", "")}
    for side in ("avatar", "user"):
        for k, v in metrics[side].items():
            if v is None or (isinstance(v, int | float) and not isinstance(v, bool)):
                row[f"{side}_{k}"] = num(v)  # None: undefined, a null cell ("n/a")
    return row


# ---------------------------------------------------------------------------------- storage


def clips_dir(out: str | os.PathLike) -> Path:
    return Path(out) / "clips"


def _write_json_atomic(path: Path, data: Any) -> None:
    write_json(path, data, indent=1, sort_keys=True)


def stored_rows(out: str | os.PathLike, job: ClipJob) -> list[dict[str, Any]] | None:
    """The clip's stored rows if its file exists with the same key, else None."""
    p = clips_dir(out) / f"{job.name}.json"
    if not p.exists():
        return None
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError:
        return None
    return data["rows"] if data.get("key") == job.key() else None


# ---------------------------------------------------------------------------------- runner


def resolve_pair(pair: str | os.PathLike) -> str:
    """Absolute folder of ``pair`` (a folder with local.xml, else a shipped pair name), checked
    to load, so a bad --pair fails once instead of giving an error row per clip. A folder that
    merely shares a shipped pair's name (e.g. an output folder called ``corridor``) is ignored."""

    p = Path(pair)
    if not (p / "local.xml").exists():
        try:
            p = Path(pair_dir(str(pair)))
        except Exception as e:  # noqa: BLE001 - unknown name: one line naming it
            raise CorpusError(f"--pair {pair}: neither a folder with local.xml nor a shipped "
                              f"pair name ({_one_line(e)})") from None
    load_pair(p)  # SceneError (one line, names the file) if it does not load
    return str(p.resolve())


def run_corpus(data: str | os.PathLike, pair: str, out: str | os.PathLike,
               methods: Sequence[str] = DEFAULT_METHODS, fit: str = "auto",
               workers: int | None = None,
               progress: bool = True, clips: Sequence[str | os.PathLike] | None = None,
               clip_fn: Callable[[ClipJob], list[dict[str, Any]]] = run_clip,
               force: bool = False, read: ReadOptions | None = None) -> list[dict[str, Any]]:
    """Run every clip of ``data`` (or the given ``clips``) not yet stored in ``out``; write the
    tables; return all rows in table order. ``workers`` defaults to all cores; 1 = in process.
    ``read``: how the clips are read (``--unit/--up/--height/--roles``; None = detected).

    ``out`` is claimed for ``corpus`` (bench.io.OutputDir: a non-empty folder that is not an
    earlier corpus is refused unless ``force``) and locked while the run lasts (a second corpus
    into it refuses, naming this one's PID)."""
    methods = parse_method_list(methods)  # MethodError (one line) for a name that is no method
    if fit not in FIT_MODES:
        raise CorpusError(f"--fit {fit}: expected one of {', '.join(FIT_MODES)}")
    paths = [Path(c) for c in clips] if clips is not None else find_clips(data)
    names = [p.stem for p in paths]
    if len(set(names)) != len(names):
        raise CorpusError(f"{data}: two clips share a name (e.g. a .bvh and an .amc)")
    pair_arg = resolve_pair(pair)
    od = OutputDir.claim(out, "corpus", force)
    with folder_lock(od.root, "corpus"):
        od.subdir("clips")
        return _run_corpus(paths, pair_arg, od, methods, fit, workers, progress, clip_fn,
                           read.key() if read is not None else ())


def _run_corpus(paths: list[Path], pair_arg: str, od: OutputDir, methods: tuple[str, ...],
                fit: str, workers: int | None, progress: bool,
                clip_fn: Callable[[ClipJob], list[dict[str, Any]]],
                read: tuple = ()) -> list[dict[str, Any]]:
    out = od.root
    jobs = [ClipJob(str(p.resolve()), pair_arg, methods, fit, str(out.resolve()), read)
            for p in paths]
    remove_stale_temps(clips_dir(out))  # half-written files of a killed run (its PID is gone)
    results: dict[str, list[dict[str, Any]]] = {}
    todo = []
    for j in jobs:
        rows = stored_rows(out, j)
        if rows is None:
            todo.append(j)
        else:
            results[j.name] = rows
    bar = None
    if progress:

        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit="clip", desc="corpus",
                   dynamic_ncols=True, mininterval=0.5)

    def done(job: ClipJob, rows: list[dict[str, Any]]) -> None:
        results[job.name] = rows
        _write_json_atomic(clips_dir(out) / f"{job.name}.json", {"key": job.key(), "rows": rows})
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(job.name)

    try:
        n = workers or os.cpu_count() or 1
        if n <= 1 or len(todo) <= 1:
            for j in todo:
                done(j, clip_fn(j))
        else:
            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            # biggest files first: the long clips do not end up alone at the end
            todo.sort(key=lambda j: -Path(j.path).stat().st_size)
            with ProcessPoolExecutor(max_workers=min(n, len(todo)), mp_context=ctx) as pool:
                pending = {pool.submit(clip_fn, j): j for j in todo}
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        done(pending.pop(f), f.result())
    finally:
        if bar is not None:
            bar.close()
    rows = [r for j in jobs for r in sorted(results[j.name],
                                            key=lambda r: methods.index(r["method"]))]
    write_tables(rows, od, methods)
    return rows


# ---------------------------------------------------------------------------------- tables


def columns(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Table columns: the front ones, the KEY_METRICS (avatar, user), then the rest sorted."""
    seen: list[str] = []
    for r in rows:
        seen.extend(k for k in r if k not in seen)
    key = [f"{side}_{k}" for k, _, _ in KEY_METRICS for side in ("avatar", "user")]
    front = [c for c in (*FRONT_COLUMNS, *key) if c in seen or c in FRONT_COLUMNS]
    return front + sorted(c for c in seen if c not in front)


def write_tables(rows: Sequence[dict[str, Any]], out: str | os.PathLike | OutputDir,
                 methods: Sequence[str] = DEFAULT_METHODS) -> tuple[Path, Path, Path]:
    """OUT/corpus.csv, OUT/corpus.json and OUT/corpus.md (the per-clip table, then the per-method
    summary of bench.studies.compare) from ``rows`` (atomic writes, bench.io)."""
    od = out if isinstance(out, OutputDir) else OutputDir.claim(out, "corpus")
    cols = columns(rows)
    with od.atomic("corpus.csv") as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_cell(r.get(c)) for c in cols])
    od.write_json("corpus.json", {"columns": cols, "rows": list(rows)}, indent=1,
                  sort_keys=True)
    md = (format_markdown(rows, methods) + "\n\nPer method over the clips (bench.studies.compare):"
          "\n\n" + format_method_summary(method_summary(rows, methods)))
    od.write_text("corpus.md", md + "\n")
    return od.root / "corpus.csv", od.root / "corpus.json", od.root / "corpus.md"


def _csv_cell(v: Any) -> Any:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return "n/a" if math.isnan(v) else f"{v:.6g}"
    return v


def _fmt(v: Any, fmt: str, scale: float) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"  # undefined (no contacts, no steps): never a perfect score
    return fmt.format(v * scale)


def format_markdown(rows: Sequence[dict[str, Any]],
                    methods: Sequence[str] = DEFAULT_METHODS) -> str:
    """One compact table, a row per clip: for each metric ``user · tps / affine / naive``
    (the user's reference in the local room, then each method's avatar), the pair, anomalies."""
    by_clip: dict[str, dict[str, dict[str, Any]]] = {}
    for r in rows:
        by_clip.setdefault(r["clip"], {})[r["method"]] = r
    head = ["clip", "flavour", "frames", "pair (placement)",
            *(f"{h}: user · {' / '.join(methods)}" for _, h, _, _ in MD_METRICS),
            "CPU ms/frame median", "anomalies / errors"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for clip, per in by_clip.items():
        any_row = next(iter(per.values()))
        ok = [per[m] for m in methods if m in per and per[m]["status"] == STATUS_OK]
        first = ok[0] if ok else any_row
        frames = (f"{first['frames']} @ {first['fps']:g}" if first.get("frames") else "-")
        pl = first.get("placement") or ""
        where = first.get("pair") or "-"
        if pl and pl != "none":
            where += f" ({pl})"
        cells = [clip, first.get("flavour", ""), frames, where]
        for key, _, fmt, scale in MD_METRICS:
            user = _fmt(first.get(f"user_{key}"), fmt, scale) if ok else "-"
            av = [_fmt(per[m].get(f"avatar_{key}"), fmt, scale) if m in per else "-"
                  for m in methods]
            cells.append(f"{user} · {' / '.join(av)}")
        # the method's CPU time per frame: the steady cost, whatever else the machine runs
        # (the wall-clock medians are in corpus.csv/json: adapter_ms_median)
        cells.append(" / ".join(_fmt(per[m].get("adapter_cpu_ms_median"), "{:.2f}", 1.0)
                                if m in per else "-" for m in methods))
        errs = sorted({f"{m}: {per[m]['error']}" if len(per) > 1 and len(
            {p['error'] for p in per.values()}) > 1 else per[m]["error"]
            for m in methods if m in per and per[m]["status"] != STATUS_OK})
        notes = [first.get("anomalies", "")] + [f"**error** {e}" for e in errs]
        cells.append("; ".join(n for n in notes if n) or "-")
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    return "\n".join(lines)
