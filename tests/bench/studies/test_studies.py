"""Parameter-study metrics (Figs. 11, 15, 16) and the control-point-count axis (Fig. 14)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from adapter.mapping.space import IdentityMap, TPSMap
from adapter.motion.rotations import mat_to_quat, yaw_rotation
from adapter.motion.skeleton import Motion, Skeleton
from bench.evaluation.study_metrics import (
    approaches,
    foot_overlap,
    heading_errors_deg,
    onset_distances,
)
from bench.spaces.variants import VariantError, VariantSpec, farthest_point_order, write_pair
from bench.studies.sweep import STATUS_INVALID, STATUS_OK, Cell, SweepSpec, build_pair, execute_cell

# root (pelvis) with two hips: left at +y, right at -y, so the rest pose faces +x
SKEL = Skeleton(names=("hips", "lhip", "rhip"), parents=np.array([-1, 0, 0]),
                offsets=np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, -0.1, 0.0]]))
ROOT, HIPS = 0, (1, 2)


def _motion(yaws_deg: np.ndarray, root_xy: np.ndarray) -> Motion:
    F = len(yaws_deg)
    rot = np.zeros((F, 3, 4))
    rot[..., 0] = 1.0
    rot[:, 0] = mat_to_quat(yaw_rotation(np.radians(yaws_deg)))
    root = np.c_[root_xy, np.full(F, 0.95)]
    return Motion(SKEL, 30.0, root, rot)


def _rotated_floor(deg: float) -> TPSMap:
    """Floor TPS of a room rigidly rotated by ``deg`` about (2, 1.5): J = Rz(deg) everywhere."""
    S = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0], [1.5, 1, 0], [3, 2.2, 0]], float)
    R = yaw_rotation(math.radians(deg))
    c = np.array([2.0, 1.5, 0.0])
    return TPSMap(S, (S - c) @ R.T + c, dim=2)


USER_YAWS = np.array([0.0, 20.0, 90.0, -135.0, 170.0])
USER_XY = np.array([[0.5, 0.5], [1.0, 2.0], [2.0, 1.5], [3.5, 2.5], [3.0, 0.2]])


def test_heading_error_zero_for_identity_pair() -> None:
    user = _motion(USER_YAWS, USER_XY)
    err = heading_errors_deg(user, user, IdentityMap(dim=3), ROOT, HIPS)
    np.testing.assert_allclose(err, 0.0, atol=1e-9)


def test_heading_error_in_a_room_rotated_by_30_degrees() -> None:
    floor = _rotated_floor(30.0)
    J = floor.jacobian(np.c_[USER_XY, np.zeros(5)])[:, :2, :2]
    np.testing.assert_allclose(J, np.broadcast_to(yaw_rotation(math.radians(30))[:2, :2],
                                                  J.shape), atol=1e-9)
    user = _motion(USER_YAWS, USER_XY)
    # an avatar facing the user's own direction is 30 deg off the mapped direction
    same = heading_errors_deg(user, user, floor, ROOT, HIPS)
    np.testing.assert_allclose(same, 30.0, atol=1e-6)
    # one facing the mapped direction (user yaw + 30, anywhere) has no error
    mapped = _motion(USER_YAWS + 30.0, USER_XY + 1.0)
    np.testing.assert_allclose(heading_errors_deg(user, mapped, floor, ROOT, HIPS), 0.0,
                               atol=1e-6)
    # and one turned the other way is 60 deg off; angles are unsigned and wrap at 180
    other = _motion(USER_YAWS - 30.0, USER_XY)
    np.testing.assert_allclose(heading_errors_deg(user, other, floor, ROOT, HIPS), 60.0,
                               atol=1e-6)
    back = _motion(USER_YAWS + 30.0 + 180.0, USER_XY)
    np.testing.assert_allclose(heading_errors_deg(user, back, floor, ROOT, HIPS), 180.0,
                               atol=1e-6)


def _approach_trace(onset_at: float) -> tuple[np.ndarray, np.ndarray]:
    """Root walks from 2 m to 0.1 m of an object (1 mm steps), rests, walks back out to 2 m;
    the avatar departs from F_P linearly once the user is closer than ``onset_at`` + 0.1 m."""
    d_in = np.arange(2.0, 0.1, -0.001)
    d = np.r_[d_in, np.full(300, 0.1), d_in[::-1]]
    dep = np.clip((onset_at + 0.1 - d) * 0.1, 0.0, None)  # 1 cm exactly at d = onset_at
    return d[:, None], dep


def test_onset_distance_on_a_synthetic_approach() -> None:
    sd, dep = _approach_trace(0.45)
    assert approaches(sd[:, 0]) == [(0, int(np.argmin(sd[:, 0])))]
    onsets = onset_distances(sd, dep)
    assert len(onsets) == 1 and abs(onsets[0] - 0.45) <= 0.0011
    # the walk out is not an approach, even though the avatar is still departed
    assert len(onset_distances(np.r_[sd, sd], np.r_[dep, dep])) == 2
    # a reaction while the adapter attends to another object is not this object's onset
    closest = np.where(sd[:, 0] > 0.3, 1, 0)
    o2 = onset_distances(sd, dep, closest)
    assert len(o2) == 1 and abs(o2[0] - 0.3) <= 0.0011
    # no departure beyond 1 cm: no onset (the mean is then NaN in metrics.json)
    assert onset_distances(sd, dep * 0.05) == []


def test_onset_ignores_a_window_that_starts_departed() -> None:
    sd, dep = _approach_trace(0.45)
    assert onset_distances(sd, np.full_like(dep, 0.05)) == []


def test_approaches_ignore_small_wiggles_and_far_minima() -> None:
    t = np.linspace(0, 1, 400)
    d = 1.5 - 1.3 * t + 0.01 * np.sin(60 * t)  # descent with 1 cm sway: one approach
    assert approaches(d) == [(0, int(np.argmin(d)))]
    assert approaches(d + 1.0) == []  # its minimum 1.2 m is not near the object


def test_foot_overlap_fraction() -> None:
    feet = np.zeros((10, 2, 3))
    feet[:, 1, 1] = np.r_[np.full(7, 0.2), np.full(3, 0.05)]  # 3 of 10 frames at 5 cm
    flags = foot_overlap(feet)
    assert flags.sum() == 3 and flags[-3:].all()
    assert foot_overlap(feet, threshold_m=0.04).sum() == 0


# A 5 x 4 m room with a chair-like object: 8 box corners + a centre point (9 cps), and a block
# with 5 cps (coplanar when PLATE_Z is 0.6: such a scene only serves the invalid-variant test).
LOCAL = """
<mujoco model="cp">
  <worldbody>
    <geom name="floor" type="plane" pos="2.5 2 0" size="2.5 2 0.1"/>
    <site name="room.0" pos="0 0 0"/><site name="room.1" pos="5 0 0"/>
    <site name="room.2" pos="5 4 0"/><site name="room.3" pos="0 4 0"/>
    <body name="chair" pos="1.5 1.5 0">
      <geom type="box" pos="0 0 0.225" size="0.22 0.22 0.225"/>
      <site name="cp.chair.0" pos="-0.22 -0.22 0"/><site name="cp.chair.1" pos="0.22 -0.22 0"/>
      <site name="cp.chair.2" pos="0.22 0.22 0"/><site name="cp.chair.3" pos="-0.22 0.22 0"/>
      <site name="cp.chair.4" pos="-0.22 -0.22 0.45"/>
      <site name="cp.chair.5" pos="0.22 -0.22 0.45"/>
      <site name="cp.chair.6" pos="0.22 0.22 0.45"/>
      <site name="cp.chair.7" pos="-0.22 0.22 0.45"/>
      <site name="cp.chair.8" pos="0 0 0.225"/>
    </body>
    <body name="plate" pos="3.5 2.5 0">
      <geom type="box" pos="0 0 0.3" size="0.3 0.3 0.3"/>
      <site name="cp.plate.0" pos="-0.3 -0.3 0.6"/><site name="cp.plate.1" pos="0.3 -0.3 0.6"/>
      <site name="cp.plate.2" pos="0.3 0.3 0.6"/><site name="cp.plate.3" pos="-0.3 0.3 0.6"/>
      <site name="cp.plate.4" pos="0 0 PLATE_Z"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture()
