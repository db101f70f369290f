"""The RCA baseline (Castro et al., ride-comfort-aware costmaps): a visual cost regressed, self-supervised, from
the inertial vibration energy felt on each patch; no operator preferences. Packaged as a PaternModel."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace

import numpy as np
import torch
from scipy.stats import spearmanr
from torch import nn

from ..datasets import load
from ..errors import WorkbenchError
from . import metrics as M
from .data import provenance, training_data
from .meta import ModelMeta, TrainingRecord
from .model import PaternModel
from .networks import Architecture
from .preferences import Preferences, parse
from .training import TrainConfig, TrainingData, _batches, _fit, _images, _pick_view, split, versions


@dataclass(frozen=True)
class RcaConfig:
    # Per-window RMS vibration of the body: vertical acceleration, roll and pitch rate. Their variances, each
    # first divided by its training median (so that m/s² and rad/s weigh alike), sum to the vibration energy.
    features: tuple[str, ...] = ("inertial.lin_acc_z.std", "inertial.ang_vel_x.std", "inertial.ang_vel_y.std")
    cost_quantile: float = 0.95  # the training energy at this quantile is cost 1.0: a few outliers don't set it
    # Regression leaves a plateau slowly (all patches start near one φ_vis), so it gets more epochs than
    # PATERN's encoders; early stopping usually ends it at 40-55 on the sample logs.
    epochs: int = 60  # at most this many epochs
    lr: float = 1e-3  # AdamW rate of f_vis and u_vis together; PATERN's 2e-3 stalls at a constant cost for some seeds
    batch: int = 64  # samples per batch
    seed: int = 0  # every random choice derives from it
    threads: int = 2  # torch CPU threads; fixed so that the same seed gives the same weights
    patience: int = 10  # epochs without validation improvement before stopping

    def train_config(self) -> TrainConfig:
        """The shared training settings (split, early stopping, optimiser) that RCA inherits from PATERN."""
        return TrainConfig(seed=self.seed, epochs=self.epochs, patience=self.patience, threads=self.threads)


class MissingChannels(WorkbenchError, ValueError):
    """The features lack a channel the vibration energy is made of (a ValueError, printed by the CLI as a line)."""


def ride_comfort_cost(features: np.ndarray, feature_names: list[str], cfg: RcaConfig,
                      scale: dict | None = None) -> tuple[np.ndarray, dict]:
    """(cost in [1e-3, 1] per sample, the scale used). Without `scale`, it is made from `features` (the training
    data): each channel's median and the energy at `cfg.cost_quantile`; pass it back to cost other data alike."""
    missing = [f for f in cfg.features if f not in feature_names]
    if missing:
        raise MissingChannels(f"the ride-comfort cost needs the inertial feature(s) {', '.join(missing)}, which "
                              f"the data lacks (ingest with the inertial feature group)")
    x = np.asarray(features, np.float64)[:, [feature_names.index(f) for f in cfg.features]]
    if scale is None:
        median = np.median(x, axis=0)
        median = np.where(median > 1e-12, median, 1.0)  # a channel that never moves must not divide by zero
        energy = ((x / median) ** 2).sum(1)
        scale = {"median": median.tolist(), "energy_q": max(float(np.quantile(energy, cfg.cost_quantile)), 1e-12)}
    energy = ((x / np.asarray(scale["median"])) ** 2).sum(1)
    return np.clip(energy / scale["energy_q"], 1e-3, 1.0).astype(np.float32), scale


