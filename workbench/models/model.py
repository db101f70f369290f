"""A trained PATERN model: the four networks, feature normalisation and what they were made from, on disk as
`model.json` + `model.safetensors` (never a pickle)."""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file

from ..errors import WorkbenchError
from .networks import Architecture, ProprioEncoder, Utility, VisualEncoder
from .preferences import Preferences, parse

FORMAT = "workbench-model"
VERSION = 2  # 2: f_vis gained vis_pool / vis_padding (version-1 models load with the layout they had)
META_FILE, WEIGHTS_FILE = "model.json", "model.safetensors"
_NETS = ("f_vis", "f_pro", "u_vis", "u_pro")


class PaternModel:
    """Embeds patches and proprioceptive features, gives both utilities and the planning cost exp(-u_vis)."""

    def __init__(self, arch: Architecture, n_features: int, meta: dict[str, Any]):
        self.arch, self.n_features, self.meta = arch, n_features, meta
        self.f_vis, self.f_pro = VisualEncoder(arch), ProprioEncoder(n_features, arch)
        self.u_vis, self.u_pro = Utility(arch), Utility(arch)
        norm = meta.get("normalization") or {}
        self.mean = np.asarray(norm.get("mean", np.zeros(n_features)), np.float32)
        self.std = np.asarray(norm.get("std", np.ones(n_features)), np.float32)
        self.eval()

    # -- the networks as one module set
    def modules(self) -> dict[str, torch.nn.Module]:
        return {name: getattr(self, name) for name in _NETS}

    def eval(self) -> "PaternModel":
        for m in self.modules().values():
            m.eval()
        return self

    @property
    def preferences(self) -> Preferences:
        return parse(self.meta["preferences"])

    @property
    def feature_names(self) -> list[str]:
        return list(self.meta["feature_names"])

    # -- inference on numpy arrays
    def normalize(self, features: np.ndarray) -> np.ndarray:
        return ((np.asarray(features, np.float32) - self.mean) / self.std).astype(np.float32)

    @torch.no_grad()
    def embed_patches(self, patches: np.ndarray, batch: int = 512) -> np.ndarray:
        """φ_vis of uint8 RGB patches (N, 64, 64, 3)."""
        out = [self.f_vis(torch.from_numpy(np.ascontiguousarray(patches[i:i + batch])).permute(0, 3, 1, 2)).numpy()
               for i in range(0, len(patches), batch)]
        return np.concatenate(out) if out else np.zeros((0, self.arch.embed_dim), np.float32)

    def embed_views(self, patches: np.ndarray, views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For samples of V views (N, V, 64, 64, 3) with validity (N, V): φ_vis of every view (N, V, 8) and
        u_vis averaged over each sample's valid views (N,)."""
        n, v = views.shape
        phi = self.embed_patches(patches.reshape(-1, *patches.shape[2:])).reshape(n, v, -1)
        u = self.utility_vis(phi.reshape(-1, phi.shape[-1])).reshape(n, v)
        return phi, (u * views).sum(1) / np.maximum(views.sum(1), 1)

    @torch.no_grad()
    def embed_features(self, features: np.ndarray) -> np.ndarray:
        """φ_pro of raw proprioceptive feature vectors (N, F); normalisation is part of the model."""
        return self.f_pro(torch.from_numpy(self.normalize(features))).numpy()

    @torch.no_grad()
    def utility_vis(self, phi_vis: np.ndarray) -> np.ndarray:
        return self.u_vis(torch.from_numpy(np.asarray(phi_vis, np.float32))).numpy()

    @torch.no_grad()
    def utility_pro(self, phi_pro: np.ndarray) -> np.ndarray:
        return self.u_pro(torch.from_numpy(np.asarray(phi_pro, np.float32))).numpy()

    def cost(self, patches: np.ndarray) -> np.ndarray:
        """The planning cost exp(-u_vis(f_vis(patch))) of each patch."""
        return np.exp(-self.utility_vis(self.embed_patches(patches)))

    # -- disk
    def save(self, path: str | Path, force: bool = False) -> Path:
        """Write `path/` atomically: a temporary folder renamed into place once complete."""
        path = Path(path)
        if path.exists() and not force:
            raise WorkbenchError("already exists (use --force to overwrite)", path)
        if path.exists() and not (path / META_FILE).is_file():
            raise WorkbenchError("exists and is not a workbench model; refusing to overwrite it", path)
        tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        try:
            tensors = {f"{name}.{k}": v.detach().contiguous() for name, m in self.modules().items()
                       for k, v in m.state_dict().items()}
            save_file(tensors, str(tmp / WEIGHTS_FILE), metadata={"format": "pt", "workbench": FORMAT})
            os.chmod(tmp / WEIGHTS_FILE, 0o644)  # safetensors writes 0600; the model is meant to be shared
            meta = dict(self.meta, format=FORMAT, version=VERSION, architecture=asdict(self.arch),
                        n_features=self.n_features,
                        normalization={"mean": self.mean.tolist(), "std": self.std.tolist()})
            (tmp / META_FILE).write_text(json.dumps(_finite(meta), indent=1, sort_keys=True, allow_nan=False) + "\n")
            if path.exists():
                old = path.with_name(f".{path.name}.old-{os.getpid()}")
                os.rename(path, old)
                os.rename(tmp, path)
                shutil.rmtree(old)
            else:
                os.rename(tmp, path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return path


def _finite(x: Any) -> Any:
    """JSON has no NaN: an undefined metric (e.g. no validation pairs) is written as null."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def load(path: str | Path) -> PaternModel:
    """A model folder written by `PaternModel.save`; tensors come from safetensors, never from a pickle."""
    path = Path(path)
    meta_path = path / META_FILE
    if not meta_path.is_file():
        raise WorkbenchError(f"not a workbench model (no {META_FILE})", path)
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"corrupt {META_FILE}: {e}", path) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise WorkbenchError(f"{META_FILE} is not a {FORMAT} description", path)
    if int(meta.get("version", 0)) > VERSION:
        raise WorkbenchError(f"model format version {meta['version']} is newer than this workbench reads ({VERSION})",
                             path)
    try:
        # Models written before vis_pool/vis_padding existed had padded convolutions on the full-size patch.
        arch_meta = {"vis_pool": 1, "vis_padding": 2, **meta["architecture"]}
        arch = Architecture(**{k: tuple(v) if isinstance(v, list) else v for k, v in arch_meta.items()})
        model = PaternModel(arch, int(meta["n_features"]), meta)
        tensors = load_file(str(path / WEIGHTS_FILE))
        for name, module in model.modules().items():
            prefix = f"{name}."
            module.load_state_dict({k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)})
    except Exception as e:  # noqa: BLE001 - safetensors raises its own error type for damaged files
        raise WorkbenchError(f"cannot load model ({WEIGHTS_FILE} or {META_FILE} damaged): "
                             f"{(str(e).splitlines() or [type(e).__name__])[0]}", path) from None
    return model.eval()