def pair_dir(tmp_path: Path) -> Path:
    d = tmp_path / "base"
    d.mkdir()
    (d / "local.xml").write_text(LOCAL.replace("PLATE_Z", "0"))
    return d


def test_farthest_point_order_is_well_spread() -> None:
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    for perm in ([0, 1, 2, 3, 4, 5, 6, 7], [0, 2, 4, 6, 1, 3, 5, 7], [7, 6, 5, 4, 3, 2, 1, 0]):
        pts = np.r_[cube[perm], [[0.5, 0.5, 0.5]]]
        order = farthest_point_order(pts)
        assert sorted(order) == list(range(9)) and order[-1] == 8  # the centre comes last
        first4 = pts[order[:4]]
        sv = np.linalg.svd(first4 - first4.mean(axis=0), compute_uv=False)
        assert sv[-1] > 0.1  # the first four span 3-D, whatever the ties


@pytest.mark.parametrize("n", [4, 6, 9])
def test_cp_count_keeps_the_same_names_on_both_sides(pair_dir: Path, tmp_path: Path,
                                                     n: int) -> None:
    from mjcf_scenes.loader import load_pair

    out = write_pair(pair_dir / "local.xml", tmp_path / f"p{n}",
                     VariantSpec(size=0.1, yaw_deg=30.0, object="chair", cp_count=n))
    pair = load_pair(out)
    ln, lp = pair.local.control_points["chair"]
    rn, rp = pair.remote.control_points["chair"]
    assert ln == rn and len(ln) == n
    assert "cp.chair.8" not in ln or n == 9  # the centre point is the last one kept
    # kept points are the same physical points: the remote ones are the local ones moved rigidly
    dl = np.linalg.norm(lp[:, None] - lp[None], axis=-1)
    dr = np.linalg.norm(rp[:, None] - rp[None], axis=-1)
    np.testing.assert_allclose(dr, dl, atol=1e-9)
    # other objects keep all their points
    assert len(pair.local.control_points["plate"][0]) == 5


