"""The long trail closed loop: interventions counted and the robot put back, the CLI's quick trail and its numbers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli_helpers import invoke, one_line_error, run
from workbench.evaluate.trail import TRAIL_TRUTH_FILE, drive, trail_truth
from workbench.sim.trail import Trail, TrailConfig


def test_the_trail_truth_is_the_papers():
    assert trail_truth().to_json() == [["dirt", "gravel", "concrete"], ["bush", "mulch", "marble_rocks"]]
    assert "Q3" in TRAIL_TRUTH_FILE.read_text()


def test_a_push_off_the_trail_is_an_intervention_and_the_robot_is_put_back():
    trail = Trail(TrailConfig(length_m=50.0))
    pushed = drive(trail, None, seed=0, disturb={30: (0.0, 4.0)})  # shoved 4 m sideways after step 30
    assert pushed.completed
    at = [i for i in pushed.interventions if i.t == pytest.approx(31 * 0.4)]
    assert len(at) == 1 and at[0].reason == "off_trail"  # counted at once...
    i = at[0]
    assert i.s < i.reset_s <= i.s + 2.0 + 0.5  # ...and set back on the trail a little ahead of where it left
    gap = np.flatnonzero(np.isnan(pushed.path[:, 0]))
    assert len(gap) == len(pushed.interventions)
    back = pushed.path[gap[pushed.interventions.index(i)] + 1]
    d, s, _ = trail.locate(back[None])
    assert abs(d[0]) < 1e-6 and s[0] == pytest.approx(i.reset_s, abs=0.01)  # on the centre line
    # Resets are not driven: the distance stays about the trail's length.
    assert 0.9 * 50 < pushed.distance_m < 1.3 * 50


def test_no_progress_for_20_s_is_an_intervention():
    trail = Trail(TrailConfig(length_m=40.0))
    # Pushed 0.5 m back every step: it never gets anywhere, and is put back ahead after 20 s.
    back = dict.fromkeys(range(60), (-0.5, 0.0))
    d = drive(trail, None, seed=0, disturb=back)
    stalls = [i for i in d.interventions if i.reason == "no_progress"]
    assert stalls and stalls[0].t == pytest.approx(20.0, abs=0.5)


@pytest.fixture(scope="module")
def quick_trail(trained_model, known_datasets, tmp_path_factory):
    out = tmp_path_factory.mktemp("trail")
    # PATERN⁺ (adapted on --quick's 20 s unlabeled walks) and Geometric-Only, on the trail's first 50 m.
    res = run("evaluate", "--trail", "--quick", "--length-km", "0.05", "--methods", "patern+,geometric",
              "--model", trained_model, "--known", *known_datasets, "--work", out / "work", "--jobs", "2",
              "--json", out / "trail.json", "--rrd", out / "trail.rrd", "--quiet", timeout=900)
    assert res.returncode == 0, res.stderr
    return res, json.loads((out / "trail.json").read_text()), out / "trail.rrd"


def test_quick_trail_json_has_consistent_numbers(quick_trail):
    res, t, _ = quick_trail
    assert "Interventions" in res.stdout and "PATERN⁺" in res.stdout and "Geometric-Only" in res.stdout
    assert t["quick"] is True and t["trail"]["length_m"] == 50.0
    assert [m["method"] for m in t["methods"]] == ["patern+", "geometric"]
    for m in t["methods"]:
        assert m["completed"] and m["progress_m"] == 50.0
        assert 0.9 * 50 <= m["distance_m"] <= 1.3 * 50  # about the trail's length
        assert m["km_driven"] == pytest.approx(m["distance_m"] / 1000, abs=1e-3)
        assert m["interventions"] == len(m["intervention_list"])
        assert m["interventions_per_km"] == pytest.approx(m["interventions"] / m["km_driven"], rel=1e-2, abs=1e-3)
        assert 0 <= m["aligned_pct"] <= 100 and m["wall_s"] > 0 and m["sim_s"] > 0
    p = t["provenance"]
    assert len(p["model"]["sha256"]) == 64 and p["truth"][0] == ["dirt", "gravel", "concrete"]
    assert p["config"]["trail"]["seed"] == 0 and p["seed"] == 0
    # PATERN⁺ was adapted on one unlabeled 20 s walk of each of the paper's terrains, simulated in the work folder
    plus = p["models"]["patern+"]
    assert plus["recording_s"] == 20.0 and [Path(r).name.split("-")[0] for r in plus["recordings"]] == \
        ["dirt", "bush", "mulch"]
    assert all(Path(r).is_file() and Path(r).stat().st_size > 0 for r in plus["recordings"])
    assert plus["clusters"] and all(c["n_samples"] > 0 for c in plus["clusters"])


def test_quick_trail_recording_has_the_map_each_path_and_frames_in_the_walk(quick_trail):
    """--rrd: the trail's map and each method's path are static; the learned method's frames and cost maps come
    every 10th step (made in the worker processes of --jobs 2), at simulated times inside its walk."""
    from workbench.viz.rrd import read_summary
    from workbench.viz.trail_log import FRAME_EVERY, part

    _, t, rrd = quick_trail
    s = read_summary(rrd)
    e = s.entities
    assert s.application_id == "workbench_trail" and s.blueprints >= 1
    surfaces = [k for k in e if k.startswith("/trail/map/surface/")]
    assert surfaces and all(e[k].static and "LineStrips2D" in e[k].archetypes for k in surfaces)
    assert e["/trail/map/route"].static and e["/trail/map/trees"].static
    learned, geometric = t["methods"]
    for m in (learned, geometric):
        assert e[f"/trail/{part(m['method'])}/path"].static
        robot = e[f"/trail/{part(m['method'])}/robot"]
        assert robot.sequence["step"] == list(range(0, m["steps"], FRAME_EVERY))
        assert 0 <= min(robot.times["sim_time"]) and max(robot.times["sim_time"]) <= m["sim_s"] * 1e9
    assert part("patern+") == "patern\\+"  # as rerun stores it
    camera, cost = e["/trail/patern\\+/camera"], e["/trail/patern\\+/cost"]
    assert "EncodedImage" in camera.archetypes and camera.rows == cost.rows == len(range(0, learned["steps"], FRAME_EVERY))
    assert "/trail/geometric/camera" not in e  # it sees nothing


@pytest.mark.parametrize("argv, needle", [
    (["--trail", "--quick", "--length-km", "2"], "at most 0.5 km"),
    (["--trail", "--methods", "rca"], "--trail runs"),
    (["--trail", "--env", "1"], "--env is not for --trail"),
    (["--trail", "--length-km", "0"], "--length-km must be"),
    (["--length-km", "1"], "are for --trail"),
])
def test_trail_mistakes_are_one_line_errors(argv, needle, tmp_path):
    model, known = tmp_path / "m", tmp_path / "k"
    model.mkdir()
    known.mkdir()
    res = invoke("evaluate", *argv, "--model", model, "--known", known, "--work", tmp_path / "w")
    assert res.returncode != 0
    one_line_error(res, needle)
