"""Regression: the committed sample logs ingest to the same datasets, byte for byte."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from workbench.cli import main
from workbench.datasets import load

ROOT = Path(__file__).resolve().parents[2] / "recordings"

# recording: (terrain label, samples, sha256 of samples.parquet + patches.npy + views.npy)
EXPECTED = {
    "concrete_day.mcap": ("concrete", 99, "b3828ff68b893a608420e6ed6d354f38b1347790166d622aa7275593933f1478"),
    "grass_day.bag": ("grass", 105, "749911894680ab3865c3f869b32918732ad3a333dfeaf4f0297709ca85a1474a"),
    "marble_rocks_day.mcap": ("marble_rocks", 83, "55fd8387cf75326022caba06a9311734c49be2715e7497c7c41515b7d0ab8cc2"),
    "pebble_pavement_day.mcap": (None, 92, "70d8e58ccf192975e6f2c8e293a54486e7e83c277825acbf5cc74f50910196a9"),
    "bush_day.mcap": (None, 84, "bc5b9037c082a470144cfc3d918cf46f5f9b13fb7215f4e21c85452040b9599f"),
    "grass_night.mcap": (None, 112, "26be72e6963d8b1c7d3c0e8ba981b69b9319daa8d4056313e09870b4c35d9154"),
    "mud_day.mcap": (None, 43, "309f0604a91b4a86ac82ab4055598ad0d59b5dfc38b61b25e71d2c11369b8cbc"),
    # spot_ros2 profile: no IMU, raw mono8 frames, feet without terrain (joint features only)
    "concrete_spot_ros2.mcap": ("concrete", 27, "81027c21fb1e40db14202100a3a6e59cdfe7b25eda0e49b8cfa635349832272e"),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_sample_log_ingests_to_the_pinned_dataset(tmp_path, name):
    terrain, n, digest = EXPECTED[name]
    out = tmp_path / "ds"
    argv = ["ingest", str(ROOT / name), "--out", str(out), "--quiet"] + (["--terrain", terrain] if terrain else [])
    assert main(argv) == 0
    ds = load(out)
    assert len(ds) == n
    assert dict(ds.info.per_terrain) == {terrain or "null": n}
    assert ds.views.any(1).all(), "every sample has a view"
    assert [s.path for s in ds.info.shards] == ["shards/00000"]  # one recording, one shard
    h = hashlib.sha256()
    for f in ("samples.parquet", "patches.npy", "views.npy"):  # the shard's files: the pins predate shards
        h.update((out / "shards" / "00000" / f).read_bytes())
    assert h.hexdigest() == digest
