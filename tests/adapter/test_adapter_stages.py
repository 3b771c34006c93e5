"""Unit tests of the adapter's parts: config, importance, fast FK, stage solver, targets, refine."""

from __future__ import annotations

import math

import numpy as np
import pytest

from adapter.config import AdapterConfig
from adapter.errors import ConfigError
from adapter.importance import importance
from adapter.kinematics import (
    KinematicModel,
    expmap_into,
    fk_into,
    mats_to_quats,
    quats_to_mats,
    right_jacobian_into,
)
from adapter.motion.rotations import quat_to_mat, rotvec_to_mat, rotvec_to_quat
from adapter.motion.skeleton import Skeleton, fk
from adapter.refine import lift_rotation, tip_depths
from adapter.solver import (
    LMSettings,
    PointTerms,
    PoseBuffers,
    ReachTerms,
    Regularisation,
    Unknowns,
    solve_stage,
)
from adapter.targets import floor_targets, forward_axis_local, user_heading, yaw_between


def chain_skeleton() -> Skeleton:
    """Root + a 3-bone chain along +x (0.5, 0.4, 0.3 m) and a side branch, with an end site."""
    names = ("root", "a", "b", "c", "side")
    parents = np.array([-1, 0, 1, 2, 0])
    offsets = np.array([[0, 0, 0], [0.5, 0, 0], [0.4, 0, 0], [0.3, 0, 0], [0, 0.2, 0]], float)
    return Skeleton(names, parents, offsets, end_sites={3: np.array([0.1, 0.0, 0.0])})


# ---------------------------------------------------------------- config
def test_config_defaults_are_the_papers() -> None:
    c = AdapterConfig()
    assert (c.beta, c.delta_root, c.delta_end_effector) == (0.2, 0.6, 0.3)
    assert (c.lambda_g, c.lambda_o_root, c.lambda_r) == (1.5, 1.5, 1.0)
    assert (c.lambda_s, c.lambda_p_spine) == (1.0, 1e-4)
    assert (c.lambda_o_limb, c.lambda_f, c.lambda_p_limb) == (10.0, 10.0, 1e-5)
    assert c.blend_prev == 0.6 and c.temporal_weight == 0.0 and c.method == "tps"



def test_project_defaults_are_the_documented_ones() -> None:
    """The beyond-the-paper defaults config.py documents (and the bench numbers assume)."""
    c = AdapterConfig()
    assert (c.blend_ref_fps, c.fps, c.refine, c.blend, c.refine_mode) == (120.0, 120.0, True,
                                                                          True, "excess")
    assert (c.max_iter_root, c.max_iter_spine, c.max_iter_limb, c.solver_tol) == (15, 10, 12,
                                                                                  1e-10)
    assert (c.refine_eps, c.refine_soft, c.temporal_weight) == (1e-4, 0.01, 0.0)
    assert (c.contact_clearance, c.keep_user_pose, c.keep_effector_orientation,
            c.lambda_keep_spine) == (True, True, True, 0.1)
    assert (c.limb_clearance, c.limb_clearance_margin, c.lambda_clearance,
            c.limb_clearance_iters) == (True, 0.01, 1e4, 3)
    assert (c.lambda_clearance_ref, c.limb_clearance_rate) == (1e-2, 0.6)
    assert c.limb_radii == (0.045, 0.04, 0.07, 0.05) and c.delta_overrides == {}
    assert (c.teleport_distance, c.teleport_accept, c.falloff) == (1.0, 3, "cosine")

def test_blend_weight_is_per_second() -> None:
    c = AdapterConfig()
    assert c.blend_weight(1 / 120) == pytest.approx(0.6)
    # four 120 fps steps decay the previous state exactly like one 30 fps step
    assert c.blend_weight(1 / 120) ** 4 == pytest.approx(c.blend_weight(1 / 30))
    assert c.replace(blend_ref_fps=30.0).blend_weight(1 / 30) == pytest.approx(0.6)
    assert c.replace(blend=False).blend_weight(1 / 30) == 0.0


def test_config_toml_and_errors(tmp_path) -> None:
    p = tmp_path / "a.toml"
    p.write_text('beta = 0.3\nfalloff = "linear"\n[delta_overrides]\nchair = [0.8, 0.4]\n')
    c = AdapterConfig.from_toml(p)
    assert c.beta == 0.3 and c.falloff == "linear" and c.deltas_for("chair") == (0.8, 0.4)
    assert c.deltas_for("table") == (0.6, 0.3)
    p.write_text("betta = 0.3\n")
    with pytest.raises(ConfigError, match="betta"):
        AdapterConfig.from_toml(p)
    with pytest.raises(ConfigError, match="unknown parameter"):
        AdapterConfig().replace(nope=1)
    with pytest.raises(ConfigError, match="delta_root"):
        AdapterConfig(delta_root=-1.0)
    with pytest.raises(ConfigError, match="falloff"):
        AdapterConfig(falloff="gauss")


