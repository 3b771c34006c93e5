"""The adapter's poses on real clips equal those saved from a known-good version (speed-only
changes of the per-frame path must not change results): within 1e-9 m and 1e-9 per quaternion
component (~2e-9 rad). See tests/adapter/golden_poses.py for the cases and how to regenerate."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.motion.skeleton import fk
from tests.adapter.golden_poses import CASES, GOLDEN, adapt_case, saved_frames

REGEN = ("if the change is meant to change the poses: PYTHONPATH=. python -m tests.adapter."
         "golden_poses (and say so in the commit)")


@pytest.fixture(scope="module")
def golden():
    with np.load(GOLDEN) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("name", list(CASES))
def test_adapted_poses_equal_the_saved_ones(cmu_dir, golden, name: str) -> None:
    user, av = adapt_case(name, cmu_dir)
    root, rots = golden[f"{name}/root_pos"], golden[f"{name}/rotations"]
    assert av.root_pos.shape == root.shape
    idx = saved_frames(len(av))
    got_q = av.rotations[idx]
    # the same rotation either sign: align to the saved quaternion
    sign = np.where(np.sum(got_q * rots, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(av.root_pos, root, rtol=0, atol=1e-9, err_msg=REGEN)
    np.testing.assert_allclose(sign * got_q, rots, rtol=0, atol=1e-9, err_msg=REGEN)
    pos_got = fk(av.skeleton, av.root_pos[idx], av.rotations[idx])[0]
    pos_ref = fk(av.skeleton, root[idx], rots)[0]
    np.testing.assert_allclose(pos_got, pos_ref, rtol=0, atol=1e-9, err_msg=REGEN)
    # the avatar really differs from the user (a comparison of unadapted poses proves little)
    assert np.abs(pos_ref - fk(user.skeleton, user.root_pos[idx], user.rotations[idx])[0]).max() > 0.05
