"""The `workbench` command as a user meets it: help, version, simulate, inspect, and one-line errors."""

from __future__ import annotations

import json
import os
import warnings

import pytest

from tests.cli_helpers import invoke, one_line_error, run
from workbench import __version__
from workbench.cli import main


def test_help_lists_subcommands_and_version():
    res = run("--help")
    assert res.returncode == 0
    for sub in ("simulate", "inspect"):
        assert sub in res.stdout
    res = run("--version")
    assert res.returncode == 0 and __version__ in res.stdout


def test_simulate_list(capsys):
    assert main(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("concrete", "grass", "marble_rocks", "pebble_pavement", "bush", "mud", "env1", "env2", "env3"):
        assert name in out


def test_simulate_then_inspect(tmp_path):
    out = tmp_path / "walk.bag"
    res = run("simulate", "mud", "--out", str(out), "--duration", "2", "--seed", "4")
    assert res.returncode == 0, res.stderr
    assert out.exists() and (tmp_path / "walk.bag.workbench.json").exists()
    assert "Traceback" not in res.stderr and "wrote" in res.stdout
    res = run("inspect", str(out), "--json")
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    assert info["format"] == "bag" and info["profile"] == "ros1"
    topics = {t["name"]: t for t in info["topics"]}
    assert abs(topics["/vectornav/IMU"]["rate_hz"] - 200) < 4
    assert info["metadata"]["workbench.simulation"]["scenario"] == "mud"
    table = run("inspect", str(out)).stdout
    assert "/spot/status/feet" in table and "spot_msgs/msg/FootStateArray" in table


def test_simulate_bad_input(tmp_path):
    one_line_error(run("simulate", "lava", "--out", str(tmp_path / "x.mcap"), "--quiet"), "lava")  # as a user
    existing = tmp_path / "exists.mcap"
    existing.write_bytes(b"keep me")
    one_line_error(invoke("simulate", "grass", "--out", str(existing), "--quiet"), "exists.mcap", "--force")
    assert existing.read_bytes() == b"keep me"
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "no" / "x.mcap"), "--quiet"), "does not exist")
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "d.mcap"), "--duration", "-1", "--quiet"),
                   "duration")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig]\nwidht = 3\n")
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "y.mcap"), "--config", str(bad), "--quiet"),
                   "bad.toml", "widht")
    bad.write_text("[rig\n")
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "y.mcap"), "--config", str(bad), "--quiet"),
                   "bad.toml", "TOML")
    assert not [p for p in os.listdir(tmp_path) if p not in ("exists.mcap", "bad.toml")], "nothing half-written"


def test_simulate_config_errors_name_the_file_and_the_setting(tmp_path):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[rig]\nwidth = 4\n")
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "t.mcap"), "--config", str(cfg), "--quiet"),
                   "tiny.toml", "rig.width")
    # A flag's bad value is the flag's, named as such, even beside a config file.
    cfg.write_text("[rig]\nwidth = 320\nheight = 240\n")
    one_line_error(invoke("simulate", "grass", "--out", str(tmp_path / "t.mcap"), "--config", str(cfg),
                          "--duration", "5000", "--quiet"), "--duration")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_simulate_config_changes_camera(tmp_path):
    cfg = tmp_path / "cam.toml"
    cfg.write_text("[rig]\nwidth = 320\nheight = 240\nhfov_deg = 70.0\n[topics]\ncamera = \"/front/image/compressed\"\n")
    out = tmp_path / "c.mcap"
    assert main(["simulate", "concrete", "--out", str(out), "--duration", "1", "--config", str(cfg), "--quiet"]) == 0
    from workbench.ros.reader import open_recording

    rec = open_recording(out)
    info = next(m.msg for m in rec.messages(["/camera/rgb/camera_info"]))
    assert (info.width, info.height) == (320, 240)
    assert "/front/image/compressed" in {t.name for t in rec.topics}


@pytest.mark.parametrize("content", [b"", b"\x00garbage" * 100], ids=["empty", "random"])
def test_inspect_rejects_non_recordings(tmp_path, content):
    bad = tmp_path / "not_a_log.mcap"
    bad.write_bytes(content)
    one_line_error(run("inspect", str(bad)), "not_a_log.mcap")


@pytest.mark.parametrize("bad_at", ["first", "last"])
def test_inspect_of_several_files_shows_each_ones_line_or_error(tmp_path, bad_at):
    from rosbags.rosbag2 import StoragePlugin

    from tests.ros.test_services import write_bag

    good = [str(write_bag(tmp_path / name, StoragePlugin.MCAP)) for name in ("a", "b")]
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"not a recording")
    paths = [str(bad), *good] if bad_at == "first" else [*good, str(bad)]
    res = invoke("inspect", *paths)
    assert res.returncode == 1
    lines = res.stdout.splitlines()
    assert len(lines) == 4 and lines[0].split() == ["recording", "format", "duration", "messages", "scenario"]
    width = max(map(len, paths))
    for line, path in zip(lines[1:], paths, strict=True):
        if path == str(bad):
            assert line == f"  {path.ljust(width)}  error: not an MCAP file or ROS bag"
        else:
            assert line.split() == [path, "ros2-bag/ros2", "0.2", "s", "4", "-"]
    assert f"workbench inspect: error: {bad}: not an MCAP file or ROS bag" in res.stderr.splitlines()
    res = invoke("inspect", *paths, "--json")
    assert res.returncode == 1
    infos = json.loads(res.stdout)
    assert [info["path"] for info in infos] == paths
    assert [info.get("error") for info in infos] == [
        "not an MCAP file or ROS bag" if p == str(bad) else None for p in paths]
    assert [info["n_messages"] for info in infos if "error" not in info] == [4, 4]


