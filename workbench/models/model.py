"""A trained PATERN model: the four networks, feature normalisation and what they were made from, on disk as
`model.json` + `model.safetensors` (never a pickle)."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from ..datasets.patch_store import Patches
from ..errors import WorkbenchError
from ..files import atomic_output, check_out, library_write_error
from ..records import RecordError, from_json, to_json
from .meta import ModelMeta, relocated
from .networks import Architecture, ProprioEncoder, Utility, VisualEncoder
from .preferences import Preferences, parse

FORMAT = "workbench-model"
VERSION = 2  # 2: f_vis gained vis_pool / vis_padding (version-1 models load with the layout they had)
META_FILE, WEIGHTS_FILE = "model.json", "model.safetensors"
# model.json's "paths": the input paths it records are relative to the model folder, so that a model and its data
# moved together, or read from another directory, still find each other. Absent: as the command was given them.
MODEL_RELATIVE = "relative to the model folder"
_NETS = ("f_vis", "f_pro", "u_vis", "u_pro")
EMBED_BLOCK = 4096  # patches read and embedded at a time by embed_views (50 MB of 64x64 RGB): bounds its memory


class PaternModel:
    """Embeds patches and proprioceptive features, gives both utilities and the planning cost exp(-u_vis)."""

    def __init__(self, arch: Architecture, n_features: int, meta: ModelMeta, *, mean: np.ndarray | None = None,
                 std: np.ndarray | None = None):
        self.arch, self.n_features, self.meta = arch, n_features, meta
        self.f_vis, self.f_pro = VisualEncoder(arch), ProprioEncoder(n_features, arch)
        self.u_vis, self.u_pro = Utility(arch), Utility(arch)
        # The feature normalisation is part of the model: f_pro sees normalised features.
        self.mean = np.asarray(np.zeros(n_features) if mean is None else mean, np.float32)
        self.std = np.asarray(np.ones(n_features) if std is None else std, np.float32)
        self.file_version = VERSION  # the format version it was read from (saving writes the current one)
        self.path: Path | None = None  # the folder it was loaded from (named in messages), None: made here
        self.eval()

    # -- the networks as one module set
    def modules(self) -> dict[str, torch.nn.Module]:
        return {name: getattr(self, name) for name in _NETS}

    def eval(self) -> PaternModel:
        for m in self.modules().values():
            m.eval()
        return self

    def to(self, device: torch.device) -> PaternModel:
        """Move every network to `device`; the numpy methods below send their inputs there and bring results back."""
        for m in self.modules().values():
            m.to(device)
        return self

    @property
    def device(self) -> torch.device:
        return next(self.f_vis.parameters()).device

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.ascontiguousarray(array)).to(self.device)

    @property
    def preferences(self) -> Preferences:
        return parse(self.meta.preferences)

    @property
    def feature_names(self) -> list[str]:
        return list(self.meta.feature_names)

    # -- inference on numpy arrays
    def normalize(self, features: np.ndarray) -> np.ndarray:
        return ((np.asarray(features, np.float32) - self.mean) / self.std).astype(np.float32)

    @torch.no_grad()
    def embed_patches(self, patches: np.ndarray, batch: int = 512) -> np.ndarray:
        """φ_vis of uint8 RGB patches (N, 64, 64, 3)."""
        out = [self.f_vis(self._tensor(patches[i:i + batch]).permute(0, 3, 1, 2)).cpu().numpy()
               for i in range(0, len(patches), batch)]
        return np.concatenate(out) if out else np.zeros((0, self.arch.embed_dim), np.float32)

    def embed_views(self, patches: Patches, views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For samples of V views (N, V, 64, 64, 3) with validity (N, V): φ_vis of every view (N, V, 8) and
        u_vis averaged over each sample's valid views (N,)."""
        n, v = views.shape
        # In blocks of samples: `patches` may be a store on disk that is never read whole.
        step = max(1, EMBED_BLOCK // max(v, 1))
        phi = np.concatenate([self.embed_patches(np.asarray(patches[i:i + step]).reshape(-1, *patches.shape[2:]))
                              .reshape(-1, v, self.arch.embed_dim) for i in range(0, n, step)]
                             ) if n else np.zeros((0, v, self.arch.embed_dim), np.float32)
        u = self.utility_vis(phi.reshape(-1, phi.shape[-1])).reshape(n, v)
        return phi, (u * views).sum(1) / np.maximum(views.sum(1), 1)

    @torch.no_grad()
    def embed_features(self, features: np.ndarray) -> np.ndarray:
        """φ_pro of raw proprioceptive feature vectors (N, F); normalisation is part of the model."""
        return self.f_pro(self._tensor(self.normalize(features))).cpu().numpy()

    @torch.no_grad()
    def utility_vis(self, phi_vis: np.ndarray) -> np.ndarray:
        return self.u_vis(self._tensor(np.asarray(phi_vis, np.float32))).cpu().numpy()

    @torch.no_grad()
    def utility_pro(self, phi_pro: np.ndarray) -> np.ndarray:
        return self.u_pro(self._tensor(np.asarray(phi_pro, np.float32))).cpu().numpy()

    def cost(self, patches: np.ndarray) -> np.ndarray:
        """The planning cost exp(-u_vis(f_vis(patch))) of each patch."""
        return np.exp(-self.utility_vis(self.embed_patches(patches)))

    # -- disk
    def save(self, path: str | Path, force: bool = False) -> Path:
        """Write `path/` atomically: a temporary folder renamed into place once complete."""
        path = Path(path)
        check_out(path, force, replaceable=lambda p: (p / META_FILE).is_file(), what="model")
        tensors = {f"{name}.{k}": v.detach().contiguous() for name, m in self.modules().items()
                   for k, v in m.state_dict().items()}
        if bad := _non_finite(tensors):  # training diverged: such a model costs everything NaN
            raise WorkbenchError(f"refusing to save a model with NaN or infinite weights ({bad})", path)
        with atomic_output(path, folder=True) as tmp:
            # One metadata key: safetensors writes its metadata map in no fixed order, so two keys would make the
            # bytes of equal weights differ between runs (model.json says what the file is).
            try:
                save_file(tensors, str(tmp / WEIGHTS_FILE), metadata={"format": "pt"})
            except SafetensorError as e:  # a full disk, in Rust's words
                raise library_write_error(e, path) from None
            os.chmod(tmp / WEIGHTS_FILE, 0o644)  # safetensors writes 0600; the model is meant to be shared
            on_disk = relocated(self.meta, lambda p, optional: _to_disk(p, path, optional))
            meta = dict(to_json(on_disk), format=FORMAT, version=VERSION, paths=MODEL_RELATIVE,
                        architecture=asdict(self.arch), n_features=self.n_features,
                        normalization={"mean": self.mean.tolist(), "std": self.std.tolist()})
            (tmp / META_FILE).write_text(json.dumps(to_json(meta), indent=1, sort_keys=True, allow_nan=False) + "\n")
        return path


def load(path: str | Path) -> PaternModel:
    """Load a model folder written by `PaternModel.save` (`workbench train`, `adapt`, `label`).

    Tensors come from safetensors, never from a pickle.

    Args:
        path: the model folder (model.json and model.safetensors).

    Returns:
        The model: `embed_patches`, `embed_features`, `utility_vis`, `utility_pro`, `cost`; `meta` is model.json.

    Raises:
        WorkbenchError: naming the file that is missing, damaged or not a workbench model.
    """
    path = Path(path)
    meta_path = path / META_FILE
    if not meta_path.is_file():
        raise WorkbenchError(f"not a workbench model (no {META_FILE})", path)
    try:
        raw = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"corrupt {META_FILE}: {e}", path) from None
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise WorkbenchError(f"{META_FILE} is not a {FORMAT} description", path)
    try:
        version = int(raw.pop("version", 0))
    except (TypeError, ValueError):
        raise WorkbenchError(f"{META_FILE} has no format version number", path) from None
    if version > VERSION:
        raise WorkbenchError(f"model format version {version} is newer than this workbench reads ({VERSION})", path)
    raw.pop("format")
    model_relative = raw.pop("paths", None) == MODEL_RELATIVE
    try:
        n_features = raw.pop("n_features")
        # Models written before vis_pool/vis_padding existed had padded convolutions on the full-size patch.
        arch = _architecture(raw.pop("architecture"), path)
        norm = raw.pop("normalization", None) or {}
        meta = relocated(from_json(ModelMeta, raw, META_FILE),
                         lambda p, optional: _from_disk(p, path, model_relative, optional))
    except KeyError as e:
        raise WorkbenchError(f"{META_FILE} has no {e.args[0]!r}", path) from None
    except (RecordError, TypeError) as e:
        raise WorkbenchError(f"{META_FILE} does not describe a model: {e}", path) from None
    mean, std = (_vector(norm, k, path) for k in ("mean", "std"))
    if meta.preferences or meta.method != "rca":  # RCA on unlabeled data has no ranking; PATERN needs one
        try:
            parse(meta.preferences)
        except WorkbenchError as e:
            raise WorkbenchError(f"{META_FILE}: preferences: {e}", path) from None
    if not isinstance(n_features, int) or len(meta.feature_names) != n_features or any(
            v is not None and v.shape != (n_features,) for v in (mean, std)):
        raise WorkbenchError(f"{META_FILE}: feature_names and normalization must have n_features = {n_features} "
                             "entries", path)
    model = PaternModel(arch, n_features, meta, mean=mean, std=std)
    model.file_version, model.path = version, path
    try:
        tensors = load_file(str(path / WEIGHTS_FILE))
        for name, module in model.modules().items():
            prefix = f"{name}."
            module.load_state_dict({k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)})
    except (OSError, SafetensorError, RuntimeError, ValueError) as e:  # missing, damaged or mismatched tensors
        raise WorkbenchError(f"cannot load model ({WEIGHTS_FILE} damaged or not this model's): "
                             f"{(str(e).splitlines() or [type(e).__name__])[0]}", path) from None
    if bad := _non_finite(tensors):
        raise WorkbenchError(f"{WEIGHTS_FILE} holds NaN or infinite weights ({bad})", path)
    size = meta.patch.get("size_px") if isinstance(meta.patch, dict) else None
    size = size if isinstance(size, int) and 0 < size <= MAX_WIDTH else 64
    try:  # weights of the right shapes can still be laid out for another patch (vis_pool, vis_padding)
        with torch.no_grad():
            model.f_vis(torch.zeros(1, 3, size, size))
    except RuntimeError as e:
        raise WorkbenchError(f"{META_FILE}: its architecture does not fit a {size}-pixel patch: "
                             f"{(str(e).splitlines() or [type(e).__name__])[0]}", path) from None
    return model.eval()


