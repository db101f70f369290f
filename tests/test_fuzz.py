"""bench/fuzz.py's seeded subset: ~200 mutated recordings (every format), datasets, models and ingests, each in a
forked worker with a deadline: none may end in a traceback, a hang or a crash, and every error names the file in
one line. Then one test per class of bug the fuzzer found, each a deterministic mutation."""

from __future__ import annotations

import json
import re
import shutil
import sqlite3
import sys
import warnings
from contextlib import closing
from pathlib import Path

import numpy as np
import pytest

from tests.datasets.conftest import drop_checksums, make_content, write
from tests.ros.test_reader import write_sample
from workbench.datasets import load
from workbench.errors import WorkbenchError
from workbench.models import load as load_model
from workbench.ros.reader import open_recording
from workbench.ros.timespan import Span, consistent_span

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
import fuzz  # noqa: E402
from fuzz_cases import make_seeds  # noqa: E402

T0 = 1_700_000_000_000_000_000
SUBSET = {"mcap": 30, "mcap-ros1": 30, "bag": 25, "ros2-sqlite3": 25, "ros2-mcap": 25, "dataset": 30, "model": 25,
          "ingest": 10}


@pytest.fixture(scope="module")
def seeds(tmp_path_factory) -> dict[str, Path]:
    return make_seeds(tmp_path_factory.mktemp("fuzz-seeds"))


def test_seeded_fuzz_subset_has_no_traceback_hang_or_crash(seeds, tmp_path):
    assert sum(SUBSET.values()) == 200
    results = fuzz.run(list(SUBSET), SUBSET, seeds, tmp_path, seed=1, workers=2, timeout=60, quiet=True)
    for target, n in SUBSET.items():
        counts, examples, _ = results[target]
        assert sum(counts.values()) == n
        assert counts["ok"] + counts["error"] == n, (target, examples)
    # the mutations reach both outcomes: some inputs still read (with warnings), others are refused
    assert sum(results[t][0]["error"] for t in SUBSET) > 20 and sum(results[t][0]["ok"] for t in SUBSET) > 20


def test_a_case_is_the_same_every_time(seeds, tmp_path):
    once = fuzz.run_case("bag", 5, 17, seeds, tmp_path / "a")
    assert fuzz.run_case("bag", 5, 17, seeds, tmp_path / "b")[0] == once[0]
    assert once[1].split(" -> ")[0] == fuzz.run_case("bag", 5, 17, seeds, tmp_path / "a")[1].split(" -> ")[0]


def test_an_npy_header_with_a_bracket_left_open_is_a_one_line_error(tmp_path):
    """numpy's header parser raised tokenize.TokenError (not a ValueError) for `'shape': (20, 3, 64, 64, 3 ,`."""
    out = write(tmp_path / "ds", make_content())
    data = bytearray((out / "patches.npy").read_bytes())
    close = data.index(b")", 10)
    data[close] = ord(" ")  # same size: only the header is wrong
    (out / "patches.npy").write_bytes(bytes(data))
    with pytest.raises(WorkbenchError) as info:
        load(out)
    assert str(info.value) == (f"{out / 'patches.npy'}: cannot read (('EOF in multi-line statement', (2, 0))); "
                               "truncated or corrupt?")
    assert np.asarray(load(write(tmp_path / "ok", make_content())).features).shape == (20, 5)


def _edited_model(seeds: dict[str, Path], tmp_path: Path, edit) -> Path:
    out = tmp_path / "model"
    shutil.copytree(seeds["model"], out)
    meta = json.loads((out / "model.json").read_text())
    edit(meta)
    (out / "model.json").write_text(json.dumps(meta))
    return out


