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