MAX_WIDTH = 4096  # the largest layer width, pooling or padding model.json may give (the networks use 8-128)


def _architecture(value: Any, path: Path) -> Architecture:
    """model.json's architecture, each setting of its default's kind and size: a damaged one is an error here,
    not a tensor of absurd size (or of None) made from it."""
    if not isinstance(value, dict):
        raise WorkbenchError(f"{META_FILE}: architecture is not an object", path)
    # Models written before vis_pool/vis_padding existed had padded convolutions on the full-size patch.
    values: dict[str, Any] = {"vis_pool": 1, "vis_padding": 2, **value}
    default = asdict(Architecture())
    for key, v in values.items():
        want = default.get(key)
        items = v if isinstance(want, tuple) and isinstance(v, list) and len(v) == len(want) else [v]
        if isinstance(want, bool):
            ok = isinstance(v, bool)
        elif want is not None:
            low = 0 if key == "vis_padding" else 1
            ok = all(type(x) is int and low <= x <= MAX_WIDTH for x in items) and isinstance(v, type(want) | list)
        else:
            raise WorkbenchError(f"{META_FILE}: architecture has an unknown setting {key!r}", path)
        if not ok:
            raise WorkbenchError(f"{META_FILE}: architecture.{key} is {json.dumps(v)[:60]}, not "
                                 f"{'true or false' if isinstance(want, bool) else 'a count like ' + json.dumps(want)}",
                                 path)
    args: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return Architecture(**args)