# ---------------------------------------------------------------- importance
@pytest.mark.parametrize("falloff", ["cosine", "linear", "smoothstep", "inverse"])
def test_importance_range_and_continuity(falloff: str) -> None:
    d = np.linspace(-0.2, 0.5, 7001)
    w = importance(d, 0.3, falloff)
    assert np.all(w[d <= 0] == 1.0) and np.all(w[d >= 0.3] == 0.0)
    assert np.all(np.diff(w) <= 1e-12)  # non-increasing
    assert np.max(np.abs(np.diff(w))) < 0.005  # continuous: no jump on a 0.1 mm grid


def test_importance_cosine_midpoint() -> None:
    assert importance(np.array([0.3]), 0.6)[0] == pytest.approx(0.5)
    assert importance(np.array([0.15]), 0.6)[0] == pytest.approx(0.5 * (1 + math.cos(math.pi / 4)))


# ---------------------------------------------------------------- kinematics
def test_fast_fk_matches_reference_fk() -> None:
    sk = chain_skeleton()
    km = KinematicModel(sk)
    rng = np.random.default_rng(0)
    q = rotvec_to_quat(rng.normal(size=(5, 3)))
    root = np.array([0.1, -0.2, 0.9])
    Rl, pos, Rw = np.empty((5, 3, 3)), np.empty((5, 3)), np.empty((5, 3, 3))
    quats_to_mats(q, Rl)
    np.testing.assert_allclose(Rl, quat_to_mat(q), atol=1e-12)
    fk_into(km.parents, km.offsets, root, Rl, pos, Rw)
    p_ref, R_ref = fk(sk, root, q)
    np.testing.assert_allclose(pos, p_ref, atol=1e-12)
    np.testing.assert_allclose(Rw, R_ref, atol=1e-12)
    back = np.empty((5, 4))
    mats_to_quats(Rl, back)
    back *= np.sign(back[:, :1] * q[:, :1])
    np.testing.assert_allclose(back, q, atol=1e-12)


def test_expmap_and_right_jacobian() -> None:
    v = np.array([0.3, -0.7, 0.2])
    E, Jr = np.empty((3, 3)), np.empty((3, 3))
    expmap_into(*v, E)
    np.testing.assert_allclose(E, rotvec_to_mat(v), atol=1e-12)
    right_jacobian_into(*v, Jr)
    h = 1e-6
    for k in range(3):
        dv = np.zeros(3)
        dv[k] = h
        dR = E.T @ (rotvec_to_mat(v + dv) - rotvec_to_mat(v - dv)) / (2 * h)  # [Jr e_k]_x
        np.testing.assert_allclose([dR[2, 1], dR[0, 2], dR[1, 0]], Jr[:, k], atol=1e-7)


def test_tip_and_limb_length() -> None:
    km = KinematicModel(chain_skeleton())
    owner, off = km.tip_of(1)
    assert owner == 3 and np.allclose(off, [0.1, 0, 0])
    assert km.tip_of(4) is None
    assert km.limb_length(1, 3) == pytest.approx(0.7)


# ---------------------------------------------------------------- solver
def _solve(km, root0, Rl0, var, use_trans, pts=(), reach=(), reg=0.0, max_iter=30, x0=None):
    pt_joint = np.array([p[0] for p in pts], dtype=np.int64)
    pt_target = np.array([p[1] for p in pts], float).reshape(-1, 3)
    pt_sw = np.sqrt(np.array([p[2] for p in pts], float))
    rc_base = np.array([r[0] for r in reach], dtype=np.int64)
    rc_target = np.array([r[1] for r in reach], float).reshape(-1, 3)
    rc_len = np.array([r[2] for r in reach], float)
    rc_sw = np.sqrt(np.array([r[3] for r in reach], float))
    n = (3 if use_trans else 0) + 3 * len(var)
    x = np.zeros(n) if x0 is None else x0.copy()
    J = km.n_joints
    Rl, pos, Rw, info = np.empty((J, 3, 3)), np.empty((J, 3)), np.empty((J, 3, 3)), np.zeros(3)
    solve_stage(km.chain, Unknowns(root0, Rl0, np.array(var, dtype=np.int64), use_trans),
                PointTerms(pt_joint, pt_target, pt_sw), ReachTerms(rc_base, rc_target, rc_len, rc_sw),
                Regularisation(reg, 0.0, np.zeros(n)), LMSettings(max_iter, 1e-14), x,
                PoseBuffers(Rl, pos, Rw, info))
    return x, pos, info


