"""BVH reading and writing: round trips on a real CMU file and on the Takeuchi hierarchy."""

from pathlib import Path

import numpy as np
import pytest
from conftest import find_shared_asset

from gesticulate_trainer import bvh, rotations, skeleton


def need(name: str) -> Path:
    return find_shared_asset(f"motion/{name}")


def test_reads_cmu_pirouette():
    clip = bvh.read_bvh(need("cmu_pirouette.bvh"))
    assert clip.frame_count == 592
    assert clip.frame_time_s == pytest.approx(1 / 120, rel=1e-4)
    assert clip.joints[0].name == "hip"
    assert clip.joints[0].channels[:3] == ["Xposition", "Yposition", "Zposition"]
    assert clip.joints[0].rotation_order == "ZYX"
    assert clip.joints[1].rotation_order == "ZXY"
    assert clip.motion.shape[1] == sum(len(j.channels) for j in clip.joints)
    np.testing.assert_allclose(clip.motion[0, :3], [15.3137, 84.8855, 152.037])


def test_cmu_round_trip_is_exact_to_the_written_precision(tmp_path):
    clip = bvh.read_bvh(need("cmu_pirouette.bvh"))
    out = tmp_path / "copy.bvh"
    bvh.write_bvh(out, clip)
    again = bvh.read_bvh(out)
    assert [j.name for j in again.joints] == [j.name for j in clip.joints]
    assert [j.parent for j in again.joints] == [j.parent for j in clip.joints]
    assert [j.channels for j in again.joints] == [j.channels for j in clip.joints]
    for a, b in zip(again.joints, clip.joints, strict=True):
        np.testing.assert_allclose(a.offset_cm, b.offset_cm, atol=1e-6)
        assert len(a.end_offsets_cm) == len(b.end_offsets_cm)
    assert again.frame_time_s == pytest.approx(clip.frame_time_s, abs=1e-8)
    np.testing.assert_allclose(again.motion, clip.motion, atol=5e-7)


@pytest.mark.parametrize("name", ["takeuchi_hierarchy_full.txt", "takeuchi_hierarchy_upper.txt"])
def test_takeuchi_hierarchy_round_trip_with_motion(tmp_path, name):
    hierarchy = bvh.read_bvh(need(name), require_motion=False)
    assert hierarchy.frame_count == 0
    assert all(j.rotation_order == "ZXY" for j in hierarchy.joints)
    rng = np.random.default_rng(0)
    hierarchy.motion = rng.uniform(-90, 90, size=(24, hierarchy.motion.shape[1]))
    hierarchy.frame_time_s = 1 / 24
    out = tmp_path / "takeuchi.bvh"
    bvh.write_bvh(out, hierarchy)
    again = bvh.read_bvh(out)
    np.testing.assert_allclose(again.motion, hierarchy.motion, atol=5e-7)
    assert again.fps == pytest.approx(24.0)


def test_full_takeuchi_hierarchy_matches_the_trainer_skeleton():
    full = bvh.read_bvh(need("takeuchi_hierarchy_full.txt"), require_motion=False)
    assert len(full.joints) == 51
    assert bvh.map_model_joints(full) == [full.joint_index(n) for n in skeleton.MODEL_JOINTS]
    assert not bvh.faces_plus_z(full)
    for joint in skeleton.SKELETON:
        np.testing.assert_allclose(
            full.joints[full.joint_index(joint.name)].offset_cm, joint.offset_cm, atol=1e-6
        )
    # The hand's end is the tip of the middle finger.
    for side in ("Left", "Right"):
        chain = [f"{side}HandMiddle{k}" for k in (1, 2, 3)]
        tip = sum(full.joints[full.joint_index(n)].offset_cm for n in chain)
        tip = tip + full.joints[full.joint_index(chain[-1])].end_offsets_cm[0]
        ours = skeleton.SKELETON[skeleton.SKELETON_INDEX[f"{side}Hand"]].end_cm
        np.testing.assert_allclose(tip, ours, atol=1e-4)


def test_model_motion_round_trips_through_bvh(tmp_path):
    rng = np.random.default_rng(1)
    motion = rng.normal(scale=0.8, size=(40, 12, 3))
    out = tmp_path / "model.bvh"
    bvh.write_bvh(out, bvh.model_motion_to_bvh(motion, 1 / 20))
    again = bvh.model_rotvecs(bvh.read_bvh(out))
    # Compare rotations (a rotation vector near pi may flip sign); 6 decimals of degrees.
    ma, mb = rotations.rotvec_to_matrix(motion), rotations.rotvec_to_matrix(again)
    np.testing.assert_allclose(ma, mb, atol=1e-6)


