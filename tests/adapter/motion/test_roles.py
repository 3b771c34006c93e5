"""Humanoid roles: presets picked from joint names, chains checked, helpful errors."""

from __future__ import annotations

import numpy as np
import pytest

from adapter.errors import RolesError
from adapter.motion.bvh import read_bvh
from adapter.motion.roles import KEY_JOINTS, PRESETS, Roles, roles_for, roles_from_mapping
from adapter.motion.skeleton import Skeleton, fk


def humanoid(names: dict[str, str], prefix: str = "", extra_spine: str | None = None,
             toes: bool = True) -> Skeleton:
    """A small T-pose humanoid (z up, facing -y) with the given role -> joint names."""
    j: list[tuple[str, str | None, tuple[float, float, float]]] = []

    def add(name: str, parent: str | None, off) -> None:
        j.append((prefix + name, None if parent is None else prefix + parent, off))

    add(names["root"], None, (0, 0, 0))
    spine = names["spine"]
    add(spine[0], names["root"], (0, 0, 0.1))
    for a, b in zip(spine[:-1], spine[1:], strict=True):
        add(b, a, (0, 0, 0.12))
    add(names["neck"], spine[-1], (0, 0, 0.15))
    add(names["head"], names["neck"], (0, 0, 0.1))
    for s, x in (("l", 1.0), ("r", -1.0)):
        clav = f"{s}clav_{names[s + 'shoulder']}"
        add(clav, spine[-1], (0.05 * x, 0, 0.1))
        add(names[s + "shoulder"], clav, (0.12 * x, 0, 0))
        add(names[s + "elbow"], names[s + "shoulder"], (0.28 * x, 0, 0))
        add(names[s + "hand"], names[s + "elbow"], (0.25 * x, 0, 0))
        add(names[s + "hip"], names["root"], (0.09 * x, 0, -0.05))
        add(names[s + "knee"], names[s + "hip"], (0, 0, -0.42))
        add(names[s + "foot"], names[s + "knee"], (0, 0, -0.42))
        if toes:
            add(names[s + "toe"], names[s + "foot"], (0, -0.12, -0.06))
    index = {n: i for i, (n, _, _) in enumerate(j)}
    return Skeleton(tuple(n for n, _, _ in j),
                    np.array([-1 if p is None else index[p] for _, p, _ in j]),
                    np.array([o for _, _, o in j], float))


def test_key_joints_and_limbs_follow_the_documented_order():
    sk = humanoid(PRESETS["mixamo"])
    r = roles_for(sk)
    assert KEY_JOINTS == ("root", "lhand", "rhand", "lfoot", "rfoot")
    assert [sk.names[i] for i in r.key_joints()] == ["Hips", "LeftHand", "RightHand",
                                                      "LeftFoot", "RightFoot"]
    assert r.key_joints().dtype.kind == "i"
    limbs = [tuple(sk.names[i] for i in limb) for limb in r.limbs()]
    assert limbs == [("LeftArm", "LeftForeArm", "LeftHand"), ("RightArm", "RightForeArm",
                                                               "RightHand"),
                     ("LeftUpLeg", "LeftLeg", "LeftFoot"), ("RightUpLeg", "RightLeg",
                                                            "RightFoot")]
    assert isinstance(r, Roles) and hash(r) == hash(roles_for(sk))  # frozen, hashable
    with pytest.raises(AttributeError):
        r.root = 3  # type: ignore[misc]


@pytest.mark.parametrize("prefix", ["", "mixamorig:", "mixamorig1:"])
def test_mixamo_names_with_or_without_prefix(prefix):
    sk = humanoid(PRESETS["mixamo"], prefix=prefix)
    r = roles_for(sk)
    assert r.preset == "mixamo"
    assert [sk.names[i] for i in r.spine] == [prefix + n for n in ("Spine", "Spine1", "Spine2")]
    assert r.toe is not None and sk.names[r.toe[1]] == prefix + "RightToeBase"


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_each_preset_recognised_on_a_synthetic_skeleton(preset):
    sk = humanoid(PRESETS[preset])
    r = roles_for(sk)
    assert r.preset == preset
    assert r.names(sk)["lhand"] == PRESETS[preset]["lhand"]
    # Geometry of the synthetic T-pose: left limbs at +x, legs below the root.
    rest = np.zeros((sk.n_joints, 4))
    rest[:, 0] = 1.0
    pos = fk(sk, np.zeros(3), rest)[0]
    assert pos[r.hand[0], 0] > 0.5 > -0.5 > pos[r.hand[1], 0]
    assert pos[r.foot[0], 2] == pytest.approx(-0.89)


