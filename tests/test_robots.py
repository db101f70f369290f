"""Other robots end to end: a Unitree Go2 and a Clearpath Jackal recorded by the simulator (`--profile`), ingested
with their robot description (`--robot`), trained, adapted (pebble pavement → concrete, bushes → marble rocks, mud
→ no match), reviewed and evaluated in one environment; and every command that loads a model with a dataset
refusing another robot's in one line (train, adapt, review, evaluate, label)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.cli_helpers import invoke, one_line_error, run
from workbench.cli import main
from workbench.evaluate.names import METHODS
from workbench.ros.reader import open_recording

KNOWN = ("concrete", "grass", "marble_rocks")
NOVEL = {"pebble_pavement": "concrete", "bush": "marble_rocks", "mud": None}  # the known terrain each feels like
KNOWN_S, NOVEL_S = 15.0, 12.0  # short walks: ~45 and ~35 samples each
FEATURES = {"go2": (204, {"inertial": True, "joints": True, "feet": True}),
            "jackal": (78, {"inertial": True, "joints": True, "feet": False})}


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory) -> Callable[[str], dict]:
    """robot_run(profile) -> the folders and adapt report of that robot's run, made on first use."""
    cache: dict[str, dict] = {}

    def make(profile: str) -> dict:
        if profile in cache:
            return cache[profile]
        root = tmp_path_factory.mktemp(profile)
        recs = {}
        for k, terrain in enumerate([*KNOWN, *NOVEL]):
            recs[terrain] = root / f"{terrain}.mcap"
            seconds = KNOWN_S if terrain in KNOWN else NOVEL_S
            assert main(["simulate", terrain, "--profile", profile, "--duration", str(seconds), "--seed", str(10 + k),
                         "--out", str(recs[terrain]), "--quiet"]) == 0
        known = [root / t for t in KNOWN]
        for terrain, ds in zip(KNOWN, known):
            assert main(["ingest", str(recs[terrain]), "--robot", profile, "--terrain", terrain, "--out", str(ds),
                         "--quiet"]) == 0
        prefs = root / "prefs.toml"
        prefs.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
        minus, plus, report = root / "patern-", root / "patern+", root / "report.json"
        assert main(["train", *map(str, known), "--preferences", str(prefs), "--out", str(minus), "--quiet"]) == 0
        assert main(["adapt", str(minus), "--known", *map(str, known), "--novel", *(str(recs[t]) for t in NOVEL),
                     "--out", str(plus), "--report", str(report), "--quiet"]) == 0
        cache[profile] = {"root": root, "recordings": recs, "known": known, "minus": minus, "plus": plus,
                          "report": json.loads(report.read_text())}
        return cache[profile]

    return make


def ranked_as(report: dict, source: Path) -> tuple[str | None, str]:
    """(assigned terrain, decision) of the cluster holding most of `source`'s novel samples."""
    hits = [c for c in report["clusters"] if str(source) in c["sources"]]
    assert hits, f"no cluster holds {source}"
    best = max(hits, key=lambda c: sum(t["end_s"] - t["start_s"] for t in c["time_ranges"] if t["source"] == str(source)))
    return best["assigned_terrain"], best["decision"]


@pytest.mark.parametrize("profile", ["go2", "jackal"])
def test_the_recording_is_the_robots(robot_run, profile):
    r = robot_run(profile)
    with open_recording(r["recordings"]["concrete"]) as rec:
        types = {t.name: t.msgtype for t in rec.topics}
        joints = next(iter(rec.messages(["/joint_states"]))).msg
        odom = next(iter(rec.messages([n for n in types if types[n] == "nav_msgs/msg/Odometry"]))).msg
    if profile == "go2":
        assert types["/lowstate"] == "unitree_go/msg/LowState" and types["/utlidar/imu"] == "sensor_msgs/msg/Imu"
        assert list(joints.name[:3]) == ["FL_hip_joint", "FL_thigh_joint", "FL_calf_joint"] and len(joints.name) == 12
        assert odom.child_frame_id == "base"
    else:
        assert "/imu/data" in types and "/odometry/filtered" in types
        assert not [t for t in types.values() if "Foot" in t or "LowState" in t]  # no feet
        assert list(joints.name) == ["front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel"]
        assert odom.child_frame_id == "base_link"


