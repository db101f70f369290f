"""No dataset without views: a sample none of whose camera views decoded is dropped (counted among the dropped
poses, by reason), and a recording none of whose frames decode is an error naming it, with nothing left behind.

The recordings derive from a short simulated one through `logtools` (mcap + rosbags), their frames emptied."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from tests.cli_helpers import invoke, one_line_error, run
from workbench.datasets import load
from workbench.ingest.pipeline import NO_VIEW_DECODED

from . import logtools as lt


@pytest.fixture(scope="module")
def src(make_recording):
    return make_recording("grass", duration=8.0)


@pytest.fixture(scope="module")
def src_ds(src, tmp_path_factory):
    out = tmp_path_factory.mktemp("views") / "src"
    assert invoke("ingest", src, "--out", out, "--quiet").returncode == 0
    return load(out)


def test_a_recording_without_one_decodable_frame_is_an_error_naming_it(src, tmp_path):
    rec = lt.empty_frames(every=1)(src, tmp_path / "blind.mcap")
    res = run("ingest", rec, "--out", tmp_path / "ds")
    line = one_line_error(res, str(rec), "no samples: none of the")
    assert line.endswith(f"camera frames on {lt.CAMERA} that the samples need could be decoded"), line
    assert sorted(os.listdir(tmp_path)) == ["blind.mcap"]  # no dataset, no .ds.incomplete


def test_a_sample_whose_views_all_failed_to_decode_is_dropped_and_counted(src, src_ds, tmp_path):
    # The first frames carry no bytes: the first samples see the ground only through them.
    first = 40
    rec = lt.edit_messages(lt.CAMERA, lambda k: k < first,
                           lambda msg: dataclasses.replace(msg, data=np.zeros(0, np.uint8)))(src, tmp_path / "r.mcap")
    res = invoke("ingest", rec, "--out", tmp_path / "ds")
    assert res.returncode == 0, res.stderr
    ds = load(tmp_path / "ds")
    lost = len(src_ds) - len(ds)
    assert lost > 0 and len(ds) > 0
    assert ds.views.any(axis=1).all()  # every sample kept has a view to train on
    assert ds.info.n_samples == len(ds) == ds.info.sources[0].n_samples
    source = ds.info.sources[0]
    assert source.dropped[NO_VIEW_DECODED] == lost
    warning = next(w for w in source.warnings if "could not be decoded" in w)
    assert warning.endswith(f"their views are marked invalid; the {lost} samples left without a view are dropped")
    assert f"workbench ingest: warning: {rec}: {warning}" in res.stderr
    # The samples kept are the intact log's last ones, each view that decoded as it was there.
    np.testing.assert_allclose(ds.samples["time_s"], src_ds.samples["time_s"][lost:], atol=1e-9)
    np.testing.assert_allclose(ds.features, src_ds.features[lost:], atol=1e-6, rtol=0)
    valid = ds.views
    assert (src_ds.views[lost:] | ~valid).all()
    np.testing.assert_array_equal(np.asarray(ds.patches)[valid], np.asarray(src_ds.patches)[lost:][valid])
    assert load(tmp_path / "ds", verify=True)  # the shrunk patches.npy matches its recorded size and hash
