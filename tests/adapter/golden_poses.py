"""Avatar poses saved from a known-good adapter, to check that speed-only changes keep the results.

Cases (``CASES``): the generated office interaction clip (sitting, touching the table, walking)
and the CMU walk 07_01 placed 0.45 m to the side in the office pair (a hand over the table's
edge), with the default configuration and with the branches a default run skips (temporal term,
the paper's effector orientation and arm/spine terms, absolute refinement). Each clip is adapted
in full; the file keeps every frame's root position and the rotations of every ``STRIDE``-th
frame (warm starts and the blend carry any difference to later frames).

Regenerate (only after a change that is *meant* to change the adapted poses, and say so in its
commit): ``PYTHONPATH=. python -m tests.adapter.golden_poses``; the commit of the code that made
the file is stored in it.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.motion.roles import roles_for
from adapter.motion.skeleton import Motion

GOLDEN = Path(__file__).with_name("data") / "golden_poses.npz"
STRIDE = 25  # frames between saved rotations
VARIANT = dict(temporal_weight=1e-4, keep_effector_orientation=False, keep_user_pose=False,
               refine_mode="absolute")
CASES = {"office": ("office", {}), "walk_07_01": ("07_01", {}),
         "walk_07_01_variant": ("07_01", VARIANT)}


def case_motion(clip: str, cmu_dir: Path):
    """(motion, pair) of a case's clip: the office default, or a CMU file placed in the office."""
    from bench.pipeline import default_clip, load_clip, place_clip

    office, pair = default_clip()
    if clip == "office":
        return office.motion, pair
    placed = place_clip(load_clip(cmu_dir / f"{clip}.bvh"), pair).motion
    return Motion(placed.skeleton, placed.fps, placed.root_pos + [0.0, 0.45, 0.0],
                  placed.rotations), pair


def adapt_case(name: str, cmu_dir: Path) -> tuple[Motion, Motion]:
    """(user motion, avatar motion) of case ``name``, adapted by the current code."""
    clip, overrides = CASES[name]
    motion, pair = case_motion(clip, cmu_dir)
    ad = Adapter(pair, motion.skeleton, roles_for(motion.skeleton), AdapterConfig(**overrides))
    return motion, ad.run(motion)


def saved_frames(n_frames: int) -> np.ndarray:
    """Indices of the frames whose rotations are saved: every STRIDE-th and the last."""
    return np.unique(np.r_[np.arange(0, n_frames, STRIDE), n_frames - 1])


def main() -> None:
    from tests.conftest import cmu_data_dir

    commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).parent).stdout.strip()
    arrays: dict[str, np.ndarray] = {"commit": np.array(commit)}
    for name in CASES:
        _, av = adapt_case(name, cmu_data_dir())
        arrays[f"{name}/root_pos"] = av.root_pos
        arrays[f"{name}/rotations"] = av.rotations[saved_frames(len(av))]
        print(f"{name}: {len(av)} frames")
    GOLDEN.parent.mkdir(exist_ok=True)
    np.savez_compressed(GOLDEN, **arrays)
    print(f"wrote {GOLDEN} ({GOLDEN.stat().st_size / 1e3:.0f} KB) from {commit}")


if __name__ == "__main__":
    main()
