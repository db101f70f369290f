"""The robot description: presets, the [robot] table and --robot, and the feature layout that follows it."""

from __future__ import annotations

import pytest

from workbench.errors import WorkbenchError
from workbench.ingest.config import IngestConfig, load_ingest_config
from workbench.ingest.features import FeatureConfig, feature_names
from workbench.ingest.robot import PRESETS, SPOT

LEGS = ("front_left", "front_right", "rear_left", "rear_right")


def test_spots_layout_is_the_one_its_datasets_have():
    """Spot's 210 columns, in the order every Spot dataset and model records them."""
    names = feature_names(FeatureConfig())
    joints = [f"{leg}_{j}_{q}" for q in ("pos", "vel") for leg in LEGS for j in ("hip_x", "hip_y", "knee")]
    feet = ["pen_mean_fl", "pen_mean_fr", "pen_mean_rl", "pen_mean_rr", "contact_fraction", "slip"]
    channels = list(dict.fromkeys(".".join(n.split(".")[:2]) for n in names))
    assert channels == ([f"inertial.{c}" for c in ("ang_vel_x", "ang_vel_y", "lin_acc_z")]
                        + [f"joints.{c}" for c in joints] + [f"feet.{c}" for c in feet])
    assert len(names) == 210 and names[:3] == ["inertial.ang_vel_x.mean", "inertial.ang_vel_x.std",
                                               "inertial.ang_vel_x.psd_0.5-1.5Hz"]
    assert IngestConfig().robot == SPOT == PRESETS["spot"]


@pytest.mark.parametrize("robot, n_features, first_joint, last", [
    ("go2", 204, "joints.FL_hip_joint_pos.mean", "feet.contact_fraction.psd_5-8Hz"),
    ("anymal", 174, "joints.LF_HAA_pos.mean", "joints.RH_KFE_vel.psd_5-8Hz"),
    ("jackal", 78, "joints.front_left_wheel_vel.mean", "joints.rear_right_wheel_effort.psd_5-8Hz"),
])
def test_a_presets_layout_follows_its_joints_and_groups(robot, n_features, first_joint, last):
    r = PRESETS[robot]
    names = feature_names(FeatureConfig(), r.groups, r)
    assert len(names) == n_features and names[-1] == last
    assert names[names.index(first_joint) - 1].startswith("inertial.lin_acc_z.")  # joints follow the IMU
    # 3 inertial channels of 10 features; 6 features per slow channel (mean, std, 4 bands)
    n_joint_channels = len(r.joints) * len(r.joint_fields)
    assert n_features == 30 + 6 * (n_joint_channels + (len(r.feet_channels()) if r.has("feet") else 0))


def test_robot_from_the_topics_file_a_preset_changed(tmp_path):
    toml = tmp_path / "topics.toml"
    toml.write_text('[robot]\npreset = "go2"\nname = "go1"\nbody_frame = "trunk"\n'
                    '[topics]\njoints = "/go1/joint_states"\n')
    c = load_ingest_config(str(toml))
    assert (c.robot.name, c.robot.body_frame, c.robot.feet_field) == ("go1", "trunk", "foot_force")
    assert c.robot.joints[0] == "FL_hip_joint" and c.topics.joints == "/go1/joint_states"
    # --robot replaces the file's [robot]: a preset by name, or another file's [robot] table
    assert load_ingest_config(str(toml), "jackal").robot == PRESETS["jackal"]
    own = tmp_path / "robot.toml"
    own.write_text('[robot]\nname = "crawler"\njoints = ["left_track", "right_track"]\n'
                   'joint_fields = ["velocity", "effort"]\ngroups = ["inertial", "joints"]\n')
    r = load_ingest_config(str(toml), str(own)).robot
    assert r.joints == ("left_track", "right_track") and r.joint_channels() == (
        "left_track_vel", "right_track_vel", "left_track_effort", "right_track_effort")
    assert load_ingest_config().robot == SPOT


@pytest.mark.parametrize("table, says", [
    ('preset = "atlas"', "unknown robot preset 'atlas'; choose one of spot, go2, anymal, jackal"),
    ('groups = []', "robot.groups must be one or more of inertial, joints, feet"),
    ('groups = ["joints", "wheels"]', "robot.groups must be one or more of inertial, joints, feet"),
    ('joints = []', "robot.joints must name one or more joints"),
    ('joints = ["a", "a"]', "robot.joints must name one or more joints, each once"),
    ('joint_fields = ["torque"]', "robot.joint_fields must be one or more of position, velocity, effort"),
    ('feet_type = "LowState"', "robot.feet_type must be a message type"),
    ('wheels = 4', "unknown setting 'robot.wheels'"),
    ('joints = "FL_hip_joint"', None),  # a string is not a list of names: refused as a type or as names
])
def test_a_description_no_log_can_be_read_with_is_refused_naming_the_file(tmp_path, table, says):
    own = tmp_path / "robot.toml"
    own.write_text(f"[robot]\n{table}\n")
    with pytest.raises(WorkbenchError) as e:
        c = load_ingest_config(None, str(own))
        if says is None and len(c.robot.joints) > 1:  # tuple("FL_...") would be its letters
            raise WorkbenchError("accepted a string as joint names")
    msg = str(e.value)
    assert msg.startswith(f"{own}: ") and "\n" not in msg, msg
    assert says is None or says in msg, msg


def test_a_robot_file_without_a_robot_table_is_refused(tmp_path):
    own = tmp_path / "robot.toml"
    own.write_text('name = "go2"\n')
    with pytest.raises(WorkbenchError, match=r"robot.toml: no \[robot\] table"):
        load_ingest_config(None, str(own))
