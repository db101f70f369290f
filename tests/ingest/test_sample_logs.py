"""Regression: the committed sample logs ingest to the same datasets; what is exact on every machine by sha256,
the patches by sha256 where OpenCV runs its x86-64 SIMD kernels, the floats against reference/<log>.npz within a
stated tolerance (sample_reference.py says which is which, and why); and byte for byte twice on one machine."""

from __future__ import annotations

import hashlib
import platform
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from workbench.datasets import load

from . import sample_reference as ref

# recording: (samples, sha256 of count/ids/sources/stamps/labels/views, sha256 of patches.npy)
EXPECTED = {
    "concrete_day.mcap": (99, "88383d61fabbaf263f5f3a48d8108441a4b416b24511b2d4fb8da6f8436f968d",
                          "3cf0de4ce9a5592f6d84605617dc191dc7016e98a2fc2aef2d6636b28f361e7c"),
    "grass_day.bag": (105, "19003a26b5c5f1d61871bb42e237cd195b9cb0e399d74fe918e77057c6859e9a",
                      "540af37b7ee1cc902097e5f7e19ae2ed23c69999d4fe0440b7ec40ce21eaf31c"),
    "marble_rocks_day.mcap": (83, "0ee4c71e10532b0ba37bdd70771cc9567b2610bb5a298dec92e717b76958a8ef",
                              "903751cacc052fa51b2d93673dc81175e8e86a79962c4b74f4cc975b935b6153"),
    "pebble_pavement_day.mcap": (92, "b1a6c039b65f44ed9caf4e71cd9ece84b2d3784935332fd9cbb371e97e22ba0f",
                                 "f61cea6405efc6f6e2f6c3190a377d00820cd9afdb139718cec748951063e610"),
    "bush_day.mcap": (84, "01255d89b4238ed665dd507b345ba9e85054f1d1a917c851983bd44b81982edb",
                      "b314d120dddbb71636c3dc9629952df668ac1139674bbafe4040d036cc0c1133"),
    "grass_night.mcap": (112, "bf9532a537f2289ba670f58ce0a0836f53fd92da42f3c417bade261043c738bb",
                         "a671e5f4c50ddea2eedb423b9faaaab302771077b21f5e96cfd4a1192eb07438"),
    "mud_day.mcap": (43, "758ca2853ec358db7baafa86cc5aa8e2b34f7c7f2efbda059b92a3954d35d8fe",
                     "37170db45dbd00dc21b0e7a125e354cb5c164eb8f73c7ee35a5c414717dc68a3"),
    # spot_ros2 profile: no IMU, raw mono8 frames, feet without terrain (joint features only)
    "concrete_spot_ros2.mcap": (27, "eabef15d4129ad4c04c1765675094a6970d070f69de618c6bf954e3796c5230f",
                                "0ab7bf4fecf34c66c09caa2df8e146c7f25d4f5c1c652a91bcf0ca9feef63724"),
}


def opencv_x86_simd() -> bool:
    """Whether cv2's warps run the x86-64 AVX2 (or AVX-512) kernels, with which the patch pins were made."""
    features = cv2.getCPUFeaturesLine().split()  # dispatched ones start with *, unavailable ones end with ?
    return platform.machine().lower() in ("x86_64", "amd64") and cv2.useOptimized() and "*AVX2" in features


def test_references_cover_the_sample_logs():
    assert sorted(EXPECTED) == sorted(ref.LOGS) == sorted(p.name.removesuffix(".npz")
                                                          for p in ref.REFERENCE.glob("*.npz"))


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_sample_log_ingests_to_the_pinned_dataset(tmp_path, name):
    n, digest, patches_digest = EXPECTED[name]
    out = tmp_path / "ds"
    shard = ref.ingest(name, out)
    ds = load(out)
    assert len(ds) == n
    assert dict(ds.info.per_terrain) == {ref.LOGS[name] or "null": n}
    assert ds.views.any(1).all(), "every sample has a view"
    assert [s.path for s in ds.info.shards] == ["shards/00000"]  # one recording, one shard
    assert ref.exact_digest(out) == digest

    got, want = ref.values(out), ref.reference(name)
    for column in ref.FLOAT_COLUMNS:
        np.testing.assert_allclose(got[column], want[column], rtol=ref.COLUMN_TOL, atol=ref.COLUMN_TOL,
                                   err_msg=column)
    assert got["features"].dtype == np.float32 and got["features"].shape == want["features"].shape
    np.testing.assert_allclose(got["features"], want["features"], rtol=ref.FEATURE_RTOL, atol=ref.FEATURE_ATOL)
    assert np.abs(got["patch_sums"] - want["patch_sums"]).max() <= ref.PATCH_SUM_TOL
    if opencv_x86_simd():
        assert ref.patches_sha256(shard) == patches_digest


def test_a_sample_log_ingests_to_the_same_bytes_twice(tmp_path):
    """On the machine at hand, in this process and in another: every file of the dataset byte for byte."""
    name = "mud_day.mcap"
    ref.ingest(name, tmp_path / "a")
    subprocess.run([sys.executable, "-m", "workbench", "ingest", str(ref.RECORDINGS / name), "--out",
                    str(tmp_path / "b"), "--quiet"], check=True)

    def files(folder: Path) -> dict[str, str]:
        return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in sorted(folder.rglob("*")) if p.is_file()}

    a, b = files(tmp_path / "a"), files(tmp_path / "b")
    assert "shards/00000/samples.parquet" in a and a == b