def test_cp_count_invalid_cases(pair_dir: Path, tmp_path: Path) -> None:
    local = pair_dir / "local.xml"
    flat = tmp_path / "flat.xml"
    flat.write_text(LOCAL.replace("PLATE_Z", "0.6"))
    with pytest.raises(VariantError, match="at least 4"):
        write_pair(local, tmp_path / "a", VariantSpec(object="chair", cp_count=3))
    with pytest.raises(VariantError, match="only 9"):
        write_pair(local, tmp_path / "b", VariantSpec(object="chair", cp_count=10))
    with pytest.raises(VariantError, match="coplanar"):
        write_pair(flat, tmp_path / "c", VariantSpec(object="plate", cp_count=4))
    with pytest.raises(VariantError, match="needs an object"):
        write_pair(local, tmp_path / "d", VariantSpec(cp_count=4))


def test_cp_count_cells_report_invalid_and_are_not_run(pair_dir: Path) -> None:
    spec = SweepSpec(pair=str(pair_dir), object="chair", cp_counts=(3, 4))
    cells = spec.cells()
    assert [c.cp_count for c in cells] == [3, 4]
    assert len({c.cell_id for c in cells}) == 2
    # a cell without cp_count keeps the id it had before the axis existed
    assert Cell(str(pair_dir), "default").cell_id == Cell(str(pair_dir), "default",
                                                          cp_count=None).cell_id
    ran: list[int | None] = []

    def fn(cell: Cell) -> dict[str, float]:
        pair = build_pair(cell)
        ran.append(cell.cp_count)
        return {"chair_cps": float(len(pair.remote.control_points["chair"][0]))}

    rows = [execute_cell(fn, c) for c in cells]
    assert rows[0]["status"] == STATUS_INVALID and "at least 4" in rows[0]["message"]
    assert rows[1]["status"] == STATUS_OK and rows[1]["chair_cps"] == 4.0
    assert rows[1]["cp_count"] == 4.0 and ran == [4]


def test_seat_raise_is_non_affine_and_keeps_cp_names(pair_dir: Path, tmp_path: Path) -> None:
    from mjcf_scenes.loader import load_pair

    out = write_pair(pair_dir / "local.xml", tmp_path / "seat",
                     VariantSpec(object="chair", seat_raise_m=0.1, cp_count=9))
    pair = load_pair(out)
    ln, lp = pair.local.control_points["chair"]
    rn, rp = pair.remote.control_points["chair"]
    assert ln == rn
    # the seat (top of the box, 0.45 m) goes to 0.55 m; below it z stretches by 0.55 / 0.45
    np.testing.assert_allclose(rp[:, 2], lp[:, 2] * 0.55 / 0.45, atol=1e-9)
    np.testing.assert_allclose(rp[:, :2], lp[:, :2], atol=1e-9)
    assert abs(pair.remote.objects["chair"].top_z - 0.55) < 1e-9
    assert abs(pair.remote.objects["plate"].top_z - 0.6) < 1e-9  # other objects unchanged
