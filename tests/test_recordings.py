"""The committed sample recordings: the manifest is true, and the simulator still makes the same recordings: the
same messages as the committed ones (floats and camera pixels within a tolerance: README, "Determinism"), the same
bytes twice on one machine."""

from __future__ import annotations

import hashlib
import json
import platform
import shlex
import subprocess
import sys
from pathlib import Path

import cv2
import pytest
from mcap.reader import make_reader

from workbench.cli import main
from workbench.ros.compare import compare_recordings
from workbench.ros.reader import open_recording
from workbench.ros.writer import CHUNK_BYTES

ROOT = Path(__file__).resolve().parents[1] / "recordings"
MANIFEST = json.loads((ROOT / "manifest.json").read_text())


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_manifest_matches_files_and_size_budget():
    total = 0
    for entry in MANIFEST["recordings"]:
        path = ROOT / entry["file"]
        assert sha256(path) == entry["sha256"], f"{entry['file']} differs from its manifest entry"
        total += path.stat().st_size
        rec = open_recording(path)
        meta = rec.metadata["workbench.simulation"]
        assert meta["scenario"] == entry["scenario"] and meta["seed"] == str(entry["seed"])
        assert meta["profile"] == entry["profile"]
        assert abs(float(meta["duration_s"]) - entry["duration_s"]) < 0.01
    assert total <= 40e6
    scenes = {(e["scenario"], e["lighting"]) for e in MANIFEST["recordings"]}
    assert {("concrete", "day"), ("grass", "day"), ("marble_rocks", "day"), ("pebble_pavement", "day"),
            ("grass", "night"), ("mud", "day")} <= scenes
    assert {"mcap", "bag"} <= {e["format"] for e in MANIFEST["recordings"]}
    assert {"paper", "spot_ros2"} <= {e["profile"] for e in MANIFEST["recordings"]}


@pytest.mark.parametrize("entry", [e for e in MANIFEST["recordings"] if e["file"].endswith(".mcap")],
                         ids=lambda e: e["file"])
def test_mcap_chunks_are_a_recorders_size(entry):
    """Chunks of CHUNK_BYTES (ros2 bag record's), so that a truncated log keeps all but a couple of seconds."""
    with open(ROOT / entry["file"], "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    biggest = 400_000  # a message: the largest camera frame of the sample logs, with room
    assert all(c.uncompressed_size <= CHUNK_BYTES + biggest for c in chunks)
    assert len(chunks) >= entry["size_bytes"] / (CHUNK_BYTES + biggest)
    spans = [(c.message_end_time - c.message_start_time) / 1e9 for c in chunks]
    assert max(spans) < 3.5, spans


SMALLEST = min(MANIFEST["recordings"], key=lambda e: e["size_bytes"])


def regenerate(entry: dict, folder: Path) -> Path:
    """`entry`'s command from the manifest, run in this process, writing into `folder`."""
    argv = shlex.split(entry["command"].replace("--out recordings/", f"--out {folder}/"))
    assert main(argv[1:]) == 0
    return folder / entry["file"]


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory) -> Path:
    return regenerate(SMALLEST, tmp_path_factory.mktemp("regenerated"))


def opencv_x86_simd() -> bool:
    """Whether cv2's warps run the x86-64 AVX2 (or AVX-512) kernels the committed frames were rendered with."""
    features = cv2.getCPUFeaturesLine().split()  # dispatched ones start with *, unavailable ones end with ?
    return platform.machine().lower() in ("x86_64", "amd64") and cv2.useOptimized() and "*AVX2" in features


def assert_same_messages(committed: Path, regenerated: Path, frames_exact: bool):
    """Message by message: topics, types, log times, stamps, names, camera info and image formats and sizes
    exactly, the proprioceptive floats within compare.TOLERANCE, the camera frames' pixels within
    compare.FRAME_TOLERANCE, and their bytes too where `frames_exact`."""
    cmp = compare_recordings(committed, regenerated)
    assert cmp.same, cmp.problem
    with open_recording(committed) as rec:
        assert {t: d.messages for t, d in cmp.topics.items()} == {t.name: t.count for t in rec.topics}
    camera = [t for t in cmp.topics if "camera" in t]
    assert camera and all(cmp.topics[t].differing == 0 for t in camera if "camera_info" in t)
    if frames_exact:
        assert all(cmp.topics[t].differing == 0 for t in camera)
    return cmp


def test_regenerating_a_recording_gives_the_same_messages(regenerated):
    """Against the committed file, message by message: the proprioceptive floats within compare.TOLERANCE (on
    another CPU kind they differ in the last bits: numpy's AVX-512 exp, log and arctan round otherwise than the C
    library's), the camera frames byte for byte where OpenCV runs its x86-64 AVX2 / AVX-512 kernels, their pixels
    within compare.FRAME_TOLERANCE elsewhere (tests/test_narrow_simd.py: with OpenCV's SIMD off)."""
    assert_same_messages(ROOT / SMALLEST["file"], regenerated, frames_exact=opencv_x86_simd())


def test_regenerating_a_recording_twice_gives_the_same_bytes(regenerated, tmp_path):
    """On the machine at hand, in this process and in another, byte for byte (the committed bytes are only
    reproduced on the CPU kind that made them)."""
    argv = shlex.split(SMALLEST["command"].replace("--out recordings/", f"--out {tmp_path}/"))
    subprocess.run([sys.executable, "-m", "workbench", *argv[1:]], check=True)
    assert sha256(tmp_path / SMALLEST["file"]) == sha256(regenerated)


@pytest.mark.parametrize("entry", [e for e in MANIFEST["recordings"] if "sidecar" in e], ids=lambda e: e["file"])
def test_bag_sidecars_match(entry):
    assert sha256(ROOT / entry["sidecar"]["file"]) == entry["sidecar"]["sha256"]
