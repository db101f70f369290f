"""A camera frame sent twice (the same header stamp) is dropped, the first in log order kept: it never becomes a
second view of a sample, and the log gives the dataset of the log without the copies."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from workbench.datasets import load

from . import logtools as lt
from .test_inputs import DURATION, assert_same_dataset, ingest


def _frames_sent_twice(every: int) -> lt.Variant:
    """Every `every`-th camera frame (from the first) is published twice: the copy 1 µs later in log time, with the
    same header stamp but a black image, so that a view taken from a copy shows."""
    count = [0]

    def fn(tp, mt, t, msg):
        if tp != lt.CAMERA:
            return [(tp, mt, t, msg)]
        count[0] += 1
        if (count[0] - 1) % every:
            return [(tp, mt, t, msg)]
        h, w = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR).shape[:2]
        black = np.frombuffer(cv2.imencode(".jpg", np.zeros((h, w, 3), np.uint8))[1].tobytes(), np.uint8)
        return [(tp, mt, t, msg), (tp, mt, t + 1000, dataclasses.replace(msg, data=black))]
    return lt.Variant(fn)


def test_duplicate_camera_stamps_are_dropped_keeping_the_first(make_recording, tmp_path):
    src = make_recording("grass", duration=DURATION)  # test_inputs' source log (made once per session)
    src_ds = load(ingest(src, tmp_path / "src_ds"))
    n_frames = sum(1 for topic, *_ in lt.iter_raw(src) if topic == lt.CAMERA)
    ds = load(ingest(_frames_sent_twice(every=3)(src, tmp_path / "twice.mcap"), tmp_path / "ds"))
    n_copies = (n_frames + 2) // 3
    assert f"{lt.CAMERA}: {n_copies} duplicate stamps dropped" in ds.info.sources[0].warnings
    # No copy became a view: the samples, views and patches of the log without copies.
    assert_same_dataset(ds, src_ds)
    patches = np.asarray(ds.patches)
    for i in range(len(ds)):
        views = patches[i][ds.views[i]]
        assert all(v.max() > 0 for v in views), f"sample {i} has a view from a (black) copy"
        assert len({v.tobytes() for v in views}) == len(views), f"sample {i} has two views of one frame"