def train_rca(data: TrainingData, meta: ModelMeta, cfg: RcaConfig, *, log: Callable[[str], None] | None = None,
              arch: Architecture | None = None) -> PaternModel:
    """f_vis and u_vis regressed jointly onto u = -log(ride-comfort cost), so that the model's planning cost
    exp(-u_vis(f_vis(patch))) is the comfort cost. f_pro and u_pro keep their seeded initial weights.
    `data.labels` ("" where unlabeled) only split the data and name the per-terrain report; `meta` carries the
    provenance and the feature names."""
    feature_names = meta.feature_names
    tcfg = cfg.train_config()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(cfg.seed)
    tr, va = split(data, tcfg)
    if not len(va):  # too few samples to hold any out: early stopping then watches the training loss
        va = tr
    _, scale = ride_comfort_cost(data.features[tr], feature_names, cfg)
    cost, _ = ride_comfort_cost(data.features, feature_names, cfg, scale)
    target = torch.from_numpy(-np.log(cost))
    # f_pro is unused by RCA, but its normalisation is kept so that the model behaves as any other.
    mean, std = data.features[tr].mean(0), data.features[tr].std(0)
    model = PaternModel(arch or Architecture(), data.features.shape[1], meta,
                        mean=mean, std=np.where(std > 1e-8, std, 1.0))
    net = nn.Sequential(model.f_vis, model.u_vis)  # one module: _fit's optimiser and early stopping see both

    def step(batch: np.ndarray) -> torch.Tensor:
        pred = net(_images(data, batch, _pick_view(data.views, batch, rng), torch.device("cpu")))
        return ((pred - target[batch]) ** 2).mean()

    def val() -> float:
        return float(np.mean((_predict_u(model, data, va) - target.numpy()[va]) ** 2))

    fit = _fit(net, step, val, lambda e: _batches(tr, cfg.batch, rng), cfg.lr, tcfg, "f_vis+u_vis", log)
    phi_vis = model.embed_patches(np.asarray(data.patches[:, 0]))
    phi_pro = model.embed_features(data.features)
    u_va = model.utility_vis(phi_vis[va])
    labeled = tr[data.labels[tr] != ""]
    mse = float(np.mean((u_va - target.numpy()[va]) ** 2))
    model.meta = replace(
        meta, metrics=_metrics(np.exp(-u_va), cost[va], data.labels[va], mse),
        clusters={"vis": M.clusters(phi_vis[labeled], data.labels[labeled]),
                  "pro": M.clusters(phi_pro[labeled], data.labels[labeled])},
        rca={"features": list(cfg.features), "scale": scale},
        training=TrainingRecord(asdict(cfg), {"f_vis+u_vis": fit}, int(len(tr)), int(len(va))), versions=versions())
    return model


def _predict_u(model: PaternModel, data: TrainingData, idx: np.ndarray) -> np.ndarray:
    # The nearest view, as PATERN's validation: a steady yardstick.
    return model.utility_vis(model.embed_patches(np.asarray(data.patches[idx, 0])))


def _metrics(pred: np.ndarray, true: np.ndarray, labels: np.ndarray, mse: float) -> dict:
    """Validation: MSE of u, Spearman of predicted against felt cost, and each terrain's mean cost (both)."""
    rho = float(spearmanr(pred, true).statistic) if len(pred) > 1 and pred.std() > 0 and true.std() > 0 else np.nan
    out = {"u_mse_val": mse, "cost_spearman_val": rho, "n_val": int(len(pred))}
    for t in sorted({str(t) for t in labels if t}):
        out[f"cost_pred.{t}"] = float(pred[labels == t].mean())
        out[f"cost_true.{t}"] = float(true[labels == t].mean())
    return out


def train_rca_from_datasets(paths: list[str], cfg: RcaConfig, log: Callable[[str], None] | None = None) -> PaternModel:
    """RCA on dataset folders, labeled or not: every sample counts; a terrain label only names the report."""
    ds = load(paths if len(paths) > 1 else paths[0])
    if len(ds) == 0:
        raise WorkbenchError("no samples to learn from", ", ".join(map(str, paths)))
    labels = np.array(["" if t is None else t for t in ds.labels], dtype=object).astype(str)
    data = training_data(ds, np.arange(len(ds)), labels)
    terrains = sorted({str(t) for t in labels if t})
    # RCA has no ranking: the known terrains form one group of equal preference.
    meta = replace(provenance(paths, ds, parse([terrains]) if terrains else Preferences(()), "rca"), method="rca",
                   n_unlabeled=int((labels == "").sum()))
    return train_rca(data, meta, cfg, log=log)
