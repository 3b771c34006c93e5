"""kernels_to_compile(): which numba kernels a first run will compile (the CLI says so first)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

SCRIPT = """
import numpy as np
from adapter.kernels import kernels_to_compile
from adapter import kinematics
before = kernels_to_compile()
kinematics.quats_to_mats(np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 3, 3)))  # compiles, caches
after = kernels_to_compile()
print(len(before), "adapter.kinematics.quats_to_mats" in before,
      "adapter.kinematics.quats_to_mats" in after, len(after))
"""


def test_an_empty_cache_lists_every_kernel_and_a_compiled_one_leaves_the_list(tmp_path: Path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                       timeout=300, cwd=REPO)
    assert r.returncode == 0, r.stderr[-2000:]
    n_before, listed_before, listed_after, n_after = r.stdout.split()
    assert int(n_before) >= 5 and listed_before == "True"  # FK, blend and the solver stages
    assert listed_after == "False" and int(n_after) == int(n_before) - 1


def test_the_cache_folder_is_keyed_by_the_whole_package_source(tmp_path: Path):
    """A change in any adapter file (here solver.py, whose kernels stages.py inlines) moves the
    cache to a new folder: numba's own per-file stamp would keep stages.py's stale kernels and
    crash; the same source gives the same folder (a version switched back reuses its cache)."""
    import shutil

    import adapter
    from adapter.numba_cache import PACKAGE, cache_dir, source_key

    copy = tmp_path / "adapter"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert source_key(copy) == source_key()
    (copy / "solver.py").write_text((copy / "solver.py").read_text() + "\n# changed\n")
    assert source_key(copy) != source_key()
    # the kernels of this process are cached in the keyed folder
    from numba.core import config

    from adapter import kinematics
    assert Path(config.CACHE_DIR) == cache_dir() and cache_dir().name == f"adapter-{source_key()}"
    cache_path = Path(kinematics.quats_to_mats._cache._cache_path)
    assert cache_dir() in cache_path.parents, cache_path
    assert adapter.__name__ == "adapter"


def test_numba_cache_dir_of_the_user_is_the_base(tmp_path: Path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("AVATAR_ADAPT_NUMBA_CACHE", None)
    code = "from adapter.numba_cache import cache_dir; import adapter; print(cache_dir())"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr[-2000:]
    got = Path(r.stdout.strip())
    assert got.parent == tmp_path / "mine" and got.name.startswith("adapter-")
