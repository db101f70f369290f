"""Which torch device `train` and `adapt` use: `--device auto|cpu|cuda` resolved once, at the command's edge."""

from __future__ import annotations

import os

from .errors import WorkbenchError

DEVICES = ("auto", "cpu", "cuda")  # what --device accepts


def resolve_device(name: str) -> str:
    """The device `--device NAME` trains on: auto takes a CUDA GPU where torch sees one, else the CPU."""
    import torch  # here, not at import: the CLI starts without loading torch

    if name not in DEVICES:
        raise WorkbenchError(f"--device must be one of {', '.join(DEVICES)}, not {name!r}")
    cuda = torch.cuda.is_available()
    if name == "cuda" and not cuda:
        raise WorkbenchError(f"--device cuda: torch {torch.__version__} sees no CUDA device here (use --device cpu "
                             "or auto)")
    chosen = ("cuda" if cuda else "cpu") if name == "auto" else name
    if chosen == "cuda":  # cuBLAS is deterministic only with a fixed workspace (use_deterministic_algorithms)
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    return chosen