def test_daz_figure_without_toes_has_toe_none():
    sk = humanoid(PRESETS["cmu_daz"], toes=False)
    r = roles_for(sk)
    assert r.preset == "cmu_daz" and r.toe is None
    assert "ltoe" not in r.names(sk)


def test_renamed_joints_are_found_by_synonyms_and_a_mapping_still_works():
    names = dict(PRESETS["cmu_daz"]) | {"lhip": "leftThigh", "rknee": "rightShin"}
    sk = humanoid(names)
    r = roles_for(sk)
    assert sk.names[r.hip[0]] == "leftThigh" and sk.names[r.knee[1]] == "rightShin"
    # With an explicit mapping the same skeleton works.
    r = roles_from_mapping(sk, names)
    assert r.preset == "custom" and sk.names[r.hip[0]] == "leftThigh"


def test_mapping_errors():
    m = dict(PRESETS["mixamo"])
    sk = humanoid(m)
    with pytest.raises(RolesError, match=r"lacks roles lhand"):
        roles_from_mapping(sk, {k: v for k, v in m.items() if k != "lhand"})
    with pytest.raises(RolesError, match=r"no joints Pelvis \(root\)"):
        roles_from_mapping(sk, m | {"root": "Pelvis"})
    with pytest.raises(RolesError, match=r"unknown roles tail"):
        roles_from_mapping(sk, m | {"tail": "Hips"})
    with pytest.raises(RolesError, match=r"spine must list 1 to 5"):
        roles_from_mapping(sk, m | {"spine": ()})
    # Elbow and hand swapped: the arm chain no longer descends the hierarchy.
    with pytest.raises(RolesError, match=r"left arm: joint 'LeftForeArm' does not descend "
                                         r"from 'LeftHand'"):
        roles_from_mapping(sk, m | {"lelbow": "LeftHand", "lhand": "LeftForeArm"})
    with pytest.raises(RolesError, match=r"both ltoe and rtoe"):
        roles_from_mapping(sk, {k: v for k, v in m.items() if k != "rtoe"})


def test_cmu_files_get_their_flavour(cmu_dir):
    for path in sorted(cmu_dir.glob("*.bvh")):
        m = read_bvh(path)
        r = roles_for(m.skeleton)
        n = r.names(m.skeleton)
        if path.name.startswith("75_"):
            assert r.preset == "cmu_motionbuilder", path.name
            assert n["spine"] == ("LowerBack", "Spine", "Spine1") and n["lhip"] == "LeftUpLeg"
            assert n["ltoe"] == "LeftToeBase"
        else:
            assert r.preset == "cmu_daz", path.name
            assert n["spine"] == ("abdomen", "chest") and n["lhip"] == "lThigh"
            assert r.toe is None  # these Daz files end the leg at lFoot's End Site
        # Standing frame 0: hands above hips, head above neck above the spine top.
        pos = m.positions()[0]
        # Every spine joint does work: the next trunk joint that is not on top of it lies a
        # vertebral segment (5-35 cm) above, so rotating it bends the trunk there.
        up = [*r.spine, r.neck, r.head]
        for k, j in enumerate(r.spine):
            gaps = [np.linalg.norm(pos[c] - pos[j]) for c in up[k + 1:]]
            first = next(g for g in gaps if g > 1e-6)
            assert 0.05 < first < 0.35, (path.name, m.skeleton.names[j], first)
        assert pos[r.head, 2] > pos[r.neck, 2] >= pos[r.spine[-1], 2] > pos[r.root, 2]
        assert np.all(pos[list(r.hand), 2] > pos[r.root, 2])
