"""BVH reading and writing in blocks (bounded memory on long clips) give the bytes and values of
the whole-clip path: the block size is invisible in the result."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import adapter.motion.bvh as bvh
from adapter.motion.bvh import read_bvh, write_bvh
from adapter.motion.skeleton import Motion

CLIPS = ("13_10.bvh", "75_17.bvh", "07_01.bvh")  # 43-joint cm, 31-joint ASF units, a walk


def _whole_file_read(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The reference: every row as its own array, stacked, decoded in one call."""
    with bvh._open(str(path)) as f:
        r = bvh._Reader(f, str(path), None)
        values = np.vstack(list(r.rows()))
    root, q = r.decode(values)
    return values, root, q


@pytest.mark.parametrize("name", CLIPS)
def test_read_in_blocks_equals_whole_file_decode(cmu_dir, name, monkeypatch):
    values, root, q = _whole_file_read(cmu_dir / name)
    for block in (1000, 7):  # several decode blocks and a ragged last one
        monkeypatch.setattr(bvh, "DECODE_BLOCK_ROWS", block)
        monkeypatch.setattr(bvh, "VALUE_BLOCK_MAX_ROWS", 3 * block + 1)  # values grow in blocks
        m = read_bvh(cmu_dir / name)
        assert m.root_pos.shape == root.shape and m.rotations.shape == q.shape
        assert np.array_equal(m.root_pos, root) and np.array_equal(m.rotations, q)
        assert np.array_equal(m.info.layout.values, values)
        assert m.info.n_frames == len(m)


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", CLIPS[:2])
def test_written_bytes_do_not_depend_on_the_block_size(cmu_dir, tmp_path, name):
    m = read_bvh(cmu_dir / name)
    F = min(len(m), 240)  # row by row is slow: a prefix of the clip
    # a different motion than the input's (reversed, shifted): the root and rotations are solved
    # into the channels, not copied from the layout's values
    moved = Motion(m.skeleton, m.fps, m.root_pos[F - 1::-1] + [0.3, -0.2, 0.01],
                   m.rotations[F - 1::-1].copy(), m.source)
    digests = {}
    for block in (F, 1, 7, 100):  # F: the whole clip at once, the path before blocks
        lay, plain = tmp_path / f"lay_{block}.bvh", tmp_path / f"plain_{block}.bvh"
        write_bvh(moved, lay, layout=m.info.layout, block=block)
        write_bvh(moved, plain, scale=0.01, block=block)
        digests[block] = (_digest(lay), _digest(plain))
    assert len(set(digests.values())) == 1, digests
    back = read_bvh(tmp_path / f"lay_{F}.bvh")
    assert len(back) == F and np.abs(back.root_pos - moved.root_pos).max() < 1e-6
    plain = read_bvh(tmp_path / "plain_7.bvh", scale=0.01)
    assert len(plain) == F and np.abs(plain.root_pos - moved.root_pos).max() < 1e-6


def test_empty_block_edge_cases(tmp_path, cmu_dir):
    m = read_bvh(cmu_dir / "75_17.bvh")
    one = Motion(m.skeleton, m.fps, m.root_pos[:1], m.rotations[:1], m.source)
    write_bvh(one, tmp_path / "a.bvh", layout=m.info.layout, block=4096)
    write_bvh(one, tmp_path / "b.bvh", layout=m.info.layout, block=1)
    assert _digest(tmp_path / "a.bvh") == _digest(tmp_path / "b.bvh")
    assert len(read_bvh(tmp_path / "a.bvh")) == 1
