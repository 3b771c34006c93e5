"""A sweep cell's work, with what every cell of a clip shares computed once per worker process.

A cell of ``bench.studies.sweep`` is one remote variant of the pair's local room, adapted and
measured. Most of what it computes does not depend on the variant: the clip (loaded, grounded,
placed), the local scene (its MJCF text, compiled model and distance tables), the user's probe in
the local room and the user's metrics, the compiled numba kernels. :func:`run_cell` keeps those
per process, keyed by content (the local scene's file content, the motion's frames): the first
cell of a clip in a worker computes them, the others reuse them. Only the remote variant, the
adapter's run and the avatar's probe are per cell. The rows are the same numbers as
:func:`reference_cell`'s, which rebuilds everything for every cell (tests compare the two).

Variant scenes are written to the sweep's scratch folder without ``fsync`` (scratch is removed
at the end of the sweep; a crash loses nothing there that a rerun does not rebuild).
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from adapter.config import AdapterConfig
from bench import pipeline
from bench.clips.load import ReadOptions
from bench.pipeline import adapt_clip
from bench.spaces.variants import VariantSpec, local_xml, variant_xml, write_pair
from bench.studies.sweep_folder import SweepError, scratch_dir
from mjcf_scenes.loader import check_pair, load_pair, load_scene
from mjcf_scenes.scene import Scene, SpacePair

__all__ = ["build_pair", "cell_pair", "flatten_metrics", "load_clip", "reference_cell", "run_cell",
           "variant_spec"]

_LOCAL_CACHE_SIZE = 8  # local sides per process (one per cp count of a Fig. 14 sweep)
_LOCALS: OrderedDict[tuple, tuple[Path, Scene]] = OrderedDict()


@functools.lru_cache(maxsize=8)
def load_clip(clip: str, read: tuple[tuple[str, Any], ...] = ()) -> pipeline.LoadedClip:
    """The clip as ``bench.pipeline.LoadedClip`` (grounded, rest frame dropped), once per process.

    ``default`` is the embedded generated clip (bench.motion_gen.generator) with its labels; a
    motion file with ``CLIP.labels.csv`` beside it loads those labels too
    (bench.pipeline.load_clip). ``read``: the reading flags (``--unit/--up/--height/--roles``
    as ``ReadOptions.key()``; none = detected from the skeleton).
    """
    if clip == "default":
        return pipeline.default_clip()[0]
    if not Path(clip).exists():
        raise SweepError(f"--motion {clip}: file not found")
    return pipeline.load_clip(clip, options=ReadOptions.from_key(read) if read else None)


def variant_spec(cell: Any) -> VariantSpec:
    """The remote variant of a cell (bench.spaces.variants)."""
    return VariantSpec(size=cell.size, yaw_deg=cell.yaw_deg, object=cell.object,
                       cp_count=cell.cp_count, seat_raise_m=cell.seat_raise_m)


def _pair_name(cell: Any) -> str:
    # the variant's folder is named after the source pair, so results carry its name (pair_name)
    return Path(cell.pair).resolve().name or "pair"


def build_pair(cell: Any) -> SpacePair:
    """The SpacePair of a cell, built from scratch: local.xml and the variant as remote.xml
    written (atomically) to a scratch pair folder and both loaded (the reference path)."""
    d = write_pair(Path(cell.pair) / "local.xml", scratch_dir() / _pair_name(cell),
                   variant_spec(cell))
    return load_pair(d)


def _local_side(cell: Any, spec: VariantSpec) -> tuple[Path, Scene]:
    """(scratch pair folder, loaded local scene) of the cell's local side, once per process
    per content: the local.xml bytes, and the object and cp count when control points are
    subset (the only parts of a spec the local side depends on)."""
    src = Path(cell.pair) / "local.xml"
    digest = hashlib.sha256(src.read_bytes()).hexdigest()[:16]
    sub = (spec.object, spec.cp_count) if spec.cp_count is not None else (None, None)
    key = (str(src.resolve()), digest, *sub)
    hit = _LOCALS.get(key)
    if hit is not None and (hit[0] / "local.xml").is_file():
        _LOCALS.move_to_end(key)
        return hit
    tag = hashlib.sha256(repr(key).encode()).hexdigest()[:12]
    d = scratch_dir() / tag / _pair_name(cell)
    d.mkdir(parents=True, exist_ok=True)
    (d / "local.xml").write_text(local_xml(src, spec))
    hit = _LOCALS[key] = (d, load_scene(d / "local.xml"))
    while len(_LOCALS) > _LOCAL_CACHE_SIZE:
        _LOCALS.popitem(last=False)
    return hit


def cell_pair(cell: Any) -> SpacePair:
    """The SpacePair of a cell with its local side reused (:func:`_local_side`): only the
    variant is made, written beside the local.xml and loaded; validated as load_pair does."""
    spec = variant_spec(cell)
    remote = variant_xml(Path(cell.pair) / "local.xml", spec)  # VariantError before any file
    d, local = _local_side(cell, spec)
    (d / "remote.xml").write_text(remote)
    return check_pair(d, local, load_scene(d / "remote.xml"))


def _config(cell: Any) -> AdapterConfig | None:
    return AdapterConfig().replace(**dict(cell.params)) if cell.params else None


def run_cell(cell: Any) -> dict[str, Any]:
    """Production cell: variant -> adapt_clip in memory -> flat metrics row, reusing the
    clip, the local side and the user's probe and metrics across the cells of a process."""
    clip = load_clip(cell.clip, getattr(cell, "read", ()))
    result = adapt_clip(cell_pair(cell), clip, method=cell.method, config=_config(cell),
                        reuse_user=True)
    return flatten_metrics(result.metrics)


def reference_cell(cell: Any) -> dict[str, Any]:
    """The same row as :func:`run_cell`, everything rebuilt for this cell alone (the clip read
    anew, both scenes written and loaded, the user probed again): what the fast path must
    equal, apart from timing columns."""
    load_clip.cache_clear()
    clip = load_clip(cell.clip, getattr(cell, "read", ()))
    result = adapt_clip(build_pair(cell), clip, method=cell.method, config=_config(cell))
    return flatten_metrics(result.metrics)


def flatten_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """metrics.json -> flat row: avatar block as-is, user block with ``user_``, scalars on top."""
    row: dict[str, Any] = {}
    for k, v in metrics.items():
        if k == "avatar":
            row.update(_flat(v, ""))
        elif k == "user":
            row.update(_flat(v, "user_"))
        elif isinstance(v, dict):
            row.update(_flat(v, f"{k}_"))
        elif k != "method":
            row[k] = _value(v)
    return row


def _flat(block: dict[str, Any], prefix: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in block.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}_"))
        else:
            out[f"{prefix}{k}"] = _value(v)
    return out


def _value(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, np.generic):
        return float(v) if not isinstance(v, np.bool_) else bool(v)
    if isinstance(v, np.ndarray):
        return json.dumps(v.tolist())
    if isinstance(v, list | tuple):
        return json.dumps(list(v))
    return str(v)
