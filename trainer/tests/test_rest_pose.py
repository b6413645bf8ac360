"""The rest pose of silence agrees between the trainer and the Rust side.

The synthetic corpus rests in `poses.rest_params()`; the page idles around the same pose, which
Rust keeps as `gesture_model::rest_pose::REST_POSE`. Both sides are checked against
`crates/gesture-model/assets/rest_pose.json` (the Rust side by its own unit test), so a change to
either one fails a test until the other follows.
"""

import json
from pathlib import Path

import numpy as np

from gesticulate_trainer import skeleton
from gesticulate_trainer.synth import poses

ASSET = (
    Path(__file__).resolve().parents[2] / "crates" / "gesture-model" / "assets" / "rest_pose.json"
)


def test_trainer_rest_pose_matches_the_shared_asset():
    asset = json.loads(ASSET.read_text())["joints"]
    ours = poses.params_to_rotvecs(poses.rest_params()[None])[0]
    assert list(asset) == list(skeleton.MODEL_JOINTS)
    for j, name in enumerate(skeleton.MODEL_JOINTS):
        np.testing.assert_allclose(asset[name], ours[j], atol=1e-6, err_msg=name)


def test_rest_pose_has_the_arms_down():
    rotvecs = poses.params_to_rotvecs(poses.rest_params()[None])[0]
    arm = rotvecs[skeleton.model_joint_index("LeftArm")]
    # A T-pose would be the identity; hanging arms are a turn of well over 60 degrees.
    assert np.degrees(np.linalg.norm(arm)) > 60.0
