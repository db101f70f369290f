"""A fleet of recordings: one shard each, written straight into the dataset being built; a failed recording keeps
the others' shards, --resume completes the dataset byte for byte, --append adds shards and links the old ones."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.cli_helpers import error_with_topics, one_line_error, run
from workbench.cli import main
from workbench.datasets import load


def digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    """Three short walks and a clean dataset of them, ingested in one go."""
    from workbench.sim.simulate import SimConfig, simulate

    root = tmp_path_factory.mktemp("fleet")
    recs = [simulate(SimConfig(t, duration=4.0, seed=40 + i), root / f"{t}.mcap")
            for i, t in enumerate(("concrete", "grass", "marble_rocks"))]
    clean = root / "clean"
    assert main(["ingest", *map(str, recs), "--terrain", "concrete", "--out", str(clean), "--quiet"]) == 0
    return recs, clean


def test_a_failed_recording_keeps_the_others_shards_and_resume_completes_them(fleet, tmp_path):
    recs, clean = fleet
    broken = tmp_path / recs[1].name
    broken.write_bytes(recs[1].read_bytes()[:2000])  # cut inside the first chunk: nothing of it is readable
    out = tmp_path / "ds"
    args = ["ingest", recs[0], broken, recs[2], "--terrain", "concrete", "--out", out, "--jobs", "2", "--quiet"]
    # The failure's own line with what was kept (a long path: no length limit), the topics it has on the next.
    line = error_with_topics(run(*args), [str(broken), "the 2 other shards are kept in", "--resume"], [], None)
    assert str(recs[1]) not in line and not out.exists()
    building = tmp_path / ".ds.incomplete"
    assert sorted(p.name for p in (building / "shards").iterdir()) == ["00000", "00002"]
    kept = {n: (building / "shards" / n / "patches.npy").stat().st_ino for n in ("00000", "00002")}
    shutil.copyfile(recs[1], broken)  # the operator replaces the damaged copy
    res = run(*args, "--resume")
    assert res.returncode == 0, res.stderr
    # Byte for byte the clean dataset, but for the recording's path in the info.json files (the replaced copy lies
    # in another folder), and so the dataset's info.json's own sha256 beside it.
    mine, theirs = digest(out), digest(clean)
    assert mine.keys() == theirs.keys()
    assert {k for k in mine if mine[k] != theirs[k]} == {"info.json", "info.sha256", "shards/00001/info.json"}
    assert load(out).info.sources[1].sha256 == load(clean).info.sources[1].sha256
    for n, ino in kept.items():  # the kept shards were reused, not made again
        assert (out / "shards" / n / "patches.npy").stat().st_ino == ino
    assert not building.exists()


def test_resume_makes_again_a_shard_of_other_labels(fleet, tmp_path):
    recs, _ = fleet
    out = tmp_path / "ds"
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not a log")
    assert run("ingest", recs[0], bad, "--terrain", "concrete", "--out", out, "--quiet").returncode == 1
    res = run("ingest", recs[0], "--terrain", "grass", "--out", out, "--resume", "--quiet")
    assert res.returncode == 0, res.stderr
    assert set(load(out).labels) == {"grass"}


def test_resume_without_an_earlier_ingest_is_a_plain_ingest(fleet, tmp_path):
    recs, clean = fleet
    out = tmp_path / "ds"
    assert main(["ingest", *map(str, recs), "--terrain", "concrete", "--out", str(out), "--resume", "--quiet"]) == 0
    assert digest(out) == digest(clean)


def test_append_adds_shards_and_links_the_old_ones(fleet, tmp_path):
    recs, clean = fleet
    out = tmp_path / "ds"
    assert main(["ingest", *map(str, recs[:2]), "--terrain", "concrete", "--out", str(out), "--quiet"]) == 0
    ino = (out / "shards" / "00000" / "patches.npy").stat().st_ino
    assert main(["ingest", str(recs[2]), "--terrain", "concrete", "--out", str(out), "--append", "--quiet"]) == 0
    assert digest(out) == digest(clean)  # the same dataset as ingesting all three at once
    assert (out / "shards" / "00000" / "patches.npy").stat().st_ino == ino
    ds = load(out)
    assert [s.path for s in ds.info.sources] == [str(r) for r in recs]
    assert ds.samples["source"].to_numpy().max() == 2 and ds.samples["id"].is_unique


def test_append_refuses_other_settings(fleet, tmp_path):
    recs, clean = fleet
    topics = tmp_path / "t.toml"
    topics.write_text("[sampling]\nspacing_m = 0.2\n")
    res = run("ingest", recs[0], "--terrain", "concrete", "--out", clean, "--append", "--topics", topics)
    one_line_error(res, str(clean), "was ingested with other settings")


def test_the_shards_of_a_fleet_have_the_recordings_samples(fleet):
    recs, clean = fleet
    ds = load(clean)
    for i, rec in enumerate(recs):
        alone = load(clean / "shards" / f"{i:05d}")
        rows = np.flatnonzero(ds.samples["source"].to_numpy() == i)
        assert alone.info.sources[0].path == str(rec) and len(rows) == len(alone) > 0
        np.testing.assert_array_equal(np.asarray(ds.patches[rows]), np.asarray(alone.patches))