def test_solver_reaches_reachable_point_ik() -> None:
    km = KinematicModel(chain_skeleton())
    Rl0 = np.tile(np.eye(3), (5, 1, 1))
    target = np.array([0.5 + 0.3, 0.45, 0.1])  # within reach of joints a (0.4) + b (0.3)
    x, pos, info = _solve(km, np.zeros(3), Rl0, [1, 2], False, pts=[(3, target, 10.0)],
                          reg=math.sqrt(1e-5))
    assert np.linalg.norm(pos[3] - target) < 1e-3
    assert info[2] < info[1] and info[0] >= 1


def test_solver_root_translation_known_answer() -> None:
    """E = 1.5 (1-w)|p - a|^2 + 1.5 w |p - b|^2 has its minimum at (1-w) a + w b."""
    km = KinematicModel(chain_skeleton())
    Rl0 = np.tile(np.eye(3), (5, 1, 1))
    a, b, w = np.array([1.0, 0.0, 0.9]), np.array([1.4, 0.6, 0.5]), 0.3
    x, pos, _ = _solve(km, np.array([0.0, 0, 0.9]), Rl0, [], True,
                       pts=[(0, a, 1.5 * (1 - w)), (0, b, 1.5 * w)])
    np.testing.assert_allclose(pos[0], (1 - w) * a + w * b, atol=1e-9)


def test_solver_reach_hinge_moves_root_only_as_needed() -> None:
    """Reach term alone vs a strong anchor: the base ends at distance ~ l from the target."""
    km = KinematicModel(chain_skeleton())
    Rl0 = np.tile(np.eye(3), (5, 1, 1))
    target = np.array([2.0, 0.0, 0.0])
    # base joint 1 sits at root + (0.5, 0, 0); reach length 0.7 -> needs root at x >= 0.8
    x, pos, _ = _solve(km, np.zeros(3), Rl0, [], True, pts=[(0, np.zeros(3), 1e-6)],
                       reach=[(1, target, 0.7, 1.0)])
    assert np.linalg.norm(target - pos[1]) == pytest.approx(0.7, abs=2e-3)
    # a reachable target exerts no force: zero energy, no motion
    x, pos, info = _solve(km, np.zeros(3), Rl0, [], True, pts=[(0, np.zeros(3), 1.0)],
                          reach=[(1, np.array([0.9, 0, 0]), 0.7, 1.0)])
    assert info[1] == 0.0 and np.allclose(x, 0.0)


