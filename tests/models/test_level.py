"""anchor_level: a utility moved to a given mean over given samples, its ranking untouched."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from workbench.models.level import anchor_level
from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel
from workbench.models.networks import Architecture


@pytest.mark.parametrize("target", [0.4, 2.0, 6.5])
def test_the_mean_utility_lands_on_the_target_and_the_order_stays(target):
    torch.manual_seed(0)
    model = PaternModel(Architecture(), 4, ModelMeta(preferences=[["a"], ["b"]], feature_names=list("wxyz")),
                        mean=np.zeros(4, np.float32), std=np.ones(4, np.float32))
    phi = np.random.default_rng(0).normal(size=(50, 3, 8)).astype(np.float32)
    views = np.ones((50, 3), bool)
    views[::4, 2] = False  # invalid views take no part in the mean
    before = model.utility_vis(phi.reshape(-1, 8))
    shift = anchor_level(model, phi, views, target)
    after = model.utility_vis(phi.reshape(-1, 8))
    per_sample = (after.reshape(50, 3) * views).sum(1) / views.sum(1)  # as embed_views averages a sample's views
    assert per_sample.mean() == pytest.approx(target, rel=1e-5)
    assert np.array_equal(np.argsort(before, kind="stable"), np.argsort(after, kind="stable"))
    assert (shift < 0) == (target > before[views.reshape(-1)].mean())
