"""Write a world Motion as BVH: in the input file's own layout, or a plain y-up file.

``write_bvh(motion, path)`` of a motion read from a BVH (or given that file's
:class:`BVHLayout`) writes the input's joint names, hierarchy, OFFSETs, channel lists, End Sites,
units and up axis: row i of the output replaces row i of the input. Joints the Skeleton folded
(a static floor root above the pelvis) and position channels the data model keeps fixed are
written with the input's own values of that row; the Skeleton root's world transform is solved
into the deepest rotation and position channels of the folded chain. Without a layout: a y-up
file, root ``Xposition Yposition Zposition`` + rotations, other joints 3 rotations, each in its
``Skeleton.rotation_orders``. Numbers with 9 significant digits; written atomically (temp file +
rename).
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from adapter.errors import BVHError
from adapter.motion.axes import Y_UP_TO_Z_UP, file_to_world, rotate_quat_axes
from adapter.motion.bvh_parse import BVHLayout, Channels
from adapter.motion.rotations import mat_to_euler_deg, quat_mul, quat_to_mat
from adapter.motion.skeleton import Motion, Skeleton

CM = 0.01  # default metres per unit of a written file without a layout
#: motion rows converted and formatted at a time: a long clip is written in bounded memory
#: (the text of one block, not of the whole file); the bytes do not depend on it
WRITE_BLOCK_ROWS = 4096


def _check_order(order: str, name: str) -> str:
    o = order.upper()
    if sorted(o) != ["X", "Y", "Z"]:
        raise BVHError(f"joint {name!r}: rotation order {order!r} is not a permutation of XYZ")
    return o


def _atomic_write(path: str, chunks: Iterable[str]) -> None:
    """Write the text ``chunks`` to ``path`` through a temp file renamed at the end."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            for text in chunks:
                f.write(text)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _euler_block(q_file: np.ndarray, orders: list[str]) -> np.ndarray:
    """Euler angles (F, J, 3) in degrees, each joint in its order, of file-frame quaternions."""
    R = quat_to_mat(q_file / np.linalg.norm(q_file, axis=-1, keepdims=True))
    out = np.empty(q_file.shape[:-1] + (3,))
    for o in set(orders):
        idx = [j for j in range(len(orders)) if orders[j] == o]
        out[:, idx] = mat_to_euler_deg(R[:, idx], o)
    return out


def write_bvh(motion: Motion, path: str | Path, scale: float | None = None,
              layout: BVHLayout | None = None, block: int = WRITE_BLOCK_ROWS) -> None:
    """Write ``motion`` as BVH (see the module docstring).

    ``layout`` (default: the one of a motion read from a BVH, when its joint names match) keeps
    the input's layout; ``scale`` (metres per file unit) different from the layout's, or a motion
    without one, gives the plain y-up file (default centimetres). The motion rows are converted
    and written ``block`` at a time (the same bytes for any block size).
    """
    block = max(1, int(block))
    path = str(path)
    if not (np.isfinite(motion.root_pos).all() and np.isfinite(motion.rotations).all()):
        raise BVHError(f"{path}: motion {motion.source!r} has non-finite values, not written")
    if layout is None:
        info = getattr(motion, "info", None)
        layout = getattr(info, "layout", None)
        if layout is not None and scale is not None and not math.isclose(scale, layout.scale):
            layout = None
        if scale is None and info is not None and layout is None:
            scale = getattr(info, "scale", None)
    if layout is not None:
        names = tuple(layout.joints[i].name for i in layout.kept)
        if names != motion.skeleton.names:
            raise BVHError(f"{path}: the motion's joints ({len(motion.skeleton.names)}) are not "
                           f"the layout's ({len(names)}); write without a layout")
        _atomic_write(path, _text_like(motion, layout, block))
        return
    scale = CM if scale is None else scale
    if not (math.isfinite(scale) and scale > 0):
        raise BVHError(f"{path}: scale must be > 0 metres per unit, got {scale}")
    _atomic_write(path, _text_plain(motion, scale, block))