def test_inspect_truncated_reports_what_it_read(make_recording, tmp_path):
    from mcap.writer import Writer

    src = make_recording("grass", duration=3.0)
    from workbench.ros.reader import open_recording

    # Re-chunk small so that a cut leaves complete chunks before it.
    small = tmp_path / "small_chunks.mcap"
    rec = open_recording(src)
    with open(small, "wb") as f:
        w = Writer(f, chunk_size=64 * 1024)
        w.start(profile="ros2", library="test")
        from mcap.reader import make_reader

        with open(src, "rb") as g:
            reader = make_reader(g)
            ids = {}
            for schema, channel, message in reader.iter_messages():
                if channel.id not in ids:
                    sid = w.register_schema(schema.name, schema.encoding, schema.data)
                    ids[channel.id] = w.register_channel(channel.topic, channel.message_encoding, sid)
                w.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
        w.finish()
    assert rec.topics
    data = small.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 6 // 10])
    res = run("inspect", str(cut))
    assert res.returncode != 0
    assert "/vectornav/IMU" in res.stdout, "what could be read is shown"
    assert "truncated" in res.stderr and "Traceback" not in res.stderr


def test_damaged_dataset_refused_by_info_and_train(tmp_path):
    """A flipped byte in samples.parquet fails every load; one in patches.npy fails `info --verify` and `train`
    (which hashes every file), each as one line naming the file."""
    from tests.datasets.conftest import make_content, write

    ds = write(tmp_path / "ds", make_content(unlabeled=False))
    prefs = tmp_path / "prefs.toml"
    prefs.write_text('order = ["concrete", "gravel", "grass"]\n')
    patches, samples = ds / "patches.npy", ds / "samples.parquet"
    good = {p: p.read_bytes() for p in (patches, samples)}
    res = run("info", ds)
    assert res.returncode == 0 and "size of patches.npy match info.json" in res.stdout, res.stderr

    def flip(path):
        data = bytearray(good[path])
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))

    flip(patches)
    assert run("info", ds).returncode == 0  # its size is right, and plain info does not read the patches
    one_line_error(run("info", ds, "--verify"), f"{patches}: sha256 differs from info.json")
    train = ("train", ds, "--preferences", prefs, "--out", tmp_path / "m", "--quiet")
    one_line_error(run(*train), f"{patches}: sha256 differs from info.json")
    patches.write_bytes(good[patches])
    flip(samples)
    for argv in (("info", ds), train, (*train, "--no-verify")):
        one_line_error(invoke(*argv), f"{samples}: sha256 differs from info.json")
    assert not (tmp_path / "m").exists()


def test_label_help_says_what_an_answer_means(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "1000")  # no wrapping, which would break words at their hyphens
    with pytest.raises(SystemExit) as e:
        main(["label", "--help"])
    assert e.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for words in ("--as TERRAIN", "novel-K=TERRAIN", "rank group N", "1 = most preferred",
                  "the number of groups + 1", "earlier ones kept"):
        assert words in out, words
    # A mistake the parser cannot see is still one line: neither answer given.
    one_line_error(run("label", "nowhere", "--cluster", "novel-1", "--out", "x"), "exactly one of --as TERRAIN")


def test_invoke_sees_what_the_commands_own_process_shows(tmp_path, monkeypatch):
    """The error tests' in-process runs (cli_helpers.invoke) see what a user would: the exit status and output of
    the command's own process; a library's write to file descriptor 2 and a warning are lines of stderr, an
    exception main() lets out is a traceback."""
    argv = ("inspect", tmp_path / "none.mcap")
    ran, invoked = run(*argv), invoke(*argv)
    assert ran.returncode != 0 and ran.stderr
    assert (invoked.returncode, invoked.stdout, invoked.stderr) == (ran.returncode, ran.stdout, ran.stderr)

    def noisy(argv):
        os.write(2, b"from a C library\n")
        warnings.warn("stray", stacklevel=1)
        raise RuntimeError("escaped")

    monkeypatch.setattr("tests.cli_helpers.main", noisy)
    res = invoke("inspect")
    assert res.returncode == 1
    for line in ("from a C library", "UserWarning: stray", "Traceback", "RuntimeError: escaped"):
        assert line in res.stderr, res.stderr
