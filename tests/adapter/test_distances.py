"""The compiled signed distances (adapter.distances) against the numpy reference of mjcf_scenes and
known answers, and the whole adapter on the compiled path against the all-numpy path."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from adapter.adapter import Adapter
from adapter.config import AdapterConfig
from adapter.distances import compile_geoms
from adapter.mapping.space import SpaceMapping
from adapter.motion.roles import roles_for
from adapter.refine import scene_tip_depths, tip_depths
from adapter.targets import SceneDistances, closest_object, surface_normals
from mjcf_scenes.scene import Geom, Scene, SceneObject
from tests.adapter.numpy_reference import NumpyTPS
from tests.adapter.rooms import ROOM, rz


def _rot(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _random_scene(rng: np.random.Generator, n: int) -> Scene:
    """n objects of 1-3 random primitive geoms each (every kind, any orientation)."""
    objects = {}
    for i in range(n):
        c = rng.uniform([-2.5, -2.5, 0.2], [3.5, 2.5, 1.0])
        geoms = []
        for j in range(int(rng.integers(1, 4))):
            kind = ("box", "sphere", "capsule", "cylinder")[(i + j) % 4]
            size = rng.uniform(0.05, 0.4, 3)
            geoms.append(Geom(kind, c + rng.uniform(-0.3, 0.3, 3), _rot(rng), size,
                              name=f"o{i}.{j}"))
        objects[f"o{i}"] = SceneObject(f"o{i}", c, np.eye(3), tuple(geoms), kind="box")
    return Scene(None, "random", ROOM, 0.0, objects, {}, "")


def _points(rng: np.random.Generator, sc: Scene, m: int) -> np.ndarray:
    """Points in the room, a third of them on or inside a geom (its centre, nudged)."""
    P = rng.uniform([-3, -3, -0.1], [4, 3, 1.8], size=(m, 3))
    geoms = [g for o in sc.objects.values() for g in o.geoms]
    for i in range(0, m, 3):
        P[i] = geoms[i % len(geoms)].pos + rng.normal(0, 0.05, 3)
    return P


@pytest.mark.parametrize("seed", range(4))
def test_compiled_distances_equal_the_numpy_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    sc = _random_scene(rng, 12)
    names = sc.object_names
    fast = SceneDistances(sc, names)
    assert fast.geoms is not None
    for _ in range(20):
        P = _points(rng, sc, 11)
        ref = sc.signed_distance(P)  # numpy, one call for the whole scene
        np.testing.assert_allclose(fast(P), ref, rtol=0, atol=1e-12)
        c, sd_c = fast.closest(P)
        assert c == closest_object(ref)
        np.testing.assert_allclose(sd_c, ref[:, c], rtol=0, atol=1e-12)
        for k in (0, c):
            obj = fast.objects[k]
            np.testing.assert_allclose(obj.signed_distance(P), ref[:, k], rtol=0, atol=1e-12)
            n_ref = surface_normals(sc.objects[names[k]], P, ref[:, k])  # numpy differences
            np.testing.assert_allclose(surface_normals(obj, P, ref[:, k]), n_ref, atol=1e-9)
        d_ref = tip_depths(P, [sc.objects[n] for n in names], fast.tops, 0.0)  # no culling
        np.testing.assert_allclose(scene_tip_depths(fast, P), d_ref, rtol=0, atol=1e-12)


def test_compiled_box_known_answers() -> None:
    """A box of half sizes (0.5, 0.3, 0.4) at (1, 0, 0.4) turned 90 deg: distances, normals,
    depths by hand."""
    box = SceneObject("b", np.array([1.0, 0, 0.4]), rz(math.pi / 2),
                      (Geom("box", np.array([1.0, 0, 0.4]), rz(math.pi / 2),
                            np.array([0.5, 0.3, 0.4]), name="b"),), kind="box")
    sc = Scene(None, "s", ROOM, 0.0, {"b": box}, {}, "")
    fast = SceneDistances(sc, ("b",))
    # turned: extends 0.3 along x, 0.5 along y
    P = np.array([[1.5, 0.0, 0.4],    # 0.2 beyond the +x face
                  [1.0, 0.0, 0.4],    # the centre: 0.3 inside (nearest faces +-x)
                  [1.0, 0.9, 1.1],    # beyond the +y / top edge: hypot(0.4, 0.3)
                  [1.2, 0.1, 0.75]])  # 0.05 below the top, 0.1 from the +x face
    np.testing.assert_allclose(fast(P)[:, 0], [0.2, -0.3, 0.5, -0.05], atol=1e-12)
    n = fast.objects[0].forward_normals(P[[0, 2]], fast(P[[0, 2]])[:, 0], 1e-7)
    np.testing.assert_allclose(n, [[1, 0, 0], [0, 0.8, 0.6]], atol=1e-5)
    np.testing.assert_allclose(scene_tip_depths(fast, P), [-0.4, 0.3, -1.1, 0.05], atol=1e-12)


def test_meshes_and_opaque_objects_stay_on_the_numpy_path() -> None:
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    mesh = SceneObject("m", np.zeros(3), np.eye(3), (Geom("mesh", np.zeros(3), np.eye(3),
                                                          np.zeros(3), verts, faces, "m"),))
    assert compile_geoms([mesh]) is None
    assert compile_geoms([SimpleNamespace(signed_distance=lambda P: P[:, 2])]) is None


# ---------------------------------------------------------------- the adapter, both paths
class _Opaque:
    """An object known only by its signed distance and bounds (no geoms: not compiled)."""

    def __init__(self, o: SceneObject) -> None:
        self.signed_distance, self.aabb, self.top_z = o.signed_distance, o.aabb, o.top_z


def _numpy_pair(pair):
    def opaque(sc):
        return SimpleNamespace(objects={n: _Opaque(o) for n, o in sc.objects.items()},
                               floor_z=sc.floor_z, object_names=sc.object_names,
                               signed_distance=sc.signed_distance)
    return SimpleNamespace(object_names=pair.object_names, local=opaque(pair.local),
                           remote=opaque(pair.remote), name=pair.name)


@pytest.mark.parametrize("limb_clearance", [False, True])
def test_adapter_output_equals_the_numpy_path_on_a_cmu_clip(cmu_dir, limb_clearance) -> None:
    """07_01 walked through the office pair 0.25 m beside the table's long side (a hand over its
    edge): the compiled distances and maps give the poses of the numpy reference within 1e-9 m
    (float reordering)."""
    from adapter.motion.skeleton import Motion
    from bench.pipeline import default_clip, load_clip, place_clip

    _, pair = default_clip()
    placed = place_clip(load_clip(cmu_dir / "07_01.bvh"), pair).motion.slice(0, 240)
    walk = Motion(placed.skeleton, placed.fps, placed.root_pos + [0.0, 0.45, 0.0],
                  placed.rotations)
    roles = roles_for(walk.skeleton)
    cfg = AdapterConfig(limb_clearance=limb_clearance)
    mapping = SpaceMapping.from_pair(pair)
    ref_map = SimpleNamespace(floor=NumpyTPS(mapping.floor),
                              objects={n: NumpyTPS(m) for n, m in mapping.objects.items()})
    fast = Adapter(pair, walk.skeleton, roles, cfg, mapping=mapping)
    slow = Adapter(_numpy_pair(pair), walk.skeleton, roles, cfg, mapping=ref_map)
    assert fast.local_scene.geoms is not None and slow.local_scene.geoms is None
    a, da = fast.run(walk, return_diagnostics=True)
    b, db = slow.run(walk, return_diagnostics=True)
    assert max(float(d.importance.max()) for d in da) > 0.2  # objects in play
    assert [d.closest_object for d in da] == [d.closest_object for d in db]
    np.testing.assert_allclose(a.positions(), b.positions(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.rotations, b.rotations, rtol=0, atol=1e-9)


def test_offsets_along_mapped_normals_equal_the_linear_solve() -> None:
    """Fs + d J^-T n / |J^-T n| by cofactors = by numpy's solve; a singular J keeps n."""
    from adapter.targets import offset_along_mapped_normals

    rng = np.random.default_rng(5)
    K = 50
    Jf = np.eye(3) + 0.4 * rng.normal(size=(K, 3, 3))
    Jf[0] = [[1, 0, 0], [0, 1, 0], [1, 0, 0]]  # singular
    n = rng.normal(size=(K, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    Fs, d = rng.normal(size=(K, 3)), rng.uniform(0, 0.3, K)
    out = np.empty((K, 3))
    offset_along_mapped_normals(Fs, Jf, n, d, out)
    nb = np.linalg.solve(np.transpose(Jf[1:], (0, 2, 1)), n[1:, :, None])[:, :, 0]
    nb /= np.linalg.norm(nb, axis=1, keepdims=True)
    np.testing.assert_allclose(out[1:], Fs[1:] + d[1:, None] * nb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[0], Fs[0] + d[0] * n[0], atol=1e-15)


@pytest.mark.parametrize("falloff", ["cosine", "linear", "smoothstep", "inverse"])
def test_fused_targets_equal_the_python_path(falloff: str) -> None:
    """adapter.fast_targets on the office clip's frames (sitting, touching the table, walking)
    and on a pelvis turned to face up (no heading: the last one kept) = the step-by-step path."""
    from adapter.motion.rotations import rotvec_to_quat
    from adapter.motion.skeleton import Frame
    from bench.pipeline import default_clip

    clip, pair = default_clip()
    m = clip.motion
    cfg = AdapterConfig(falloff=falloff)
    ad = Adapter(pair, m.skeleton, roles_for(m.skeleton), cfg)
    fast = ad.fast_targets
    assert fast is not None
    frames = [m.frame(i) for i in range(0, len(m), 37)]
    up = m.frame(100)
    q = up.rotations.copy()
    axis = np.cross(ad.joints.fwd_local, [0.0, 0.0, 1.0])
    q[ad.joints.root] = rotvec_to_quat(axis / np.linalg.norm(axis) * math.pi / 2)  # faces up
    frames.append(Frame(up.root_pos, q))
    seen_clearance = seen_no_heading = False
    for fr in frames:
        for use_fast in (True, False):
            ad._last_heading = np.array([0.6, 0.8])
            ad.fast_targets = fast if use_fast else None
            flags: list[str] = []
            key = ad._user_pose(fr)
            got = ad._targets(key, flags)
            if use_fast:
                a, fa = got, flags
            else:
                b, fb = got, flags
        assert fa == fb and a[0] == b[0]
        for x, y in zip(a[1:], b[1:], strict=True):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
        seen_clearance |= bool(np.any(a[1][1:] > 0))
        seen_no_heading |= "no_heading" in fa
    assert seen_clearance and seen_no_heading
