"""Retraining's split and sampling for small clusters: what trains, and how often each label is drawn."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.models.training import TrainConfig, TrainingData, _rank_pairs, _triplets, label_weights, split


def _data(labels: list[str], source: list[int]) -> TrainingData:
    n = len(labels)
    return TrainingData(np.zeros((n, 1, 2, 2, 3), np.uint8), np.ones((n, 1), bool), np.zeros((n, 2), np.float32),
                        np.array(labels), np.array(source), np.arange(n) * 0.1)  # a sample every 0.1 s


def test_the_ordinary_split_leaves_a_short_stretch_no_training_sample():
    # 8 samples (0.7 s) of a cluster after 200 known ones: 2 to validation, the 6 before it within the 2 s guard.
    labels = ["grass"] * 200 + ["novel-1≈concrete"] * 8
    data = _data(labels, [0] * 208)
    tr, va = split(data, TrainConfig())
    novel = np.arange(200, 208)
    assert np.isin(novel, tr).sum() == 0 and np.isin(novel, va).sum() == 2
    keep = np.zeros(208, bool)
    keep[novel] = True
    tr2, va2 = split(data, TrainConfig(), train_only=keep)
    assert np.isin(novel, tr2).all() and not np.isin(novel, va2).any()
    # The known stretch is split as before: what it trains and validates on does not depend on the mask.
    assert list(va2) == list(va[~np.isin(va, novel)]) and set(tr2) - set(novel) == set(tr)


def test_balanced_triplets_draw_every_label_alike():
    labels = np.array(["a"] * 900 + ["b"] * 90 + ["c"] * 10)
    idx = np.arange(len(labels))
    rng = np.random.default_rng(0)
    a, p, n = _triplets(labels, idx, rng, "clusters")
    assert len(a) == len(idx)
    share = {t: float(np.mean(labels[a] == t)) for t in "abc"}
    assert all(abs(s - 1 / 3) < 0.05 for s in share.values()), share
    assert (labels[p] == labels[a]).all() and (labels[n] != labels[a]).all()
    neg = {t: float(np.mean(labels[n] == t)) for t in "abc"}
    assert all(abs(s - 1 / 3) < 0.05 for s in neg.values()), neg
    # Uniform (the paper's): anchors are every sample once, so the small label is 1 % of them.
    a0, _, n0 = _triplets(labels, idx, np.random.default_rng(0))
    assert sorted(a0) == list(idx) and float(np.mean(labels[a0] == "c")) == pytest.approx(0.01)


def test_balanced_rank_pairs_touch_a_small_label():
    labels = np.array(["a"] * 990 + ["c"] * 10)
    w = label_weights(labels)
    assert w.sum() == pytest.approx(1.0) and w[labels == "c"].sum() == pytest.approx(0.5)
    ranks = np.where(labels == "a", 2, 1)
    pairs = _rank_pairs(ranks, 8000, np.random.default_rng(1), w)
    touched = np.mean((labels[pairs[:, 0]] == "c") | (labels[pairs[:, 1]] == "c"))
    uniform = _rank_pairs(ranks, 8000, np.random.default_rng(1))
    touched0 = np.mean((labels[uniform[:, 0]] == "c") | (labels[uniform[:, 1]] == "c"))
    assert touched > 0.7 and touched0 < 0.03


def test_an_unknown_balance_is_refused():
    from workbench.adapt.pipeline import AdaptConfig

    with pytest.raises(WorkbenchError, match="balance must be one of clusters, none"):
        AdaptConfig(balance="labels")
