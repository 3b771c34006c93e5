"""One Probe per (scene, skeleton) per process: compiling the MuJoCo model costs ~10 ms, measuring a
clip reuses it. Keys are content hashes of the scene's MJCF and the skeleton, so an edited scene at
the same path gets a new probe."""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from adapter.motion.roles import Roles
from adapter.motion.skeleton import Motion, Skeleton
from bench.probe.probe import Probe

_PROBES: OrderedDict[tuple[str, str], Probe] = OrderedDict()
_PROBE_CACHE_SIZE = 16


def _skeleton_key(skel: Skeleton) -> str:
    h = hashlib.sha1(("|".join(skel.names)).encode())
    h.update(np.ascontiguousarray(skel.offsets).tobytes())
    h.update(np.ascontiguousarray(skel.parents).tobytes())
    return h.hexdigest()


def _scene_key(scene: Any) -> str:
    """Hash of the scene's MJCF text (a Scene's ``xml``, a file's content, or the text itself),
    so a file rewritten in place (sweep variants) never reuses a stale probe."""
    xml = getattr(scene, "xml", None)
    if isinstance(xml, str):
        text = str(getattr(scene, "path", "")) + xml
    elif isinstance(scene, (str, Path)) and not str(scene).lstrip().startswith("<") \
            and Path(scene).is_file():
        text = str(Path(scene).resolve()) + Path(scene).read_text()
    else:
        text = str(scene)
    return hashlib.sha1(text.encode()).hexdigest()


def motion_key(motion: Motion) -> str:
    """Hash of a motion's content (skeleton, rate, root positions and rotations): the key of
    what is measured once per clip and reused (bench.evaluation.evaluate's user side)."""
    h = hashlib.sha1(_skeleton_key(motion.skeleton).encode())
    h.update(repr(float(motion.fps)).encode())
    h.update(np.ascontiguousarray(motion.root_pos, dtype=float).tobytes())
    h.update(np.ascontiguousarray(motion.rotations, dtype=float).tobytes())
    return h.hexdigest()


def scene_key(scene: Any) -> str:
    """Content hash of a scene (its MJCF text and path), as the probe cache keys it."""
    return _scene_key(scene)


def probe_for(scene: Any, skeleton: Skeleton, roles: Roles) -> Probe:
    """A Probe for (scene, skeleton), cached per process: compiling the model costs ~10 ms."""
    key = (_scene_key(scene), _skeleton_key(skeleton))
    p = _PROBES.get(key)
    if p is None:
        p = Probe(scene, skeleton, roles)
        _PROBES[key] = p
        while len(_PROBES) > _PROBE_CACHE_SIZE:
            _PROBES.popitem(last=False)
    else:
        _PROBES.move_to_end(key)
    return p


