"""What the committed sample logs ingest to, split by how far it is the same on another machine
(README, "Determinism"):

- exact on every machine: sample count, ids, sources, stamps, labels and which views are valid (`exact_digest`);
- byte-identical on x86-64 wherever OpenCV runs its AVX2 kernels (AVX2 or AVX-512): the uint8 patches. With
  OpenCV's SIMD off (`cv2.setUseOptimized(False)`) its warp rounds some coordinates otherwise, and one value in
  ~14000 moves by one grey level; so elsewhere they are held to the reference's per-patch channel sums;
- equal within a tolerance: the float features (float32) and the float columns (float64), against
  `reference/<log>.npz`.

Regenerate the references (only when what ingest computes must change) with
`python -m tests.ingest.sample_reference`, which rewrites reference/*.npz and prints the digests for
test_sample_logs.py's EXPECTED.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from pathlib import Path

import numpy as np

from workbench.cli import main
from workbench.datasets import load

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"
REFERENCE = Path(__file__).resolve().parent / "reference"

# recording: the terrain it is labeled with (None: unlabeled, a novel terrain)
LOGS = {"concrete_day.mcap": "concrete", "grass_day.bag": "grass", "marble_rocks_day.mcap": "marble_rocks",
        "pebble_pavement_day.mcap": None, "bush_day.mcap": None, "grass_night.mcap": None, "mud_day.mcap": None,
        "concrete_spot_ros2.mcap": "concrete"}

FLOAT_COLUMNS = ("time_s", "x", "y", "yaw", "speed")  # float64, compared as the recordings' floats are
# Features: float32, computed in float64 and rounded once. A float64 result differing in its last bits (another
# CPU's numpy log or FFT) rounds to a float32 one unit in the last place (2^-23 ~ 1.2e-7 relative) apart at most, and
# rarely: with numpy, OpenBLAS and OpenCV held to AVX2 on an AVX-512 machine no feature of the eight logs moved at
# all. 1e-6 allows 8 such units; 1e-9 absolute covers features that are nearly 0 (means of zero-mean signals, whose
# float64 error is absolute). A feature ingest computes differently moves by orders of magnitude more.
FEATURE_RTOL, FEATURE_ATOL = 1e-6, 1e-9
# Float columns: float64 from the recordings' odometry by interpolation, as tight as the recordings' own floats.
COLUMN_TOL = 1e-10
# Patch channel sums (of 64 x 64 values): where patches are not byte-identical, at most 1 % of a channel's values
# one grey level off. Measured with OpenCV's SIMD off: at most 5 values of a patch's channel (concrete_day.mcap).
PATCH_SUM_TOL = 41


def ingest(name: str, out: Path) -> Path:
    """The committed recording `name` ingested into `out` (labeled as LOGS says); its one shard's folder."""
    terrain = LOGS[name]
    argv = ["ingest", str(RECORDINGS / name), "--out", str(out), "--quiet"]
    argv += ["--terrain", terrain] if terrain else []
    assert main(argv) == 0
    return out / "shards" / "00000"


def exact_digest(out: Path) -> str:
    """sha256 of what is the same on every machine: count, ids, sources, stamps, labels, valid views."""
    ds = load(out)
    s = ds.samples
    rows = {"n": len(ds), "id": s["id"].tolist(), "source": s["source"].tolist(), "stamp_ns": s["stamp_ns"].tolist(),
            "terrain": [t if isinstance(t, str) else None for t in s["terrain"]]}
    h = hashlib.sha256(json.dumps(rows, sort_keys=True).encode())
    h.update(np.ascontiguousarray(ds.views).tobytes())
    return h.hexdigest()


def patches_sha256(shard: Path) -> str:
    return hashlib.sha256((shard / "patches.npy").read_bytes()).hexdigest()


def values(out: Path) -> dict[str, np.ndarray]:
    """The float values of a dataset, and its patches' per-channel sums: what reference/<log>.npz holds."""
    ds = load(out)
    got = {c: ds.samples[c].to_numpy(np.float64) for c in FLOAT_COLUMNS}
    got["features"] = np.asarray(ds.features, np.float32)
    patches = np.load(out / "shards" / "00000" / "patches.npy", mmap_mode="r")
    got["patch_sums"] = patches.sum(axis=(2, 3), dtype=np.int64)  # (N, V, 3)
    return got


def reference(name: str) -> dict[str, np.ndarray]:
    with np.load(REFERENCE / f"{name}.npz") as f:
        return {k: f[k] for k in f.files}


def write_references() -> None:
    REFERENCE.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in LOGS:
            out = Path(tmp) / name
            shard = ingest(name, out)
            np.savez_compressed(REFERENCE / f"{name}.npz", **values(out))
            print(f'    "{name}": ({len(load(out))}, "{exact_digest(out)}",\n'
                  f'        "{patches_sha256(shard)}"),')


if __name__ == "__main__":
    write_references()