BAD_CASES = {
    "truncated": ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n", "unexpected end of file"),
    "unknown channel": (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Wrotation\n}\nMOTION\nFrames: 0\n"
        "Frame Time: 0.05\n",
        "unknown channel 'Wrotation'",
    ),
    "zero frame time": (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n"
        "Frame Time: 0\n1\n",
        "wrong frame time",
    ),
    "short frame": (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation Yrotation\n}\nMOTION\n"
        "Frames: 2\nFrame Time: 0.05\n1 2\n3\n",
        "frame 1 has 1 values",
    ),
    "frame count": (
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 3\n"
        "Frame Time: 0.05\n1\n",
        "header says 3 frames",
    ),
    "no motion": ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\n}\n", "no MOTION"),
    "not bvh": ("hello", "expected 'HIERARCHY'"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_files_give_errors_naming_the_file(tmp_path, case):
    text, message = BAD_CASES[case]
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(bvh.BvhError, match=message) as info:
        bvh.read_bvh(path)
    assert str(path) in str(info.value)


def test_missing_model_joint_is_named(tmp_path):
    text = bvh.format_bvh(bvh.model_motion_to_bvh(np.zeros((2, 12, 3))))
    path = tmp_path / "palm.bvh"
    path.write_text(text.replace("JOINT LeftHand", "JOINT LeftPalm"))
    with pytest.raises(bvh.BvhError, match="joints missing from the skeleton: LeftHand"):
        bvh.model_rotvecs(bvh.read_bvh(path))


def test_cmu_names_map_by_alias_and_face_plus_z():
    clip = bvh.read_bvh(need("cmu_pirouette.bvh"))
    names = [clip.joints[i].name for i in bvh.map_model_joints(clip)]
    assert names[:4] == ["abdomen", "chest", "neck", "head"]
    assert names[5] == "lShldr" and names[11] == "rHand"
    assert bvh.faces_plus_z(clip)
    motion = bvh.model_rotvecs(clip)
    assert motion.shape == (592, 12, 3) and np.all(np.isfinite(motion))


def _with_spine2(angle_deg: float) -> tuple[bvh.Bvh, np.ndarray]:
    """The model skeleton with an extra joint Spine2 between Spine1 and its children."""
    rng = np.random.default_rng(6)
    motion = rng.normal(scale=0.5, size=(3, 12, 3))
    clip = bvh.model_motion_to_bvh(motion)
    spine1 = clip.joint_index("Spine1")
    extra = bvh.BvhJoint("Spine2", spine1, np.zeros(3), ["Zrotation", "Xrotation", "Yrotation"])
    joints = clip.joints[: spine1 + 1] + [extra] + clip.joints[spine1 + 1 :]
    for joint in joints[spine1 + 2 :]:
        joint.parent += 1 if joint.parent > spine1 else 0
        if joint.parent == spine1:
            joint.parent = spine1 + 1
    cut = 3 * (spine1 + 1)
    values = np.tile([0.0, angle_deg, 0.0], (3, 1))
    clip.motion = np.concatenate([clip.motion[:, :cut], values, clip.motion[:, cut:]], axis=1)
    clip.joints = joints
    return clip, motion


def test_intermediate_joints_fold_into_the_mapped_child():
    plain, motion = _with_spine2(0.0)
    np.testing.assert_allclose(
        rotations.rotvec_to_matrix(bvh.model_rotvecs(plain)),
        rotations.rotvec_to_matrix(motion),
        atol=1e-6,
    )
    bent, motion = _with_spine2(30.0)
    got = rotations.rotvec_to_matrix(bvh.model_rotvecs(bent))
    want = rotations.rotvec_to_matrix(motion)
    turn = rotations.euler_to_matrix(np.array([0.0, 30.0, 0.0]), "ZXY")
    for name in ("Neck", "LeftShoulder", "RightShoulder"):
        j = skeleton.model_joint_index(name)
        np.testing.assert_allclose(got[:, j], turn @ want[:, j], atol=1e-6)
    for name in ("Spine", "Spine1", "Head", "LeftArm"):
        j = skeleton.model_joint_index(name)
        np.testing.assert_allclose(got[:, j], want[:, j], atol=1e-6)
