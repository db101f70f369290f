"""A dataset's samples as a `torch.utils.data.Dataset` of dicts of tensors, read from the shards on demand, for a
`DataLoader` with any number of workers (it pickles as file paths: each worker reads the files itself)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset as TorchDataset

from .patch_store import Patches


class SampleDataset(TorchDataset):
    """Item i: `patches` uint8 [V, S, S, 3] (RGB; invalid views are zeros), `views` bool [V], `features` float32
    [F], `terrain` str ("" where unlabeled), `time_s` float64 (s from its recording's start), `source` int64 (its
    recording, an index into `info.sources`). A batch's patches are read in one pass (`__getitems__`)."""

    def __init__(self, patches: Patches, views: np.ndarray, features: np.ndarray, terrain: list[str | None],
                 time_s: np.ndarray, source: np.ndarray):
        self.patches = patches
        self.views = np.ascontiguousarray(views)
        self.features = np.ascontiguousarray(features, np.float32)
        self.terrain = ["" if t is None else str(t) for t in terrain]
        self.time_s = np.asarray(time_s, np.float64)
        self.source = np.asarray(source, np.int64)

    def __len__(self) -> int:
        return len(self.views)

    def __getitem__(self, i: int) -> dict[str, Any]:
        return self.__getitems__([i])[0]

    def __getitems__(self, indices: list[int]) -> list[dict[str, Any]]:
        idx = np.asarray(indices, np.int64)
        if len(idx) and (idx.min() < -len(self) or idx.max() >= len(self)):
            raise IndexError(f"sample index out of range for {len(self)} samples")
        idx = np.where(idx < 0, idx + len(self), idx)
        patches = torch.from_numpy(np.asarray(self.patches[idx]))
        return [{"patches": patches[k], "views": torch.from_numpy(self.views[i]),
                 "features": torch.from_numpy(self.features[i]), "terrain": self.terrain[i],
                 "time_s": torch.tensor(self.time_s[i], dtype=torch.float64),
                 "source": torch.tensor(self.source[i], dtype=torch.int64)}
                for k, i in enumerate(idx.tolist())]