def test_solver_jacobian_matches_finite_differences() -> None:
    """Converged LM on a smooth problem = scipy least squares on the same residuals."""
    from scipy.optimize import least_squares

    km = KinematicModel(chain_skeleton())
    rng = np.random.default_rng(3)
    Rl0 = rotvec_to_mat(0.3 * rng.normal(size=(5, 3)))
    target = np.array([0.6, 0.4, 0.3])
    x, pos, _ = _solve(km, np.zeros(3), Rl0, [1, 2], False, pts=[(3, target, 1.0)],
                       reach=[(2, np.array([0.2, 0.9, 0.0]), 0.1, 0.5)], reg=0.1, max_iter=100)

    def res(v):
        Rl = Rl0.copy()
        Rl[1] = Rl0[1] @ rotvec_to_mat(v[:3])
        Rl[2] = Rl0[2] @ rotvec_to_mat(v[3:])
        p, _ = fk(km.skeleton, np.zeros(3), Rl)
        d = np.linalg.norm(np.array([0.2, 0.9, 0.0]) - p[2])
        return np.concatenate([p[3] - target, [math.sqrt(0.5) * max(0.0, d - 0.1)], 0.1 * v])

    ref = least_squares(res, np.zeros(6), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    assert np.sum(res(x) ** 2) == pytest.approx(np.sum(ref.fun ** 2), rel=1e-6, abs=1e-12)


# ---------------------------------------------------------------- targets
class _Affine2D:
    """Floor map x -> A x + t on xy, height kept (a stand-in for F_P)."""

    def __init__(self, A, t):
        self.A, self.t = np.asarray(A, float), np.asarray(t, float)

    def map(self, P):
        P = np.asarray(P, float)
        out = P.copy()
        out[:, :2] = P[:, :2] @ self.A.T + self.t
        return out

    def jacobian(self, P):
        J = np.tile(np.eye(3), (len(P), 1, 1))
        J[:, :2, :2] = self.A
        return J


def test_floor_targets_rotated_room_gives_room_yaw() -> None:
    th = math.radians(35)
    A = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
    key = np.array([[1.0, 2.0, 0.9], [1.2, 2.3, 1.0], [0.8, 2.3, 1.0], [1.1, 2.1, 0.1],
                    [0.9, 2.1, 0.1]])
    tP, yaw = floor_targets(_Affine2D(A, [3.0, -1.0]), key, np.array([0.0, 1.0]), 0.2)
    assert yaw == pytest.approx(th, abs=1e-12)
    np.testing.assert_allclose(tP[:, 2], key[:, 2])
    np.testing.assert_allclose(tP[0, :2], np.array(A) @ [1.0, 2.0] + [3.0, -1.0])


def test_heading_and_yaw_helpers() -> None:
    f = forward_axis_local(np.array([0.0, 0.1, 0.9]), np.array([0.0, -0.1, 0.9]))
    np.testing.assert_allclose(f, [1, 0, 0], atol=1e-12)
    R = rotvec_to_mat(np.array([0, 0, math.radians(50)]))
    h = user_heading(R, f)
    assert math.degrees(math.atan2(h[1], h[0])) == pytest.approx(50)
    assert user_heading(rotvec_to_mat(np.array([0, -math.pi / 2, 0])), f) is None  # faces down
    assert yaw_between(np.array([1.0, 0]), np.array([-1.0, 1e-9])) == pytest.approx(math.pi)


# ---------------------------------------------------------------- refine
def test_lift_rotation_raises_tip_by_depth() -> None:
    a = np.array([0.15, 0.0, -0.05])  # foot segment pointing down-forward
    R = lift_rotation(a, 0.03)
    b = R @ a
    assert np.linalg.norm(b) == pytest.approx(np.linalg.norm(a))
    assert b[2] == pytest.approx(a[2] + 0.03, abs=1e-12)  # rises exactly by the depth
    assert b[:2] @ [0, 1] == pytest.approx(0.0, abs=1e-12)  # stays in its vertical plane
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    up = lift_rotation(a, 1.0) @ a  # out of reach: straight up
    np.testing.assert_allclose(up, [0, 0, np.linalg.norm(a)], atol=1e-12)
    np.testing.assert_allclose(lift_rotation(np.array([0, 0, -0.1]), 0.05), np.eye(3))


def test_tip_depths_floor_and_object_top() -> None:
    class Box:
        def signed_distance(self, P):
            d = np.abs(P - [0, 0, 0.35]) - [0.5, 0.5, 0.35]
            return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(1), 0)

    tips = np.array([[2.0, 0, -0.02], [0.0, 0.0, 0.66], [2.0, 0, 0.2]])
    d = tip_depths(tips, [Box()], np.array([0.7]), 0.0)
    np.testing.assert_allclose(d, [0.02, 0.04, -0.2], atol=1e-12)


# ---------------------------------------------------------------- closest object among many
def test_culled_closest_object_equals_the_full_query() -> None:
    """With many objects only those whose bounds can beat the best are queried: the answer (index,
    distances) equals the full query's, for points outside, near and inside the boxes."""
    from adapter.targets import CULL_MIN_OBJECTS, SceneDistances, closest_object
    from tests.adapter.rooms import ROOM, scene

    rng = np.random.default_rng(3)
    boxes = {f"b{i}": (rng.uniform([-2.5, -2.5, 0.2], [3.5, 2.5, 0.6]),
                       rng.uniform(0.1, 0.4, 3), rng.uniform(-math.pi, math.pi))
             for i in range(40)}
    boxes["twin"] = boxes["b7"]  # an exact tie: the first one wins, as in the full query
    sc = scene("local", ROOM, boxes)
    sd_all = SceneDistances(sc, tuple(sc.object_names))
    assert len(sd_all.objects) > CULL_MIN_OBJECTS
    for trial in range(60):
        P = rng.uniform([-3, -3, 0], [4, 3, 1.8], size=(11, 3))
        if trial % 3 == 0:  # one point inside a box
            P[0] = boxes[f"b{trial % 40}"][0]
        full = sd_all(P)
        c, sd_c = sd_all.closest(P)
        assert c == closest_object(full)
        np.testing.assert_allclose(sd_c, full[:, c], rtol=0, atol=1e-12)
    lb = sd_all.lower_bounds(P)
    assert np.all(lb <= sd_all(P).min(axis=0) + 1e-12) and np.isinf(lb).any()
