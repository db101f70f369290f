"""Training reads patches from the dataset's files as it goes (never the whole array), and gives the very model it
would from the same patches in memory; `--device` is resolved at the command's edge."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from safetensors.torch import save

from tests.cli_helpers import one_line_error, run
from workbench.datasets.patch_store import PatchStore
from workbench.devices import resolve_device
from workbench.models import model as model_module
from workbench.models import training as training_module
from workbench.models.data import labeled_data
from workbench.models.preferences import parse
from workbench.models.training import TrainConfig, train


def _weights(model) -> bytes:
    return save({f"{n}.{k}": v for n, m in model.modules().items() for k, v in m.state_dict().items()})


def test_training_from_the_files_equals_training_from_memory(known_datasets, monkeypatch):
    data, meta = labeled_data([str(p) for p in known_datasets], parse(["concrete", "grass", "marble_rocks"]), "p")
    assert isinstance(data.patches, PatchStore)
    reads: list[int] = []
    one_view: list[int] = []  # reads of one view per row: training batches and validation
    real = PatchStore.take

    def counting(self, rows, views=None):
        reads.append(int(np.size(rows)) * (1 if views is not None else self.row_shape[0]))
        if views is not None:
            one_view.append(int(np.size(rows)))
        return real(self, rows, views)

    monkeypatch.setattr(PatchStore, "take", counting)
    monkeypatch.setattr(model_module, "EMBED_BLOCK", 256)  # several blocks even of these small logs
    monkeypatch.setattr(training_module, "VAL_BLOCK", 16)
    cfg = TrainConfig(epochs=2, utility_epochs=2, seed=5, batch_vis=32)
    streamed = train(data, meta, cfg)
    # No read ever asked for more than a block of patches: the array was never materialised whole.
    n_views = len(data.patches) * data.patches.shape[1]
    assert reads and max(reads) < n_views / 2, (max(reads), n_views)
    # Nor validation, whose triplets (here 3 x 72 samples) grow with the data: 16 at a time.
    assert streamed.meta.training.n_val > 32 and max(one_view) <= 32, (max(one_view), streamed.meta.training.n_val)
    monkeypatch.setattr(PatchStore, "take", real)
    in_memory = train(dataclasses.replace(data, patches=np.asarray(data.patches)), meta, cfg)
    assert _weights(streamed) == _weights(in_memory)
    assert streamed.meta.metrics == in_memory.meta.metrics
    assert streamed.meta.training.config["device"] == "cpu"


def test_device_auto_is_the_cpu_without_cuda_and_cuda_is_refused(tmp_path, known_datasets, prefs_file):
    if torch.cuda.is_available():
        assert resolve_device("auto") == "cuda"
        return
    assert resolve_device("auto") == "cpu" and resolve_device("cpu") == "cpu"
    res = run("train", *known_datasets, "--preferences", prefs_file, "--out", tmp_path / "m", "--device", "cuda")
    one_line_error(res, "--device cuda", "sees no CUDA device")
    assert not (tmp_path / "m").exists()