@pytest.mark.parametrize("profile", ["go2", "jackal"])
def test_the_dataset_and_model_record_the_robots_feature_schema(robot_run, profile):
    r = robot_run(profile)
    info = json.loads((r["known"][0] / "info.json").read_text())
    n, groups = FEATURES[profile]
    names = info["features"]["names"]
    assert len(names) == n and info["features"]["groups"] == groups
    assert info["config"]["robot"]["name"] == profile
    first = "joints.FL_hip_joint_pos.mean" if profile == "go2" else "joints.front_left_wheel_vel.mean"
    assert first in names and all(not n.startswith("feet.") for n in names) == (profile == "jackal")
    model = json.loads((r["minus"] / "model.json").read_text())
    assert model["feature_names"] == names and model["ingest_config"]["robot"]["name"] == profile


@pytest.mark.parametrize("profile", ["go2", "jackal"])
def test_adapt_extrapolates_by_feel(robot_run, profile):
    r = robot_run(profile)
    for terrain, expected in NOVEL.items():
        assigned, decision = ranked_as(r["report"], r["recordings"][terrain])
        assert (assigned, decision) == (expected, "no_match" if expected is None else "extrapolated"), \
            (profile, terrain, assigned, decision)


@pytest.mark.parametrize("profile", ["go2", "jackal"])
def test_review_and_evaluate_one_environment(robot_run, profile, tmp_path):
    r = robot_run(profile)
    rrd = tmp_path / "review.rrd"
    res = run("review", r["recordings"]["pebble_pavement"], "--model", r["minus"], "--compare", r["plus"],
              "--out", rrd, "--quiet")
    assert res.returncode == 0, res.stderr
    assert rrd.stat().st_size > 10_000
    js = tmp_path / "tables.json"
    res = run("evaluate", "--quick", "--env", "2", "--model", r["minus"], "--known", *r["known"],
              "--work", tmp_path / "work", "--json", js, "--quiet", timeout=1800)
    assert res.returncode == 0, res.stderr
    t = json.loads(js.read_text())
    assert t["provenance"]["profile"] == profile
    assert set(t["aligned_pct"]) == set(METHODS) and all(set(v) == {"2-D"} for v in t["aligned_pct"].values())
    assert all(0 <= v["2-D"] <= 100 for v in t["aligned_pct"].values())
    deployment = t["provenance"]["models"]["patern+-2-D-world0"]["deployments"][0]["recording"]
    with open_recording(deployment) as rec:  # the robot drove and recorded the deployments PATERN⁺ adapted on
        assert rec.metadata["workbench.simulation"]["profile"] == profile


def test_a_model_refuses_another_robots_data_in_every_command(robot_run, tmp_path):
    go2, jackal = robot_run("go2"), robot_run("jackal")
    model, data = go2["minus"], jackal["known"]
    both = (str(data[0]), "different feature schemas", "204 vs 78 features", str(model))
    one_line_error(invoke("adapt", model, "--known", *data, "--novel", jackal["recordings"]["mud"],
                          "--out", tmp_path / "plus"), *both[1:])
    one_line_error(invoke("review", data[0], "--model", model, "--out", tmp_path / "r.rrd"), *both)
    one_line_error(invoke("evaluate", "--env", "2", "--quick", "--model", model, "--known", *data,
                          "--work", tmp_path / "work"), *both[1:])
    # label: the PATERN⁺'s novel sources given as another robot's datasets; the adaptation it re-runs refuses the
    # first, naming the base model it re-adapts
    cluster = next(c["name"] for c in go2["report"]["clusters"] if c["decision"] == "no_match")
    one_line_error(invoke("label", go2["plus"], "--cluster", cluster, "--as", "concrete", "--novel", *data,
                          "--out", tmp_path / "labeled"), *both)
    # train: datasets of two robots cannot be one training set, named both
    prefs = go2["root"] / "prefs.toml"
    one_line_error(invoke("train", go2["known"][0], *data[1:], "--preferences", prefs, "--out", tmp_path / "m"),
                   str(go2["known"][0]), str(data[1]), "cannot combine")
    assert not [p for p in ("plus", "r.rrd", "m", "labeled") if (tmp_path / p).exists()]