def _vector(norm: Any, key: str, path: Path) -> np.ndarray | None:
    """normalization.mean or .std of model.json: finite numbers (the shape is checked by the caller)."""
    if not isinstance(norm, dict):
        raise WorkbenchError(f"{META_FILE}: normalization is not an object", path)
    if key not in norm:
        return None
    try:
        with np.errstate(over="ignore"):  # a number beyond float32 becomes inf, refused below
            v = np.asarray(norm[key], np.float32)
    except (TypeError, ValueError):
        v = np.array([np.nan], np.float32)
    if v.dtype != np.float32 or not np.isfinite(v).all() or (key == "std" and (v <= 0).any()):
        raise WorkbenchError(f"{META_FILE}: normalization.{key} holds other than finite numbers"
                             f"{' above 0' if key == 'std' else ''}", path)
    return v


def _to_disk(p: str, folder: Path, optional: bool) -> str:
    """A recorded path (absolute, or relative to the current directory) as model.json keeps it: relative to the
    model folder. An optional one that is no path here (a description) is kept as it is."""
    if optional and not os.path.exists(p):
        return p
    try:
        return os.path.relpath(os.path.abspath(p), os.path.abspath(folder))
    except ValueError:  # on another drive (Windows): only an absolute path reaches it
        return os.path.abspath(p)


def _from_disk(p: str, folder: Path, model_relative: bool, optional: bool) -> str:
    """A path model.json records, as an absolute path (kept as recorded only where an optional one is no path)."""
    if os.path.isabs(p):
        return p
    beside = os.path.normpath(os.path.join(os.path.abspath(folder), p))
    if os.path.exists(beside) or model_relative and not optional:
        return beside  # missing, it is reported so where it is used (`data.find_dataset`)
    if model_relative:
        return p  # a description
    # Written before paths were relative to the model folder: relative to where that command ran, most often
    # where this one runs.
    here = os.path.abspath(p)
    return here if os.path.exists(here) or not optional else p


def _non_finite(tensors: dict[str, torch.Tensor]) -> str:
    """The tensors holding NaN or ±inf, named (empty if none)."""
    return ", ".join(k for k, v in sorted(tensors.items()) if not torch.isfinite(v).all())
