"""Clip sanity report on the real CMU clips (turns, sits, the 75_20 defect), frame-rate
consistency, injected defects with known frames, and the convert/inspect commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from adapter.motion.rotations import rotvec_to_quat
from adapter.motion.skeleton import Motion, end_site_positions, fk
from bench.clips.sanity import ClipInfo, ground_motion, inspect_motion, load_clip

CMU_UNIT_M = (1 / 0.45) * 2.54 / 100
# README: root heading change start -> end, + = toward file +X = the subject's left.
HEADINGS = {"16_17": 99, "16_18": 97, "16_19": -102, "16_20": -90,
            "16_11": 36, "16_12": 33, "16_13": -50, "16_14": -39}
# README: lowest hip height (file units above y = 0) and the seated phase (file frames).
SITS = {"75_17": (6.57, (19, 69)), "75_18": (8.84, (14, 54)), "75_20": (3.94, (40, 90))}


def _amc(cmu_dir: Path, trial: str) -> tuple[Motion, ClipInfo]:
    return load_clip(cmu_dir / f"{trial}.amc", asf=cmu_dir / "16.asf")


@pytest.fixture(scope="module")
def walk(cmu_dir: Path) -> tuple[Motion, ClipInfo]:
    return _amc(cmu_dir, "16_11")


@pytest.mark.parametrize("trial", sorted(HEADINGS))
def test_turning_clips_turn(cmu_dir: Path, trial: str) -> None:
    m, info = _amc(cmu_dir, trial)
    r = inspect_motion(m, info)
    assert r.heading_change_deg is not None
    assert abs(r.heading_change_deg - HEADINGS[trial]) < 10.0
    assert r.frames == len(m) and r.first_frame == 1 and r.fps == 120.0
    assert r.scale_m_per_unit == pytest.approx(CMU_UNIT_M)
    assert 3.0 < r.root_path_m < 4.5  # README: 3.03-4.25 m
    # clean walks: no flips, no impossible knees/elbows, no NaN; steps on the floor
    assert not [a for a in r.anomalies if a.kind in ("flip", "joint_range", "nan")]
    steps = r.contacts_of("foot_floor")
    assert len(steps) >= 5 and {e.joint for e in steps} == {"lfoot", "rfoot"}
    assert not r.contacts_of("sitting")


def test_ground_motion_puts_stance_feet_on_floor(walk: tuple[Motion, ClipInfo]) -> None:
    m, info = walk
    r = inspect_motion(m, info)
    g, off = ground_motion(m)
    assert off == pytest.approx(r.grounding_offset_m) and off == pytest.approx(-r.floor_z)
    assert abs(off) < 0.06  # CMU floors are off by a few cm at most
    np.testing.assert_allclose(g.root_pos[:, 2] - m.root_pos[:, 2], off, atol=1e-12)
    assert inspect_motion(g).floor_z == pytest.approx(0.0, abs=1e-9)
    # planted ankles of the grounded clip: a few cm above z = 0, never below
    pos, rot = fk(g.skeleton, g.root_pos, g.rotations)
    toes = end_site_positions(g.skeleton, rot, pos)
    for side in ("l", "r"):
        ankle = pos[:, g.skeleton.index(f"{side}foot")]
        speed = np.linalg.norm(np.gradient(ankle, axis=0), axis=1) * g.fps
        h = ankle[speed < 0.1, 2]
        assert 0.04 < np.median(h) < 0.10 and h.min() > 0.02
        tip = toes[g.skeleton.index(f"{side}toes")][:, 2]
        assert -0.01 < np.percentile(tip, 5) < 0.04


@pytest.mark.parametrize("clip", sorted(SITS))
def test_sits(cmu_dir: Path, clip: str) -> None:
    pytest.importorskip("adapter.motion.bvh")
    m, info = load_clip(cmu_dir / f"{clip}.bvh")
    assert info.first_frame == 1 and m.fps == pytest.approx(30.0, rel=1e-4)  # T-pose dropped
    r = inspect_motion(m, info)
    g, _ = ground_motion(m)
    skel = g.skeleton
    pelvis = g.root_pos[:, 2]
    lowest, (s0, s1) = SITS[clip]
    assert pelvis.min() == pytest.approx(lowest * CMU_UNIT_M, abs=0.02)
    assert r.pelvis_min_m == pytest.approx(pelvis.min(), abs=1e-9)
    sits = r.contacts_of("sitting")
    assert len(sits) == 1
    assert s0 - 15 <= sits[0].start and sits[0].end <= s1 + 15 and sits[0].end - sits[0].start > 20
    assert r.heading_change_deg is None  # sits in place: no direction of travel
    pos = g.positions()
    flips = r.anomalies_of("flip")
    if clip == "75_20":
        assert {e.joint for e in flips} == {"LeftFoot", "RightFoot"}
        for e in flips:  # README: frames 38-92, rotated 160-170 deg
            assert abs(e.start - 38) <= 3 and abs(e.end - 92) <= 3 and e.value > 120
        assert "38-92" in r.format()
        return
    assert not flips
    for name in ("LeftFoot", "RightFoot"):  # ankles stay on the floor (README y 1.26-1.49)
        h = pos[:, skel.index(name), 2]
        assert 0.05 < h.min() and h.max() < 0.10 and np.ptp(h) < 0.02


def _feet_lowest(m: Motion) -> np.ndarray:
    """(F, 2, 3): per foot, the lowest of ankle, toe joint and toe tip (CMU ASF names)."""
    pos, rot = fk(m.skeleton, m.root_pos, m.rotations)
    ends = end_site_positions(m.skeleton, rot, pos)
    out = []
    for side in ("l", "r"):
        a, t = m.skeleton.index(f"{side}foot"), m.skeleton.index(f"{side}toes")
        pts = np.stack([pos[:, a], pos[:, t], ends[t]], axis=1)
        out.append(pts[np.arange(len(m)), np.argmin(pts[..., 2], axis=1)])
    return np.stack(out, axis=1)


def _skate(m: Motion, contact_m: float = 0.05, span_s: float = 0.1) -> tuple[float, float]:
    """Skate of the feet: (mean horizontal speed m/s, fraction of frames faster than 0.5 m/s)
    over frames where a foot's lowest point is below ``contact_m``. Speed is a central
    difference over +-``span_s`` seconds, the same physical time at every frame rate."""
    f = _feet_lowest(m)
    k = max(1, round(span_s * m.fps))
    i = np.arange(len(m))
    hi, lo = np.minimum(i + k, len(m) - 1), np.maximum(i - k, 0)
    speed = np.linalg.norm(f[hi, :, :2] - f[lo, :, :2], axis=-1) / ((hi - lo) / m.fps)[:, None]
    contact = f[..., 2] < contact_m
    return float(speed[contact].mean()), float(np.mean((contact & (speed > 0.5)).any(axis=1)))


def _jerk(m: Motion, sigma_s: float = 0.05) -> float:
    """Mean joint jerk (m/s^3) after a Gaussian low-pass of sigma_s seconds: the same physical
    bandwidth at every frame rate (raw finite differences amplify capture noise by fps^3)."""
    p = gaussian_filter1d(m.positions(), sigma_s * m.fps, axis=0, mode="nearest")
    j = np.linalg.norm(np.diff(p, n=3, axis=0), axis=-1) * m.fps**3
    edge = int(0.25 * m.fps)
    return float(j[edge:-edge].mean())


@pytest.mark.parametrize("trial", ["16_11", "16_17"])
def test_30_and_120_fps_agree(cmu_dir: Path, trial: str) -> None:
    from adapter.motion.resample import resample

    m, _ = _amc(cmu_dir, trial)
    g, _ = ground_motion(m)
    low = resample(g, 30.0)
    assert len(low) == (len(g) - 1) // 4 + 1
    (v120, r120), (v30, r30) = _skate(g), _skate(low)
    assert v120 > 0.1 and r120 > 0.1  # neither is trivially zero
    assert abs(v30 - v120) / v120 < 0.10 and abs(r30 - r120) / r120 < 0.10
    j120, j30 = _jerk(g), _jerk(low)
    assert 10 < j120 < 1000
    assert abs(j30 - j120) / j120 < 0.10


# --- injected defects with known frames --------------------------------------------------------


def test_injected_defects_reported_at_their_frames(walk: tuple[Motion, ClipInfo]) -> None:
    m0, info = walk
    rot = m0.rotations.copy()
    root = m0.root_pos.copy()
    skel = m0.skeleton
    lt, rt = skel.index("ltibia"), skel.index("rtibia")
    # straight leg, identity hip/femur: rotating the shin about +x (the subject's left) by +a
    # swings it backwards = knee flexion; -a bends it forwards = hyperextension
    for j in (0, skel.index("lfemur"), skel.index("rfemur")):
        rot[100:110, j] = [1, 0, 0, 0]
        rot[300:310, j] = [1, 0, 0, 0]
    def flex_axis(tibia: int) -> np.ndarray:  # perpendicular to the thigh and to forward (-y)
        a = np.cross([0.0, -1.0, 0.0], skel.offsets[tibia])
        return a / np.linalg.norm(a)

    rot[100:110, lt] = rotvec_to_quat(np.radians(170) * flex_axis(lt))
    rot[300:310, rt] = rotvec_to_quat(np.radians(-30) * flex_axis(rt))
    rot[200, skel.index("head")] = rotvec_to_quat([np.pi * 0.9, 0, 0])  # one-frame flip
    root[400:403] = np.nan
    m = Motion(skel, m0.fps, root, rot, m0.source)
    r = inspect_motion(m, info)
    kinds = {(a.kind, a.joint, a.start, a.end) for a in r.anomalies}
    # file frames = index + 1 for AMC
    assert ("nan", "*", 401, 403) in kinds
    assert ("flip", "head", 201, 201) in kinds
    knee = [a for a in r.anomalies_of("joint_range") if a.joint == "ltibia"]
    assert [(a.start, a.end) for a in knee] == [(101, 110)] and knee[0].value == pytest.approx(170)
    hyper = [a for a in r.anomalies_of("joint_range") if a.joint == "rtibia"]
    assert [(a.start, a.end) for a in hyper] == [(301, 310)]
    assert hyper[0].value == pytest.approx(30) and "hyperextension" in hyper[0].detail
    # the injected knee is itself an abrupt jump; nothing else flips (NaN frames are held)
    assert {(a.joint, a.start, a.end) for a in r.anomalies_of("flip")} == {
        ("head", 201, 201), ("ltibia", 101, 110)}
    frozen = {a.joint for a in r.anomalies_of("frozen")}
    assert {"lhipjoint", "rhipjoint"} <= frozen and "ltibia" not in frozen
    d = json.loads(json.dumps(r.to_dict()))
    assert d["frames"] == len(m) and any(a["kind"] == "nan" for a in d["anomalies"])


def test_bone_drift_from_translation_channels(walk: tuple[Motion, ClipInfo]) -> None:
    m, info = walk
    clean = inspect_motion(m, info)
    assert not clean.anomalies_of("bone_drift")
    drifty = ClipInfo(info.path, "bvh", info.units, info.scale, 1, (), 0.03)
    r = inspect_motion(m, drifty)
    [e] = r.anomalies_of("bone_drift")
    assert e.value == pytest.approx(0.03) and (e.start, e.end) == (1, len(m))


# --- commands --------------------------------------------------------------------------------


def test_convert_and_inspect_commands(cmu_dir: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    bvh = pytest.importorskip("adapter.motion.bvh")
    from bench.cli import main

    out = tmp_path / "16_19_30.bvh"
    rc = main(["convert", str(cmu_dir / "16_19.amc"), "--asf", str(cmu_dir / "16.asf"),
               "--out", str(out), "--fps", "30"])
    assert rc == 0 and "103 frames at 30 fps (from 410 at 120 fps)" in capsys.readouterr().out
    b = bvh.read_bvh(out)
    m, _ = _amc(cmu_dir, "16_19")
    assert len(b) == 103 and b.fps == pytest.approx(30.0, rel=1e-6)
    np.testing.assert_allclose(b.positions(), m.slice(step=4).positions(), atol=1e-6)
    # BVH in, BVH out at another rate
    out2 = tmp_path / "back_120.bvh"
    assert main(["convert", str(out), "--out", str(out2), "--fps", "120"]) == 0
    assert len(bvh.read_bvh(out2)) == 4 * 102 + 1
    js = tmp_path / "r.json"
    assert main(["inspect", str(cmu_dir / "16_19.amc"), "--asf", str(cmu_dir / "16.asf"),
                 "--json", str(js)]) == 0
    text = capsys.readouterr().out
    assert "heading change -" in text and "(+ = left)" in text
    d = json.loads(js.read_text())
    assert abs(d["heading_change_deg"] + 102) < 10 and d["frames"] == 410
    bad = tmp_path / "bad.asf"
    bad.write_text((cmu_dir / "16.asf").read_text().replace("length 0.45", "length zero"))
    assert main(["inspect", str(cmu_dir / "16_19.amc"), "--asf", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{bad}:7: units length: non-numeric" in err