# ---- the input's layout ------------------------------------------------------------------------


def _hierarchy_like(layout: BVHLayout) -> list[str]:
    out = ["HIERARCHY"]
    open_: list[int] = []
    joints = layout.joints

    def close_to(parent: int) -> None:
        while open_ and open_[-1] != parent:
            j = open_.pop()
            ind = "\t" * len(open_)
            if joints[j].end_site is not None:
                e = " ".join(f"{x:.9g}" for x in joints[j].end_site)
                out.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET {e}",
                            f"{ind}\t}}"])
            out.append(f"{ind}}}")

    for i, j in enumerate(joints):
        close_to(j.parent)
        ind = "\t" * len(open_)
        out.append(f"{ind}{'ROOT' if j.parent < 0 else 'JOINT'} {j.name}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET {' '.join(f'{x:.9g}' for x in j.offset)}")
        if j.channels:
            out.append(f"{ind}\tCHANNELS {len(j.channels)} {' '.join(j.channels)}")
        open_.append(i)
    close_to(-1)
    return out


def _text_like(motion: Motion, layout: BVHLayout, block: int) -> Iterator[str]:
    """The file's text in chunks: the header, then ``block`` motion rows at a time."""
    ch = Channels(layout.joints)
    C, s = file_to_world(layout.up), layout.scale
    F, F_in = len(motion), layout.values.shape[0]
    fps_in = 1.0 / layout.frame_time
    ft = layout.frame_time if abs(motion.fps - fps_in) < 1e-6 * fps_in else 1.0 / motion.fps
    out = _hierarchy_like(layout)
    out += ["MOTION", f"Frames: {F}", f"Frame Time: {ft:.9g}"]
    yield "\n".join(out) + "\n"
    fmt = " ".join(["%.9g"] * layout.values.shape[1]) + "\n"
    kept, chain = list(layout.kept), list(layout.chain)
    for a in range(0, F, block):
        b = min(a + block, F)
        rows = layout.values[np.minimum(np.arange(a, b), F_in - 1)].copy()
        rows = np.where(np.isfinite(rows), rows, 0.0)
        q_file = rotate_quat_axes(motion.rotations[a:b], C.T)  # world -> file local rotations
        _set_rotations(ch, rows, kept[1:], q_file[:, 1:])
        _set_root(ch, rows, chain, motion.root_pos[a:b] @ C / s, q_file[:, 0])
        yield "".join([fmt % tuple(r) for r in rows + 0.0])


def _set_rotations(ch: Channels, rows: np.ndarray, joints: list[int], q: np.ndarray) -> None:
    """Write file-frame local rotations q (F, len(joints), 4) into the joints' rotation columns."""
    has = [k for k, j in enumerate(joints) if ch.has_rot[j]]
    if not has:
        return
    sel = [joints[k] for k in has]
    ang = _euler_block(q[:, has], [ch.orders[j] for j in sel])
    for k, j in enumerate(sel):
        rows[:, ch.rot_cols[j]] = ang[:, k]


def _set_root(ch: Channels, rows: np.ndarray, chain: list[int], p: np.ndarray, q: np.ndarray
              ) -> None:
    """Solve the chain's channels so its last joint has file-frame position ``p`` (F, 3) and
    rotation ``q`` (F, 4): the deepest rotation joint takes the rotation, the deepest position
    joint the translation; the others keep the row's values."""
    rot_j = [j for j in chain if ch.has_rot[j]]
    pos_j = [j for j in chain if j in ch.pos_cols]
    qf = ch.local_quats(rows)
    if rot_j:
        r = rot_j[-1]
        k = chain.index(r)
        above = _compose(qf, chain[:k])
        below = _compose(qf, chain[k + 1:])
        conj = np.array([1.0, -1.0, -1.0, -1.0])
        qr = quat_mul(quat_mul(above * conj, q), below * conj)
        _set_rotations(ch, rows, [r], qr[:, None])
        qf = ch.local_quats(rows)
    if not pos_j:
        return
    m = pos_j[-1]
    k = chain.index(m)
    t = ch.translations(rows)
    # p = P_above + R_above t_m + R_upto_m rest, rest = offsets below m composed
    P, R = np.zeros_like(p), np.tile([1.0, 0, 0, 0], (len(p), 1))
    for j in chain[:k]:
        P = P + _rot(R, t[:, j])
        R = quat_mul(R, qf[:, j])
    R_m = quat_mul(R, qf[:, m])
    rest, Rr = np.zeros_like(p), R_m
    for j in chain[k + 1:]:
        rest = rest + _rot(Rr, t[:, j])
        Rr = quat_mul(Rr, qf[:, j])
    conj = np.array([1.0, -1.0, -1.0, -1.0])
    t_m = _rot(R * conj, p - P - rest)
    rows[:, ch.pos_cols[m]] = t_m


