"""`workbench review` of a recording: the .rrd read back holds every view, on the right timelines, with as many
frames as the source has; user mistakes get one line."""

from __future__ import annotations

import math
import subprocess

import pytest

from tests.cli_helpers import error_with_topics, one_line_error, run
from workbench.cli import main
from workbench.ros.reader import open_recording
from workbench.viz.review import ReviewConfig, review_recording
from workbench.viz.rrd import read_summary
from workbench.viz.sink import CAPTURE_TIME

CAMERA = "/camera/rgb/image_raw/compressed"


@pytest.fixture(scope="module")
def reviewed(walk, trained_model, fake_plus, known_datasets, tmp_path_factory):
    out = tmp_path_factory.mktemp("review") / "review.rrd"
    summary = review_recording(str(walk), [str(trained_model), str(fake_plus)], out, ReviewConfig(rate_hz=2.0),
                               known_paths=[str(p) for p in known_datasets])
    return summary, read_summary(out), out


def test_every_view_is_logged_with_its_archetype_and_timelines(reviewed):
    _, rrd, _ = reviewed
    e = rrd.entities
    expect = {"/camera/image": "EncodedImage", "/bev/image": "EncodedImage",
              "/cost/patern_minus/image": "EncodedImage", "/cost/patern_plus/image": "EncodedImage",
              "/plan/patern_minus/chosen": "LineStrips2D", "/plan/patern_plus/candidates": "LineStrips2D",
              "/plan/goal": "Points2D", "/world/path": "LineStrips2D", "/world/robot": "Arrows2D",
              "/timeseries/u_vis/patern_minus": "Scalars", "/timeseries/u_pro/patern_plus": "Scalars",
              "/timeseries/novelty/score": "Scalars", "/timeseries/novelty/threshold": "Scalars",
              "/timeseries/speed": "Scalars", "/events": "TextLog",
              "/latent/patern_minus/phi_vis/current": "Points3D", "/latent/patern_plus/phi_pro/current": "Points3D"}
    for path, arch in expect.items():
        assert path in e, sorted(e)
        assert arch in e[path].archetypes, (path, e[path].archetypes)
        assert e[path].timelines == {CAPTURE_TIME, "frame"}, (path, e[path].timelines)
    for model in ("patern_minus", "patern_plus"):
        for space in ("phi_vis", "phi_pro"):
            for part in ("known", "centroids", "log"):
                assert e[f"/latent/{model}/{space}/{part}"].static
    assert rrd.blueprints == 1
    assert rrd.application_id == "workbench_review"


def _stamps(path, topic=None) -> tuple[list[int], int, int]:
    """(sorted header stamps of `topic`, earliest and latest time of any kind in the recording)."""
    from workbench.ros.reader import stamp_ns

    rec = open_recording(path)
    times, stamps = [], []
    for m in rec.messages():
        times.append(m.log_time_ns)
        header = getattr(m.msg, "header", None)
        if header is not None:
            times.append(stamp_ns(header.stamp))
            if m.topic == topic:
                stamps.append(stamp_ns(header.stamp))
    rec.close()
    return sorted(stamps), min(times), max(times)


def test_everything_sits_on_the_recordings_capture_stamps(reviewed, walk):
    """One time axis for the viewer: the recording's own, for frames, maps, plans, plots and events alike."""
    summary, rrd, _ = reviewed
    cam, first, last = _stamps(walk, CAMERA)
    assert len(cam) == summary.n_camera_frames
    temporal = {p: e for p, e in rrd.entities.items() if not e.static or e.rows}
    assert len(temporal) >= 15
    for path, e in temporal.items():
        assert e.timelines <= {CAPTURE_TIME, "frame"} and CAPTURE_TIME in e.timelines, (path, e.timelines)
        t = e.times[CAPTURE_TIME]
        assert len(t) == e.rows and first <= t[0] and t[-1] <= last, (path, t[0], t[-1], first, last)
    # Camera frame k at its header stamp; BEV, cost maps, plans and current latent points at the reviewed frames'.
    assert rrd.entities["/camera/image"].times[CAPTURE_TIME] == cam[::summary.camera_stride]
    at_review = [cam[k] for k in summary.review_frames]
    for path in ("/bev/image", "/cost/patern_minus/image", "/cost/patern_plus/image", "/plan/patern_minus/chosen",
                 "/plan/patern_plus/command", "/plan/goal", "/world/robot", "/latent/patern_plus/phi_pro/current"):
        assert rrd.entities[path].times[CAPTURE_TIME] == at_review, path
    # The time series at the samples' or frames' stamps: the same axis as the frames, not rerun's wall clock.
    assert rrd.entities["/timeseries/speed"].times[CAPTURE_TIME] == cam
    span = rrd.entities["/timeseries/u_vis/patern_plus"].times[CAPTURE_TIME]
    assert (span[-1] - span[0]) / 1e9 <= summary.duration_s


