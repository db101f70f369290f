"""Regenerate the committed sample recordings and their manifest (only when their content must change).

Each entry's command is run exactly as written in manifest.json; `--check` regenerates into a temporary
folder and compares instead of overwriting: the same bytes, or else (on another CPU kind, whose numpy rounds the
proprioception's last bits otherwise, or whose OpenCV renders a few pixels otherwise) the same messages with floats
within workbench.ros.compare.TOLERANCE and camera pixels within workbench.ros.compare.FRAME_TOLERANCE.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

from workbench.ros.compare import compare_recordings
from workbench.ros.reader import open_recording
from workbench.ros.writer import SIDECAR_SUFFIX

HERE = Path(__file__).resolve().parent

# name, scenario, format, lighting, duration s, seed, simulator --config (a file under the repository, or None).
# Known terrains get longer walks: they are the training set. The spot_ros2 log (raw mono8 frames, no IMU, feet
# without terrain) is short and its camera small: raw frames hardly compress.
SPECS = [
    ("concrete_day.mcap", "concrete", "mcap", "day", 15, 1, None),
    ("grass_day.bag", "grass", "bag", "day", 15, 2, None),
    ("marble_rocks_day.mcap", "marble_rocks", "mcap-ros1", "day", 15, 3, None),
    ("pebble_pavement_day.mcap", "pebble_pavement", "mcap", "day", 12, 4, None),
    ("bush_day.mcap", "bush", "mcap", "day", 12, 5, None),
    ("grass_night.mcap", "grass", "mcap", "night", 12, 6, None),
    ("mud_day.mcap", "mud", "mcap", "day", 12, 7, None),
    ("concrete_spot_ros2.mcap", "concrete", "mcap", "day", 10, 8, "examples/spot_ros2_small.toml"),
]
JPEG_QUALITY = 50  # keeps the whole set under 40 MB


def command(name: str, scenario: str, fmt: str, lighting: str, duration: float, seed: int, config: str | None,
            folder: str) -> str:
    extra = f" --config {config}" if config else ""
    return (f"workbench simulate {scenario} --out {folder}/{name} --format {fmt} --lighting {lighting} "
            f"--duration {duration} --seed {seed} --jpeg-quality {JPEG_QUALITY}{extra} --quiet --force")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _profile(path: Path) -> str:
    """The recording profile the simulator wrote into the log's metadata."""
    with open_recording(path) as rec:
        return rec.metadata["workbench.simulation"]["profile"]


def run(cmd: str, cwd: Path) -> None:
    argv = shlex.split(cmd)
    argv[0] = str(Path(sys.executable).with_name("workbench"))
    subprocess.run(argv, cwd=cwd, check=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="regenerate elsewhere and compare with the committed files")
    args = ap.parse_args()
    if args.check:
        manifest = json.loads((HERE / "manifest.json").read_text())
        bad = 0
        with tempfile.TemporaryDirectory() as tmp:
            for entry in manifest["recordings"]:
                run(entry["command"].replace("--out recordings/", f"--out {tmp}/"), HERE.parent)
                path = Path(tmp) / entry["file"]
                if sha256(path) == entry["sha256"]:
                    verdict = "same bytes"
                else:
                    cmp = compare_recordings(HERE / entry["file"], path)
                    moved = ", ".join(f"{t} {d.differing}/{d.messages} ("
                                      + (f"pixels off {d.max_pixels_off:.2%}, mean {d.max_pixel_mean:.2g} levels"
                                         if d.max_pixels_off or d.max_pixel_mean else
                                         f"max {d.max_abs:.2g}, scaled {d.max_scaled:.2g}") + ")"
                                      for t, d in cmp.topics.items() if d.differing)
                    verdict = f"same messages, moved: {moved}" if cmp.same else f"DIFFERENT: {cmp.problem}"
                    bad += not cmp.same
                if "sidecar" in entry and sha256(Path(tmp) / entry["sidecar"]["file"]) != entry["sidecar"]["sha256"]:
                    verdict += "; sidecar DIFFERENT"
                    bad += 1
                print(f"{entry['file']}: {verdict}", flush=True)
        return 1 if bad else 0
    entries = []
    for spec in SPECS:
        cmd = command(*spec, folder="recordings")
        run(cmd, HERE.parent)
        path = HERE / spec[0]
        entries.append({"file": spec[0], "sha256": sha256(path), "size_bytes": path.stat().st_size,
                        "scenario": spec[1], "format": spec[2], "lighting": spec[3], "duration_s": spec[4],
                        "seed": spec[5], "profile": _profile(path), "command": cmd})
        side = path.with_name(path.name + SIDECAR_SUFFIX)
        if side.exists():  # bags carry their metadata beside them
            entries[-1]["sidecar"] = {"file": side.name, "sha256": sha256(side)}
        print(f"{spec[0]}: {path.stat().st_size / 1e6:.1f} MB")
    total = sum(e["size_bytes"] for e in entries)
    (HERE / "manifest.json").write_text(json.dumps({"total_bytes": total, "recordings": entries}, indent=2) + "\n")
    print(f"total {total / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
