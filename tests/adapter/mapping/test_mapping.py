"""Environment mappings (paper Sec. 4): TPS, affine, identity, SpaceMapping, diagnostics.

Synthetic control points give known answers; the shipped pairs (mjcf_scenes) are checked at the
end when the scene loader is present.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from adapter.errors import MappingError
from adapter.mapping.diagnostics import (
    floor_samples,
    grid_in_polygon,
    jacobian_report,
    object_samples,
    points_in_polygon,
    polygon_signed_distance,
)
from adapter.mapping.space import (
    AffineMap,
    IdentityMap,
    Mapping,
    MappingConfig,
    SpaceMapping,
    TPSMap,
)
from adapter.motion.rotations import rotvec_to_mat

RNG_SEEDS = range(5)
ROOM = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])


def random_config(seed: int, n: int = 20, noise: float = 0.15) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    S = rng.uniform(-1.5, 1.5, (n, 3))
    return S, S + rng.normal(0.0, noise, (n, 3))


def similarity(seed: int) -> tuple[np.ndarray, float, np.ndarray]:
    rng = np.random.default_rng(100 + seed)
    R = rotvec_to_mat(rng.normal(size=3))
    return R, float(rng.uniform(0.6, 1.5)), rng.normal(size=3)


# --- control points, affine reproduction, scipy cross-check ---------------------------------


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", ["r2logr", "r"])
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_tps_interpolates_control_points(dim: int, kernel: str, seed: int) -> None:
    S, T = random_config(seed)
    m = TPSMap(S, T, dim=dim, kernel=kernel)
    out = m.map(S)
    np.testing.assert_allclose(out[:, :dim], T[:, :dim], atol=1e-9, rtol=0)
    for i in range(len(S)):
        np.testing.assert_allclose(m.map_point(S[i])[:dim], T[i, :dim], atol=1e-9, rtol=0)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_tps_reproduces_similarity_everywhere(seed: int) -> None:
    R, s, t = similarity(seed)
    S, _ = random_config(seed, n=15)
    T = s * S @ R.T + t
    m = TPSMap(S, T, dim=3)
    assert np.abs(m.weights).max() < 1e-9  # no bending at all
    P = np.random.default_rng(seed).uniform(-4.0, 4.0, (500, 3))  # inside and far outside
    np.testing.assert_allclose(m.map(P), s * P @ R.T + t, atol=1e-9, rtol=0)
    np.testing.assert_allclose(m.jacobian(P), np.broadcast_to(s * R, (500, 3, 3)), atol=1e-9)
    # the 2-D floor map reproduces a planar similarity and keeps the height
    c, sn = np.cos(0.7), np.sin(0.7)
    R2 = np.array([[c, -sn], [sn, c]])
    T2 = S.copy()
    T2[:, :2] = 1.3 * S[:, :2] @ R2.T + [0.4, -0.2]
    f = TPSMap(S, T2, dim=2)
    out = f.map(P)
    np.testing.assert_allclose(out[:, :2], 1.3 * P[:, :2] @ R2.T + [0.4, -0.2], atol=1e-9)
    np.testing.assert_array_equal(out[:, 2], P[:, 2])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel,scipy_kernel", [("r2logr", "thin_plate_spline"),
                                                 ("r", "linear")])
@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_tps_matches_scipy_rbf(dim: int, kernel: str, scipy_kernel: str, seed: int) -> None:
    S, T = random_config(seed, n=8 + 7 * seed, noise=0.3)
    m = TPSMap(S, T, dim=dim, kernel=kernel)
    ref = RBFInterpolator(S[:, :dim], T[:, :dim], kernel=scipy_kernel, degree=1, smoothing=0.0)
    P = np.random.default_rng(seed + 7).uniform(-3.0, 3.0, (400, 3))
    np.testing.assert_allclose(m.map(P)[:, :dim], ref(P[:, :dim]), atol=1e-9, rtol=0)


def test_tps_smoothing_matches_scipy_and_stops_interpolating() -> None:
    S, T = random_config(3, n=25, noise=0.3)
    m = TPSMap(S, T, dim=3, alpha=0.05)
    ref = RBFInterpolator(S, T, kernel="thin_plate_spline", degree=1, smoothing=0.05)
    P = np.random.default_rng(1).uniform(-2.0, 2.0, (200, 3))
    np.testing.assert_allclose(m.map(P), ref(P), atol=1e-9, rtol=0)
    assert np.abs(m.map(S) - T).max() > 1e-3


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kernel", ["r2logr", "r"])
def test_jacobian_matches_finite_differences(dim: int, kernel: str) -> None:
    S, T = random_config(11, n=20, noise=0.3)
    m = TPSMap(S, T, dim=dim, kernel=kernel)
    P = np.random.default_rng(5).uniform(-2.0, 2.0, (50, 3))
    h = 1e-6
    fd = np.stack([(m.map(P + h * e) - m.map(P - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(m.jacobian(P), fd, atol=1e-6, rtol=0)
    if dim == 2:
        J = m.jacobian(P)
        np.testing.assert_array_equal(J[:, 2], np.tile([0.0, 0.0, 1.0], (50, 1)))
        np.testing.assert_array_equal(J[:, :2, 2], 0.0)
    # at a control point the r^2 ln r kernel is smooth: the analytic Jacobian is still right
    if kernel == "r2logr":
        fd0 = np.stack([(m.map(S[:1] + h * e) - m.map(S[:1] - h * e)) / (2 * h)
                        for e in np.eye(3)], axis=-1)
        np.testing.assert_allclose(m.jacobian(S[:1]), fd0, atol=1e-5, rtol=0)


def test_affine_and_identity_share_the_interface() -> None:
    R, s, t = similarity(2)
    S, _ = random_config(2, n=10)
    T = s * S @ R.T + t
    P = np.random.default_rng(0).uniform(-3, 3, (30, 3))
    a = AffineMap(S, T, dim=3)
    assert a.residual < 1e-12
    np.testing.assert_allclose(a.map(P), s * P @ R.T + t, atol=1e-12)
    np.testing.assert_allclose(a.jacobian(P)[7], s * R, atol=1e-12)
    ident = IdentityMap()
    np.testing.assert_array_equal(ident.map(P), P)
    np.testing.assert_array_equal(ident.jacobian(P)[3], np.eye(3))
    for m in (a, ident, TPSMap(S, T)):
        assert isinstance(m, Mapping)
        assert m.map(P).shape == (30, 3) and m.jacobian(P).shape == (30, 3, 3)
        np.testing.assert_allclose(m.map_point(P[4]), m.map(P)[4], atol=1e-12)


def test_affine_is_least_squares_fit() -> None:
    S, T = random_config(4, n=30, noise=0.2)
    a = AffineMap(S, T, dim=3)
    X = np.hstack([np.ones((30, 1)), S])
    W, *_ = np.linalg.lstsq(X, T, rcond=None)
    np.testing.assert_allclose(a.map(S), X @ W, atol=1e-12)
    assert 0.05 < a.residual < 0.5  # noise 0.2 per axis is not followed by an affine map


def test_floor_map_keeps_query_height() -> None:
    S = np.array([[0, 0, 0.3], [4, 0, 0.0], [4, 3, 1.0], [0, 3, 0.0], [2, 1.5, 0.7]])
    T = np.array([[0, 0, 0.0], [3, 0, 0.0], [3.2, 2.6, 0.0], [0, 2.4, 0.0], [1.4, 1.1, 5.0]])
    for m in (TPSMap(S, T, dim=2), AffineMap(S, T, dim=2), IdentityMap(dim=2)):
        P = np.array([[1.0, 1.0, 0.0], [2.0, 1.5, 0.93], [3.5, 0.2, 1.7]])
        np.testing.assert_array_equal(m.map(P)[:, 2], P[:, 2])
        assert m.map_point(P[1])[2] == 0.93
    # heights of the control points play no part in the floor fit
    f = TPSMap(S, T, dim=2)
    np.testing.assert_allclose(f.map(S)[:, :2], T[:, :2], atol=1e-12)
    g = TPSMap(S * [1, 1, 0], T * [1, 1, 0], dim=2)
    np.testing.assert_allclose(f.map(S), g.map(S), atol=1e-12)


# --- degenerate input --------------------------------------------------------------------


SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1.0]], float)


@pytest.mark.parametrize("case,dim,words", [
    ("duplicate", 3, "coincide"),
    ("coplanar", 3, "coplanar"),
    ("collinear", 2, "collinear"),
    ("too_few", 3, "at least 4"),
    ("too_few", 2, "at least 3"),
    ("nan_source", 3, "not finite"),
    ("nan_target", 2, "not finite"),
    ("count", 3, "5 source but 4 target"),
    ("shape", 3, "expected (N, 3)"),
])
@pytest.mark.parametrize("cls", [TPSMap, AffineMap])
def test_degenerate_inputs_raise_mapping_error(case: str, dim: int, words: str, cls: type) -> None:
    S, T = SQUARE.copy(), SQUARE.copy() * 1.1
    if case == "duplicate":
        S[3] = S[1]
    elif case == "coplanar":
        S[4, 2] = 0.0
    elif case == "collinear":
        S = np.column_stack([np.linspace(0, 1, 5), np.linspace(0, 2, 5), np.arange(5.0)])
    elif case == "too_few":
        S, T = S[:dim], T[:dim]
    elif case == "nan_source":
        S[2, 1] = np.nan
    elif case == "nan_target":
        T[0, 0] = np.inf
    elif case == "count":
        T = T[:4]
    elif case == "shape":
        S = S[:, :1]
    with pytest.raises(MappingError) as ei:
        cls(S, T, dim=dim, name="chair1")
    msg = str(ei.value)
    assert words in msg and "chair1" in msg and "\n" not in msg


def test_bad_options_raise_mapping_error() -> None:
    with pytest.raises(MappingError, match="kernel"):
        TPSMap(SQUARE, SQUARE, kernel="gauss")  # type: ignore[arg-type]
    with pytest.raises(MappingError, match="alpha"):
        TPSMap(SQUARE, SQUARE, alpha=-1.0)
    with pytest.raises(MappingError, match="method"):
        MappingConfig(method="spline")  # type: ignore[arg-type]


def test_condition_number_grows_as_points_approach() -> None:
    S = SQUARE.copy()
    conds = []
    for gap in (1e-1, 1e-3, 1e-5):
        S2 = np.vstack([S, S[4] + [gap, 0.0, 0.0]])
        conds.append(TPSMap(S2, S2 * 1.1).condition)
    assert conds[0] < conds[1] < conds[2]
    assert conds[2] > 1e8 and np.isfinite(conds[2])


# --- diagnostics -------------------------------------------------------------------------


def room_points(interior: np.ndarray) -> np.ndarray:
    return np.vstack([np.column_stack([ROOM, np.zeros(4)]), interior])


def test_swapped_control_points_are_a_foldover() -> None:
    S = room_points(np.array([[1.5, 1.5, 0.0], [2.5, 1.5, 0.0]]))
    T = S.copy()
    T[[4, 5]] = T[[5, 4]]
    rep = jacobian_report(TPSMap(S, T, dim=2), floor_samples(ROOM, 0.05), "floor")
    assert rep.foldover and rep.min_det < 0 and 0.0 < rep.foldover_fraction < 1.0
    # the worst fold is between the two swapped points
    assert abs(rep.worst[0] - 2.0) < 0.3 and abs(rep.worst[1] - 1.5) < 0.3
    ok = jacobian_report(TPSMap(S, S * [1.2, 0.9, 1], dim=2), floor_samples(ROOM, 0.05), "floor")
    assert not ok.foldover and ok.min_det == pytest.approx(1.08, abs=1e-9)
    assert ok.max_det == pytest.approx(1.08, abs=1e-9)


def test_object_foldover_in_3d() -> None:
    lo, hi = np.zeros(3), np.array([0.6, 0.6, 1.0])
    corners = np.array([[x, y, z] for x in (0, .6) for y in (0, .6) for z in (0, 1.0)])
    S = np.vstack([corners, [[0.2, 0.3, 0.5], [0.4, 0.3, 0.5]]])
    T = S.copy()
    T[[8, 9]] = T[[9, 8]]
    samples = object_samples(np.stack([lo, hi]), 0.3, 0.05)
    bad = jacobian_report(TPSMap(S, T, dim=3), samples, "box")
    good = jacobian_report(TPSMap(S, S * 1.1, dim=3), samples, "box")
    assert bad.foldover and not good.foldover
    assert good.min_det == pytest.approx(1.331, abs=1e-9)
    assert samples[:, 2].min() >= 0.0 and samples[:, 0].min() == pytest.approx(-0.3)


def test_grid_sampling_inside_polygon() -> None:
    L = np.array([[0, 0], [4, 0], [4, 2], [2, 2], [2, 4], [0, 4]], float)  # L-shape, area 12
    pts = grid_in_polygon(L, 0.1)
    assert len(pts) * 0.01 == pytest.approx(12.0, rel=0.05)
    assert not points_in_polygon(np.array([[3.0, 3.0]]), L)[0]
    assert points_in_polygon(np.array([[1.0, 3.0], [3.0, 1.0]]), L).all()
    q = np.array([[1.0, 3.0], [3.0, 3.0], [5.0, 1.0], [1.0, 0.5], [5.0, 5.0]])
    np.testing.assert_allclose(polygon_signed_distance(q, L),
                               [-1.0, 1.0, 1.0, -0.5, np.sqrt(10.0)], atol=1e-12)


# --- SpaceMapping on a synthetic pair ----------------------------------------------------


@dataclass
class FakeObject:
    aabb: np.ndarray


@dataclass
class FakeScene:
    room: np.ndarray
    objects: dict[str, FakeObject] = field(default_factory=dict)


@dataclass
class FakePair:
    """Duck-typed stand-in for mjcf_scenes' SpacePair (control_point_pairs, rooms, aabbs)."""

    name: str
    local: FakeScene
    remote: FakeScene
    cps: dict[str, tuple[np.ndarray, np.ndarray]]

    @property
    def object_names(self) -> tuple[str, ...]:
        return tuple(k for k in self.cps if k != "floor")

    def control_point_pairs(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        return self.cps[key]


def fake_pair(scale: float = 0.8) -> FakePair:
    box = np.array([[x, y, z] for x in (1.0, 1.6) for y in (1.0, 1.6) for z in (0.0, 0.9)])
    box_r = box.copy()
    box_r[:, :2] = box[:, :2] * scale + [0.1, 0.0]
    floor_s = room_points(np.column_stack([box[::2, :2], np.zeros(4)]))
    floor_t = floor_s * [scale, scale, 0] + [0.0, 0.0, 0.0]
    floor_t[4:, :2] = box_r[::2, :2]
    return FakePair(
        "fake",
        FakeScene(ROOM, {"box": FakeObject(np.stack([box.min(0), box.max(0)]))}),
        FakeScene(ROOM * scale, {"box": FakeObject(np.stack([box_r.min(0), box_r.max(0)]))}),
        {"floor": (floor_s, floor_t), "box": (box, box_r)},
    )


@pytest.mark.parametrize("method", ["tps", "affine", "naive"])
def test_space_mapping_from_pair(method: str) -> None:
    pair = fake_pair()
    sm = SpaceMapping.from_pair(pair, method=method)
    assert set(sm.objects) == {"box"} and sm.floor.dim == 2 and sm.objects["box"].dim == 3
    S, T = pair.control_point_pairs("box")
    if method != "naive":
        np.testing.assert_allclose(sm.map_object("box", S), T, atol=1e-9)
        Sf, Tf = pair.control_point_pairs("floor")
        np.testing.assert_allclose(sm.map_floor(Sf)[:, :2], Tf[:, :2], atol=1e-9 if
                                   method == "tps" else 0.1)
    else:
        np.testing.assert_array_equal(sm.map_object("box", S), S)
    inv = SpaceMapping.from_pair(pair, method=method, inverse=True)
    assert inv.inverse
    if method != "naive":
        np.testing.assert_allclose(inv.map_object("box", T), S, atol=1e-9)
    rt = sm.roundtrip_report(pair, grid=0.1)
    assert rt.floor.max_m < (0.05 if method == "tps" else 0.02)
    assert rt.objects["box"].max_m < 1e-9  # the box moves rigidly: every map inverts exactly
    diag = sm.diagnose(pair, grid=0.1)
    assert not diag.foldover and diag.floor.n_samples > 1000
    # corners map to corners and the walls stay straight for every method but the naive copy
    if method == "naive":
        assert diag.floor_outside_fraction > 0.2 and diag.floor_outside_max_m > 0.5
    else:
        assert diag.floor_outside_max_m < (0.05 if method == "tps" else 0.1)
    with pytest.raises(MappingError, match="no mapping for object 'sofa'"):
        sm.map_object("sofa", S)


def test_space_mapping_degenerate_pair_names_pair_and_object() -> None:
    pair = fake_pair()
    S, T = pair.cps["box"]
    flat = S.copy()
    flat[:, 2] = 0.45  # all on one plane, made distinct by a shift along x
    flat[:, 0] += 0.05 * np.arange(len(S))
    pair.cps["box"] = (flat, T)
    with pytest.raises(MappingError, match=r"pair 'fake': TPS 3-D map 'box'.*coplanar"):
        SpaceMapping.from_pair(pair)


# --- shipped pairs (needs mjcf_scenes.loader) ---------------------------------------------

HAVE_SCENES = importlib.util.find_spec("mjcf_scenes.loader") is not None
needs_scenes = pytest.mark.skipif(not HAVE_SCENES, reason="mjcf_scenes.loader not written yet")


def _shipped() -> tuple[str, ...]:
    if not HAVE_SCENES:
        return ()
    from mjcf_scenes.loader import shipped_pairs

    return shipped_pairs()


@needs_scenes
@pytest.mark.parametrize("name", _shipped() or ["office", "lounge", "corridor"])
@pytest.mark.parametrize("method", ["tps", "affine"])
def test_shipped_pairs_have_no_foldover(name: str, method: str) -> None:
    from mjcf_scenes.loader import load_pair

    pair = load_pair(name)
    sm = SpaceMapping.from_pair(pair, method=method)
    assert set(sm.objects) == set(pair.object_names)
    diag = sm.diagnose(pair, grid=0.1)
    assert not diag.foldover, [r for r in diag.reports if r.foldover]
    assert diag.max_condition < 1e12
    assert diag.floor.min_det > 0.0 and diag.floor.n_samples > 500
    # every control point lands on its remote twin (TPS interpolates)
    if method == "tps":
        sm = SpaceMapping.from_pair(pair)
        for key in ("floor", *pair.object_names):
            S, T = pair.control_point_pairs(key)
            m = sm.floor if key == "floor" else sm.objects[key]
            np.testing.assert_allclose(m.map(S)[:, : m.dim], T[:, : m.dim], atol=1e-9)


def corridor_path(pair: object, n: int = 801, z: float = 0.5) -> np.ndarray:
    """The straight local walk through the gap between the two obstacles, along the corridor.

    Axis: the long side of the local room's bounding box; lateral position: the midpoint of the
    two obstacles' centres; height ``z`` (mid-height of the cabinets; the floor map keeps it).
    """
    room = pair.local.room  # type: ignore[attr-defined]
    lo, hi = room.min(axis=0), room.max(axis=0)
    axis = int(np.argmax(hi - lo))
    a, b = (o.aabb.mean(axis=0) for o in pair.local.objects.values())  # type: ignore[attr-defined]
    P = np.empty((n, 3))
    P[:, axis] = np.linspace(lo[axis], hi[axis], n)
    P[:, 1 - axis] = 0.5 * (a[1 - axis] + b[1 - axis])
    P[:, 2] = z
    return P


def clearance(pair: object, Q: np.ndarray) -> np.ndarray:
    """Signed distance (M,) of remote points to the closest remote obstacle (m)."""
    objs = pair.remote.objects.values()  # type: ignore[attr-defined]
    return np.min([o.signed_distance(Q) for o in objs], axis=0)


BODY_RADIUS = 0.1  # m: a walking body's half-width around its root path


@needs_scenes
def test_corridor_tps_path_clears_remote_obstacles() -> None:
    """Paper Fig. 13 (TPS side): the mapped walk through the gap keeps a body radius clear."""
    from mjcf_scenes.loader import load_pair

    pair = load_pair("corridor")
    P = corridor_path(pair)
    assert clearance_local(pair, P).min() > BODY_RADIUS  # the user's walk is clear to begin with
    Q = SpaceMapping.from_pair(pair, method="tps").map_floor(P)
    np.testing.assert_array_equal(Q[:, 2], P[:, 2])
    assert clearance(pair, Q).min() > BODY_RADIUS
    # the naive copy of the walk is not clear in the remote corridor: the mapping does the work
    assert clearance(pair, P).min() < clearance(pair, Q).min()


@needs_scenes
def test_corridor_affine_path_hits_remote_obstacle() -> None:
    """Paper Fig. 13 (Jo et al. side): one affine warp sends the same walk into an obstacle."""
    from mjcf_scenes.loader import load_pair

    pair = load_pair("corridor")
    Q = SpaceMapping.from_pair(pair, method="affine").map_floor(corridor_path(pair))
    assert clearance(pair, Q).min() < 0.0


def clearance_local(pair: object, P: np.ndarray) -> np.ndarray:
    """Signed distance (M,) of local points to the closest local obstacle (m)."""
    objs = pair.local.objects.values()  # type: ignore[attr-defined]
    return np.min([o.signed_distance(P) for o in objs], axis=0)