def test_a_no_match_cluster_is_shown_with_the_command_that_answers_it(reviewed, fake_plus):
    summary, rrd, _ = reviewed
    grid = rrd.entities["/clusters/patern_plus/novel-2"]  # the fake PATERN⁺'s no_match cluster, 2.6-3.5 s
    assert grid.static and "Image" in grid.archetypes
    [(cluster, n, command)] = summary.pending
    assert cluster == "novel-2" and 0 < n <= summary.n_samples
    assert command.startswith(f"workbench label {fake_plus} --cluster novel-2 --as TERRAIN")
    assert "concrete, grass, marble_rocks" in command and command in summary.describe()


def test_frame_counts_match_the_source(reviewed, walk):
    summary, rrd, _ = reviewed
    rec = open_recording(walk)
    n_src = next(t.count for t in rec.topics if t.name == CAMERA)
    assert summary.n_camera_frames == n_src
    cam = rrd.entities["/camera/image"]
    assert cam.rows == summary.n_camera_logged == math.ceil(n_src / summary.camera_stride)
    assert cam.sequence["frame"] == list(range(0, n_src, summary.camera_stride))
    # BEV, both cost maps and plans at --rate: one per tick of the log's duration.
    ticks = int(summary.duration_s * 2.0) + 1
    assert abs(len(summary.review_frames) - ticks) <= 1
    for path in ("/bev/image", "/cost/patern_minus/image", "/cost/patern_plus/image", "/plan/patern_plus/chosen"):
        assert rrd.entities[path].sequence["frame"] == summary.review_frames, path
    assert rrd.entities["/timeseries/u_vis/patern_minus"].rows == summary.n_samples > 0
    assert rrd.entities["/timeseries/speed"].rows == n_src


def test_adaptation_decisions_are_text_entries_at_their_times(reviewed):
    summary, rrd, _ = reviewed
    # Two clusters of the fake PATERN⁺ name this walk: a start and an end entry each.
    assert rrd.entities["/events"].rows >= 4
    assert summary.threshold == pytest.approx(0.2)  # τ comes from the PATERN⁺ adaptation of this base model


def test_cli_writes_the_review_and_says_how_to_open_it(walk, trained_model, tmp_path, capsys):
    out = tmp_path / "r.rrd"
    assert main(["review", str(walk), "--model", str(trained_model), "--out", str(out), "--rate", "1"]) == 0
    text = capsys.readouterr().out
    assert f"rerun {out}" in text and "camera frames" in text
    rrd = read_summary(out)
    assert "/cost/patern_minus/image" in rrd.entities and not any("patern_plus" in p for p in rrd.entities)
    assert not list(tmp_path.glob(".*.partial*"))


def _cli(*argv, capsys) -> subprocess.CompletedProcess:
    """The command in-process (importing torch once), shaped like a subprocess result for `one_line_error`."""
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(argv, code, cap.out, cap.err)


def test_bad_inputs_get_one_line(walk, trained_model, make_recording, tmp_path, capsys):
    out = tmp_path / "r.rrd"
    one_line_error(_cli("review", walk, "--model", tmp_path / "nope", "--out", out, capsys=capsys), "no such model")
    (tmp_path / "empty").mkdir()
    one_line_error(_cli("review", walk, "--model", tmp_path / "empty", "--out", out, capsys=capsys),
                   "not a workbench model")
    one_line_error(_cli("review", tmp_path / "missing.mcap", "--model", trained_model, "--out", out, capsys=capsys),
                   "no such recording")
    one_line_error(_cli("review", walk, "--model", trained_model, capsys=capsys), "--out", "--spawn")
    one_line_error(_cli("review", walk, "--model", trained_model, "--out", tmp_path / "r.txt", capsys=capsys), ".rrd")
    out.write_bytes(b"x")
    one_line_error(_cli("review", walk, "--model", trained_model, "--out", out, capsys=capsys), "already exists")
    assert out.read_bytes() == b"x"
    one_line_error(_cli("review", walk, "--model", trained_model, "--out", tmp_path / "q.rrd", "--rate", "0",
                        capsys=capsys), "--rate")
    unlabeled = tmp_path / "unlabeled"
    assert _cli("ingest", walk, "--out", unlabeled, "--quiet", capsys=capsys).returncode == 0
    one_line_error(_cli("review", walk, "--model", trained_model, "--known", unlabeled, "--out", tmp_path / "u.rrd",
                        capsys=capsys), "no labeled samples")
    assert not (tmp_path / "u.rrd").exists()


def test_a_recording_without_a_camera_topic_gets_one_line(walk, trained_model, tmp_path):
    from tests.ingest import logtools as lt

    src = lt.drop_topic(lt.CAMERA)(walk, tmp_path / "nocam.mcap")
    res = run("review", src, "--model", trained_model, "--out", tmp_path / "r.rrd")  # as a user runs it
    error_with_topics(res, ["nocam.mcap", "no camera (CompressedImage or Image) topic"], ["/joint_states", "/odom"])
    assert not (tmp_path / "r.rrd").exists() and not list(tmp_path.glob(".*.partial*"))
