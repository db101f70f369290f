"""Small synthetic datasets written with DatasetWriter from seeded random arrays."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from workbench.datasets import DatasetWriter, SourceInfo

TERRAINS = ("grass", "gravel", "concrete")


@dataclass
class Content:
    patches: np.ndarray  # uint8 [N, V, 64, 64, 3], zero where not valid
    valid: np.ndarray  # bool [N, V]
    rows: dict  # set_rows columns
    sources: list  # SourceInfo per recording
    names: list  # feature names
    groups: dict  # feature groups
    config: dict


def make_content(seed: int = 0, n: int = 20, v: int = 3, f: int = 5, n_sources: int = 2, names=None,
                 unlabeled: bool = True) -> Content:
    rng = np.random.default_rng(seed)
    valid = rng.random((n, v)) > 0.2
    patches = rng.integers(0, 256, (n, v, 64, 64, 3), dtype=np.uint8)
    patches[~valid] = 0
    source = np.sort(rng.integers(0, n_sources, n)).astype(np.int32)
    terrain = [TERRAINS[i % 3] for i in rng.integers(0, 3, n)]
    if unlabeled:
        terrain[1] = terrain[5] = None
    per_source = np.bincount(source, minlength=n_sources)
    k = np.concatenate([np.arange(c) for c in per_source]) if n else np.zeros(0, int)
    rows = {
        "id": [f"{s}:{j}" for s, j in zip(source, k)],
        "source": source,
        "time_s": rng.random(n) * 10,
        "stamp_ns": rng.integers(1_700_000_000_000_000_000, 1_700_000_100_000_000_000, n),
        "x": rng.normal(size=n), "y": rng.normal(size=n), "yaw": rng.normal(size=n), "speed": rng.random(n),
        "terrain": terrain,
        "features": rng.normal(size=(n, f)).astype(np.float32),
    }
    sources = [SourceInfo(path=f"rec{seed}-{i}.mcap", size_bytes=1000 + i, sha256=f"{seed:02d}{i:02d}" + "ab" * 30,
                          format="mcap", duration_s=12.5, dropped={"no_image": i}, warnings=[f"warning {i}"] * i)
               for i in range(n_sources)]
    names = names if names is not None else [f"inertial.f{i}" for i in range(f)]
    return Content(patches, valid, rows, sources, names, {"inertial": True, "joints": True, "feet": False},
                   {"window_s": 2.0, "seed": seed})


def write(out: Path, c: Content, order=None, force: bool = False) -> Path:
    n, v = c.valid.shape
    with DatasetWriter(out, n, v, c.names, c.groups, c.config, force=force) as w:
        for s in c.sources:
            w.add_source(s)
        w.set_rows(c.rows)
        for i in (order if order is not None else range(n)):
            w.set_patches(i, c.patches[i], c.valid[i])
    return out


def drop_checksums(out: Path) -> Path:
    """Make `out` look like a dataset written before info.json recorded its files' sizes and hashes."""
    info = json.loads((out / "info.json").read_text())
    del info["checksums"]
    (out / "info.json").write_text(json.dumps(info, indent=1, sort_keys=True) + "\n")
    return out


@pytest.fixture
def content() -> Content:
    return make_content()