def _compose(qf: np.ndarray, joints: list[int]) -> np.ndarray:
    R = np.tile([1.0, 0.0, 0.0, 0.0], (qf.shape[0], 1))
    for j in joints:
        R = quat_mul(R, qf[:, j])
    return R


def _rot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return (quat_to_mat(q) @ v[..., None])[..., 0]


# ---- a plain y-up file -------------------------------------------------------------------------


def _dfs_order(skel: Skeleton) -> list[int]:
    order, stack = [], [0]
    children = [skel.children(j) for j in range(skel.n_joints)]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def _text_plain(motion: Motion, scale: float, block: int) -> Iterator[str]:
    """The plain y-up file's text in chunks: the header, then ``block`` motion rows at a time."""
    skel = motion.skeleton
    orders = [_check_order(o, n) for o, n in zip(skel.rotation_orders, skel.names, strict=True)]
    to_file = Y_UP_TO_Z_UP.T / scale  # world metres -> file units
    order = _dfs_order(skel)
    depth = np.zeros(skel.n_joints, dtype=int)
    for j in range(1, skel.n_joints):
        depth[j] = depth[skel.parents[j]] + 1

    def vec(v: np.ndarray) -> str:
        return " ".join(f"{x:.9g}" for x in (to_file @ v) + 0.0)

    out: list[str] = ["HIERARCHY"]
    open_: list[int] = []

    def close_to(parent: int) -> None:
        while open_ and open_[-1] != parent:
            j = open_.pop()
            ind = "\t" * len(open_)
            if j in skel.end_sites:
                out.extend([f"{ind}\tEnd Site", f"{ind}\t{{",
                            f"{ind}\t\tOFFSET {vec(np.asarray(skel.end_sites[j], float))}",
                            f"{ind}\t}}"])
            out.append(f"{ind}}}")

    for j in order:
        close_to(int(skel.parents[j]))
        ind = "\t" * len(open_)
        rot = " ".join(f"{a}rotation" for a in orders[j])
        if j == 0:
            out += [f"{ind}ROOT {skel.names[j]}", f"{ind}{{", f"{ind}\tOFFSET 0 0 0",
                    f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}"]
        else:
            out += [f"{ind}JOINT {skel.names[j]}", f"{ind}{{",
                    f"{ind}\tOFFSET {vec(skel.offsets[j])}", f"{ind}\tCHANNELS 3 {rot}"]
        open_.append(j)
    close_to(-1)
    F = len(motion)
    out += ["MOTION", f"Frames: {F}", f"Frame Time: {1.0 / motion.fps:.9g}"]
    yield "\n".join(out) + "\n"
    fmt = " ".join(["%.9g"] * (3 + 3 * skel.n_joints)) + "\n"
    for a in range(0, F, block):
        q_file = rotate_quat_axes(motion.rotations[a:a + block], Y_UP_TO_Z_UP.T)
        angles = _euler_block(q_file, orders)
        cols = [motion.root_pos[a:a + block] @ to_file.T] + [angles[:, j] for j in order]
        rows = np.concatenate(cols, axis=1) + 0.0
        yield "".join([fmt % tuple(row) for row in rows])
