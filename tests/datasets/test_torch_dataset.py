"""`Dataset.torch()`: a torch Dataset of dicts of tensors that a DataLoader batches, with workers, exactly as the
dataset holds them."""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import DataLoader

from workbench.datasets import load, merge

from .conftest import make_content, write


def test_a_dataloader_with_workers_gives_the_datasets_samples(tmp_path):
    a, b = write(tmp_path / "a", make_content(seed=1)), write(tmp_path / "b", make_content(seed=2, n=12))
    ds = load(merge([a, b], tmp_path / "ds"))
    loader = DataLoader(ds.torch(), batch_size=5, shuffle=True, num_workers=2,
                        generator=torch.Generator().manual_seed(0))
    seen = []
    for batch in loader:
        assert set(batch) == {"patches", "views", "features", "terrain", "time_s", "source"}
        assert batch["patches"].dtype == torch.uint8 and batch["patches"].shape[1:] == (3, 64, 64, 3)
        assert batch["views"].dtype == torch.bool and batch["features"].dtype == torch.float32
        assert batch["time_s"].dtype == torch.float64 and batch["source"].dtype == torch.int64
        for k in range(len(batch["time_s"])):
            # Find the row by its (source, time): then every field must be that row's.
            i = int(np.flatnonzero((ds.samples["source"].to_numpy() == int(batch["source"][k]))
                                   & (ds.samples["time_s"].to_numpy() == float(batch["time_s"][k])))[0])
            seen.append(i)
            np.testing.assert_array_equal(batch["patches"][k].numpy(), np.asarray(ds.patches[i]))
            np.testing.assert_array_equal(batch["views"][k].numpy(), ds.views[i])
            np.testing.assert_array_equal(batch["features"][k].numpy(), ds.features[i])
            assert batch["terrain"][k] == (ds.labels[i] or "")
    assert sorted(seen) == list(range(len(ds)))  # every sample exactly once