def _model_error(path: Path) -> str:
    with pytest.raises(WorkbenchError) as info:
        load_model(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{path}: model.json: ")
    return text[len(f"{path}: model.json: "):]


@pytest.mark.parametrize("key, value, said", [
    ("embed_dim", None, "architecture.embed_dim is null, not a count like 8"),  # was a TypeError in torch.empty
    ("vis_channels", [32, 64], "architecture.vis_channels is [32, 64], not a count like [32, 64, 128]"),
    ("pro_hidden", 2**40, "architecture.pro_hidden is 1099511627776, not a count like 16"),  # was a 2**40-row tensor
    ("normalize_vis", 1, "architecture.normalize_vis is 1, not true or false"),
])
def test_a_damaged_architecture_is_a_one_line_error(seeds, tmp_path, key, value, said):
    assert _model_error(_edited_model(seeds, tmp_path, lambda m: m["architecture"].update({key: value}))) == said


def test_an_architecture_that_does_not_fit_the_patch_is_a_one_line_error(seeds, tmp_path):
    """Weights of the right shapes, pooled 8x: a 64-pixel patch is then too small for the convolutions (a
    RuntimeError at the first cost map, before)."""
    path = _edited_model(seeds, tmp_path, lambda m: m["architecture"].update(vis_pool=8))
    assert _model_error(path).startswith("its architecture does not fit a 64-pixel patch: Calculated padded input "
                                         "size per channel")


@pytest.mark.parametrize("value, said", [
    (1.5, "normalization is not an object"),  # was a TypeError (`in` on a float)
    ({"mean": "abc"}, "normalization.mean holds other than finite numbers"),
    ({"std": [float("nan")] * 3}, "normalization.std holds other than finite numbers above 0"),
])
def test_a_damaged_normalization_is_a_one_line_error(seeds, tmp_path, value, said):
    assert _model_error(_edited_model(seeds, tmp_path, lambda m: m.update(normalization=value))) == said


def test_log_times_at_both_ends_of_int64_do_not_overflow():
    """A damaged log time (MCAP's are uint64, read as int64) near ±2**63: the span's gaps overflowed int64, with
    a RuntimeWarning printed and the outlier taken for the start."""
    busy = T0 + np.arange(100) * 5_000_000
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert consistent_span(np.concatenate([busy, [-(2**63), 2**63 - 1]])) == Span(int(busy[0]), int(busy[-1]))


def test_a_parquet_footer_naming_a_column_in_other_than_utf8_is_a_one_line_error(tmp_path):
    """pyarrow decodes the footer's column names when asked for the schema: a flipped byte there was a
    UnicodeDecodeError (the dataset's checksums left out, as a dataset written before them has none)."""
    out = drop_checksums(write(tmp_path / "ds", make_content()))
    data = bytearray((out / "samples.parquet").read_bytes())
    data[data.index(b"terrain")] = 0xF9  # the first: the footer's schema, after the column chunks
    (out / "samples.parquet").write_bytes(bytes(data))
    with pytest.raises(WorkbenchError) as info:
        load(out)
    assert str(info.value) == (f"{out / 'samples.parquet'}: not a readable parquet file ('utf-8' codec can't decode "
                               "byte 0xf9 in position 0: invalid start byte)")


def test_a_db3_message_stored_as_a_number_is_a_one_line_error(tmp_path):
    """sqlite keeps any type in any column: a flipped byte in a record's header made a message's data an integer,
    which rosbags handed on to the CDR decoder (a TypeError)."""
    bag = write_sample(tmp_path / "bag", "ros2-sqlite3")
    [db] = bag.glob("*.db3")
    with closing(sqlite3.connect(db)) as con, con:
        con.execute("UPDATE messages SET data = 7 WHERE id = (SELECT MIN(id) FROM messages)")
    with pytest.raises(WorkbenchError) as info:
        with open_recording(bag) as rec:
            list(rec.messages())
    assert re.fullmatch(rf"{re.escape(str(bag))}: cannot read messages: a message on /\S+ at \d+ ns is stored as int, "
                        "not bytes", str(info.value)), str(info.value)


def test_a_patch_scale_too_large_for_a_float_is_a_one_line_error(seeds, tmp_path):
    """JSON allows integers of any size: a px_per_m of 10**400 was an OverflowError (found: dataset case 7132)."""
    outcome, detail = fuzz.run_case("dataset", 0, 7132, seeds, tmp_path / "c")
    assert outcome == "error" and detail.endswith("bad patch geometry 64 px at inf px/m"), detail
