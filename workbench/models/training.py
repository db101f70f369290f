"""Pre-adaptation training (PATERN⁻): triplet-trained encoders, a margin-ranking visual utility, and u_pro
fitted to the stop-gradient of u_vis on paired samples; 75/25 split by contiguous stretches, early stopping."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from .. import __version__
from ..datasets.patch_store import Patches
from . import metrics as M
from .level import anchor_level
from .meta import Metrics, ModelMeta, TrainingRecord
from .model import PaternModel
from .networks import Architecture
from .preferences import parse


@dataclass(frozen=True)
class TrainConfig:
    """PATERN⁻'s training settings, with the paper's and the original code's values as defaults."""

    seed: int = 0  # every random choice derives from it
    epochs: int = 40  # at most this many epochs per encoder (early stopping usually ends sooner; the paper's 40)
    utility_epochs: int = 150  # at most this many for each utility: small nets on few samples, cheap epochs
    patience: int = 6  # epochs without validation improvement before stopping
    margin: float = 1.0  # triplet margin (the paper); also the extrapolation threshold μ
    rank_margin: float = 1.0  # margin of the ranking loss for u_vis
    lr_vis: float = 2e-3  # AdamW learning rate of f_vis (the original code)
    lr_pro: float = 1e-3  # of f_pro (the original code)
    lr_utility: float = 1e-3  # of u_vis and u_pro (the original code)
    weight_decay: float = 1e-2  # AdamW's default
    batch_vis: int = 64  # triplets per f_vis batch (the original code)
    batch_pro: int = 32  # triplets per f_pro batch (the original code)
    batch_utility: int = 32  # pairs per utility batch
    val_fraction: float = 0.25  # the end of each contiguous stretch is validation (the paper's 75/25)
    guard_s: float = 2.0  # train samples this close before a validation stretch are dropped: windows overlap
    knn_k: int = 5  # neighbours for the k-NN terrain accuracy
    threads: int = 2  # torch CPU threads; fixed so that the same seed gives the same weights
    feature_noise: float = 0.3  # augmentation of f_pro's inputs, in standard deviations of each feature
    device: str = "cpu"  # where the networks train: cpu | cuda (a CLI's "auto" is resolved before this)
    # How triplet anchors and ranking pairs are drawn: "none", uniformly over samples (the paper), or "clusters",
    # each label (every terrain, and every cluster adaptation extrapolated, as its own) equally often, so that a
    # cluster of a few metres among hundreds of known samples is heard (a deviation: `adapt --balance`).
    # (`AdaptConfig` checks the value a user gives: workbench.adapt.choices.BALANCE.)
    balance: str = "none"



def config_of(meta: ModelMeta) -> TrainConfig:
    """The TrainConfig a model was trained with (its model.json), for training its variants the same way."""
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    recorded = meta.training.config if meta.training is not None else {}
    return TrainConfig(**{k: v for k, v in recorded.items() if k in known})


def versions() -> dict[str, str]:
    """The versions a model records of what made it."""
    return {"workbench": __version__, "torch": torch.__version__, "numpy": np.__version__}


@dataclass
class TrainingData:
    patches: Patches  # (N, V, 64, 64, 3) uint8, in memory or read from the dataset's files as needed
    views: np.ndarray  # (N, V) bool
    features: np.ndarray  # (N, F) float32, raw
    labels: np.ndarray  # (N,) terrain names (str)
    source: np.ndarray  # (N,) int: contiguous stretches never cross sources
    time_s: np.ndarray  # (N,)


def split(data: TrainingData, cfg: TrainConfig, train_only: np.ndarray | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """Train / validation indices: the last `val_fraction` of every contiguous same-terrain stretch of each
    source is validation, and train samples within `guard_s` before it are left out. Samples where the mask
    `train_only` is set all train and take no part in the stretches (adaptation's extrapolated clusters: a few
    metres of a terrain, which the ordinary rule could leave with no training sample at all)."""
    train: list[int] = []
    val: list[int] = []
    keep = np.zeros(len(data.labels), bool) if train_only is None else np.asarray(train_only, bool)
    train.extend(np.flatnonzero(keep).tolist())
    for s in np.unique(data.source[~keep]):
        idx = np.flatnonzero((data.source == s) & ~keep)
        idx = idx[np.argsort(data.time_s[idx], kind="stable")]
        labels = data.labels[idx]
        starts = np.flatnonzero(np.concatenate([[True], labels[1:] != labels[:-1]]))
        for a, b in zip(starts, np.append(starts[1:], len(idx))):
            run = idx[a:b]
            n_val = int(round(len(run) * cfg.val_fraction))
            if len(run) < 4 or n_val == 0:
                train.extend(run)
                continue
            t_cut = data.time_s[run[-n_val]]
            val.extend(run[-n_val:])
            train.extend(run[:-n_val][data.time_s[run[:-n_val]] < t_cut - cfg.guard_s])
    return np.array(sorted(train), int), np.array(sorted(val), int)


def _pick_view(views: np.ndarray, idx: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random valid view per sample: the views are the natural augmentation of f_vis."""
    v = views[idx]
    r = rng.random(v.shape) * v
    return np.argmax(r, axis=1)


def label_weights(labels: np.ndarray) -> np.ndarray:
    """Per item, a probability that gives every label the same total: 1 / (labels × its count)."""
    _, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
    return 1.0 / (len(counts) * counts[inverse])


def _members(by: dict[str, np.ndarray], names: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One member of `by[name]`, uniformly, for each name of `names`."""
    out = np.empty(len(names), int)
    for t, members in by.items():
        at = np.flatnonzero(names == t)
        out[at] = members[rng.integers(0, len(members), len(at))]
    return out


def _triplets(labels: np.ndarray, idx: np.ndarray, rng: np.random.Generator,
              balance: str = "none") -> tuple[np.ndarray, ...]:
    """(anchor, positive, negative) sample indices from `idx`: positive of the anchor's terrain, negative not.
    `balance="clusters"`: as many triplets as samples, the anchor's label and the negative's (another) drawn
    uniformly over the labels, each sample uniformly within its label."""
    lab = labels[idx]
    by = {t: idx[lab == t] for t in np.unique(lab)}
    if balance == "clusters" and len(by) > 1:
        names = np.array(list(by), dtype=object)
        a = rng.integers(0, len(names), len(idx))
        r = rng.integers(0, len(names) - 1, len(idx))
        anchors = _members(by, names[a], rng)
        pos = _members(by, names[a], rng)
        return anchors, pos, _members(by, names[r + (r >= a)], rng)
    anchors = rng.permutation(idx)
    pos = np.array([rng.choice(by[labels[a]]) for a in anchors])
    others = {t: idx[lab != t] for t in by}
    neg = np.array([rng.choice(others[labels[a]]) for a in anchors])
    return anchors, pos, neg


VAL_BLOCK = 512  # validation images per f_vis pass (as PaternModel.embed_patches batches them)


def _fit(module: nn.Module, loss_fn: Callable[[np.ndarray], torch.Tensor], val_fn: Callable[[], float],
         batches: Callable[[int], list[np.ndarray]], lr: float, cfg: TrainConfig, name: str,
         log: Callable[[str], None] | None, epochs: int | None = None) -> dict:
    """AdamW over `batches(epoch)` with early stopping on `val_fn` (lower is better); keeps the best weights."""
    opt = torch.optim.AdamW(module.parameters(), lr=lr, weight_decay=cfg.weight_decay)
    best, best_state, stale, history = float("inf"), copy.deepcopy(module.state_dict()), 0, []
    for epoch in range(epochs or cfg.epochs):
        module.train()
        total, n = 0.0, 0
        for batch in batches(epoch):
            opt.zero_grad()
            loss = loss_fn(batch)
            loss.backward()
            opt.step()
            total, n = total + float(loss.detach()) * len(batch), n + len(batch)
        module.eval()
        with torch.no_grad():
            val = val_fn()
        history.append({"epoch": epoch + 1, "train_loss": total / max(n, 1), "val_loss": val, "samples": n})
        if log:
            log(f"{name} epoch {epoch + 1:3d}  train loss {total / max(n, 1):.4f}  val loss {val:.4f}")
        if val < best - 1e-6:
            best, best_state, stale = val, copy.deepcopy(module.state_dict()), 0
        else:
            stale += 1
            if stale >= cfg.patience:
                break
    module.load_state_dict(best_state)
    module.eval()
    return {"epochs": len(history), "best_val_loss": best, "history": history}


def _batches(items: np.ndarray, size: int, rng: np.random.Generator) -> list[np.ndarray]:
    order = rng.permutation(len(items))
    return [items[order[i:i + size]] for i in range(0, len(items), size)]


def _embedded(model: PaternModel, data: TrainingData, idx: np.ndarray, views: np.ndarray,
              device: torch.device) -> torch.Tensor:
    """f_vis of one view per sample, VAL_BLOCK images at a time: the validation triplets in one pass held
    3 × n_val images as floats (0.8 GB per hour of logs), the one part of training that grew with the data."""
    blocks = [model.f_vis(_images(data, idx[i:i + VAL_BLOCK], views[i:i + VAL_BLOCK], device))
              for i in range(0, len(idx), VAL_BLOCK)]
    return torch.cat(blocks) if blocks else model.f_vis(_images(data, idx, views, device))


def _images(data: TrainingData, idx: np.ndarray, views: np.ndarray, device: torch.device) -> torch.Tensor:
    # One view of each sample, read from wherever the patches are (a store on disk reads only those bytes).
    return torch.from_numpy(np.ascontiguousarray(data.patches[idx, views])).to(device).permute(0, 3, 1, 2)


def train_visual(model: PaternModel, data: TrainingData, tr: np.ndarray, va: np.ndarray, cfg: TrainConfig,
                 rng: np.random.Generator, log=None) -> dict:
    loss = nn.TripletMarginLoss(margin=cfg.margin, swap=True)
    dev = torch.device(cfg.device)
    va_trip = _triplets(data.labels, va, np.random.default_rng(cfg.seed + 1))
    va_views = [np.zeros(len(t), int) for t in va_trip]  # the nearest view, fixed: a steady yardstick

    def step(batch: np.ndarray) -> torch.Tensor:
        a, p, n = batch.T
        embs = [model.f_vis(_images(data, x, _pick_view(data.views, x, rng), dev)) for x in (a, p, n)]
        return loss(*embs)

    def val() -> float:
        embs = [_embedded(model, data, x, v, dev) for x, v in zip(va_trip, va_views)]
        return float(loss(*embs))

    return _fit(model.f_vis, step, val, lambda e: _batches(np.stack(_triplets(data.labels, tr, rng, cfg.balance), 1),
                cfg.batch_vis, rng), cfg.lr_vis, cfg, "f_vis", log)


def train_proprio(model: PaternModel, data: TrainingData, x: np.ndarray, tr: np.ndarray, va: np.ndarray,
                  cfg: TrainConfig, rng: np.random.Generator, log=None) -> dict:
    loss = nn.TripletMarginLoss(margin=cfg.margin, swap=True)
    dev = torch.device(cfg.device)
    xt = torch.from_numpy(x).to(dev)
    va_trip = [torch.from_numpy(t).to(dev) for t in _triplets(data.labels, va, np.random.default_rng(cfg.seed + 2))]
    gen = torch.Generator().manual_seed(cfg.seed + 5)  # on the CPU: the same noise whatever the device

    def jitter(x: torch.Tensor) -> torch.Tensor:
        # Another day on the same terrain shifts every feature a little (speed, wear, weather): train for it.
        if cfg.feature_noise <= 0:
            return x
        per_sample = torch.randn(x.shape[0], 1, generator=gen)
        shift = cfg.feature_noise * per_sample * torch.randn(1, x.shape[1], generator=gen)
        return x + (shift + cfg.feature_noise * torch.randn(tuple(x.shape), generator=gen)).to(x.device)

    def step(b: np.ndarray) -> torch.Tensor:
        return loss(*(model.f_pro(jitter(xt[torch.from_numpy(c).to(dev)])) for c in b.T))

    def val() -> float:
        return float(loss(*(model.f_pro(xt[t]) for t in va_trip)))

    return _fit(model.f_pro, step, val, lambda e: _batches(np.stack(_triplets(data.labels, tr, rng), 1),
                cfg.batch_pro, rng), cfg.lr_pro, cfg, "f_pro", log)


def _rank_pairs(ranks: np.ndarray, n_pairs: int, rng: np.random.Generator,
                weights: np.ndarray | None = None) -> np.ndarray:
    """Row pairs (i, j), i ≠ j: uniform, or each end drawn with `weights` (label-balanced)."""
    if weights is None:
        i = rng.integers(0, len(ranks), n_pairs)
        j = rng.integers(0, len(ranks), n_pairs)
    else:
        i, j = rng.choice(len(ranks), n_pairs, p=weights), rng.choice(len(ranks), n_pairs, p=weights)
    return np.stack([i, j], 1)[i != j]


def train_utility_vis(model: PaternModel, phi_tr: np.ndarray, r_tr: np.ndarray, phi_va: np.ndarray,
                      r_va: np.ndarray, cfg: TrainConfig, rng: np.random.Generator, log=None,
                      labels_tr: np.ndarray | None = None) -> dict:
    """Zucker et al.'s margin ranking: u(better) ≥ u(worse) + margin; equal ranks pulled together. With
    `cfg.balance="clusters"`, the training pairs are drawn label-balanced over `labels_tr` (per row)."""
    dev = torch.device(cfg.device)
    zt, zv = torch.from_numpy(phi_tr).to(dev), torch.from_numpy(phi_va).to(dev)
    rt, rv = torch.from_numpy(r_tr).to(dev), torch.from_numpy(r_va).to(dev)
    va_pairs = torch.from_numpy(_rank_pairs(r_va, 4 * len(r_va), np.random.default_rng(cfg.seed + 3))).to(dev)

    def pair_loss(z, r, pairs) -> torch.Tensor:
        i, j = pairs[:, 0], pairs[:, 1]
        # u of the pairs' rows only: all rows per batch made an epoch cost O(N²) (an hour of logs: 20 minutes).
        u = model.u_vis(z[pairs.reshape(-1)]).reshape(-1, 2)
        sign = torch.sign(r[j] - r[i]).float()  # +1 where i is preferred (lower rank)
        diff = u[:, 0] - u[:, 1]
        ranked = torch.relu(cfg.rank_margin - sign * diff)
        equal = diff**2
        return torch.where(sign != 0, ranked, equal).mean()

    def step(b: np.ndarray) -> torch.Tensor:
        return pair_loss(zt, rt, torch.from_numpy(b).to(dev))

    def val() -> float:
        return float(pair_loss(zv, rv, va_pairs))

    n_pairs = 8 * len(r_tr)
    w = label_weights(labels_tr) if cfg.balance == "clusters" and labels_tr is not None else None
    return _fit(model.u_vis, step, val, lambda e: _batches(_rank_pairs(r_tr, n_pairs, rng, w), cfg.batch_utility * 8,
                rng), cfg.lr_utility, cfg, "u_vis", log, cfg.utility_epochs)


def train_utility_pro(model: PaternModel, phi_pro: np.ndarray, target: np.ndarray, tr: np.ndarray, va: np.ndarray,
                      cfg: TrainConfig, rng: np.random.Generator, log=None) -> dict:
    """u_pro ← MSE to sg(u_vis) on paired samples: the target is computed once, without gradients."""
    dev = torch.device(cfg.device)
    z, y = torch.from_numpy(phi_pro).to(dev), torch.from_numpy(target.astype(np.float32)).to(dev)
    va_t = torch.from_numpy(va).to(dev)

    def step(b: np.ndarray) -> torch.Tensor:
        bt = torch.from_numpy(b).to(dev)
        return ((model.u_pro(z[bt]) - y[bt]) ** 2).mean()

    def val() -> float:
        return float(((model.u_pro(z[va_t]) - y[va_t]) ** 2).mean())

    return _fit(model.u_pro, step, val, lambda e: _batches(tr, cfg.batch_utility, rng), cfg.lr_utility, cfg,
                "u_pro", log, cfg.utility_epochs)


def train(data: TrainingData, meta: ModelMeta, cfg: TrainConfig, *, log: Callable[[str], None] | None = None,
          arch: Architecture | None = None, base: PaternModel | None = None,
          train_only: np.ndarray | None = None, level: tuple[np.ndarray, float] | None = None) -> PaternModel:
    """PATERN⁻ from labeled data and the operator's ranking (`meta.preferences`; `meta` also carries the
    provenance). With `base` (adaptation, PATERN⁺): f_pro and the feature normalisation of `base` are kept, and
    f_vis, u_vis and u_pro are trained anew on `data`. `train_only`: samples that train whatever `split` says.
    `level` (rows, target): u_vis is shifted, before u_pro learns from it, so that its mean over those samples is
    the target (`anchor_level`)."""
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True)
    rng = np.random.default_rng(cfg.seed)
    tr, va = split(data, cfg, train_only)
    if base is None:
        arch = arch or Architecture()
        mean = data.features[tr].mean(0)
        std = data.features[tr].std(0)
        std = np.where(std > 1e-8, std, 1.0)  # a constant feature carries no information; keep it finite
    else:
        arch, mean, std = base.arch, base.mean, base.std
    model = PaternModel(arch, data.features.shape[1], meta, mean=mean, std=std)
    model.to(torch.device(cfg.device))
    x = model.normalize(data.features)
    rank = parse(meta.preferences).rank
    ranks = np.array([rank[t] for t in data.labels])
    history = {"f_vis": train_visual(model, data, tr, va, cfg, rng, log)}
    if base is None:
        history["f_pro"] = train_proprio(model, data, x, tr, va, cfg, rng, log)
    else:
        model.f_pro.load_state_dict(base.f_pro.state_dict())
        history["f_pro"] = base.meta.training.history.get("f_pro", {}) if base.meta.training else {}
    # f_vis is final here: embed every view once; u_vis trains on the training views, and its mean over a
    # sample's views is the target of u_pro.
    phi_views, _ = model.embed_views(data.patches, data.views)
    phi_all = phi_views[:, 0]  # the nearest view
    tv = np.flatnonzero(data.views[tr].ravel())
    phi_tr = phi_views[tr].reshape(-1, phi_views.shape[-1])[tv]
    r_tr = np.repeat(ranks[tr], data.views.shape[1])[tv]
    l_tr = np.repeat(data.labels[tr], data.views.shape[1])[tv]
    history["u_vis"] = train_utility_vis(model, phi_tr, r_tr, phi_all[va], ranks[va], cfg, rng, log, l_tr)
    if level is not None:
        rows, target = level
        history["u_vis"]["level_shift"] = anchor_level(model, phi_views[rows], data.views[rows], target)
    u = model.utility_vis(phi_views.reshape(-1, phi_views.shape[-1])).reshape(data.views.shape)
    u_target = (u * data.views).sum(1) / np.maximum(data.views.sum(1), 1)
    phi_pro = model.embed_features(data.features)
    history["u_pro"] = train_utility_pro(model, phi_pro, u_target, tr, va, cfg, rng, log)
    metrics = evaluate(model, data, tr, va, ranks, cfg, phi_all, phi_pro, u_target)
    model.to(torch.device("cpu"))  # saved, exported and evaluated on the CPU
    model.meta = dataclasses.replace(
        meta, metrics=metrics, clusters={"pro": M.clusters(phi_pro[tr], data.labels[tr]),
                                         "vis": M.clusters(phi_all[tr], data.labels[tr])},
        training=TrainingRecord(asdict(cfg), history, int(len(tr)), int(len(va))), versions=versions())
    return model


def evaluate(model: PaternModel, data: TrainingData, tr: np.ndarray, va: np.ndarray, ranks: np.ndarray,
             cfg: TrainConfig, phi_vis: np.ndarray, phi_pro: np.ndarray, u_vis: np.ndarray) -> Metrics:
    """Validation metrics of both encoders and both utilities."""
    rng = np.random.default_rng(cfg.seed + 4)
    labels = data.labels
    trip = _triplets(labels, va, rng)
    u_pro = model.utility_pro(phi_pro)
    mse, corr = M.agreement(u_vis[va], u_pro[va])
    metrics = {
        "triplet_acc_vis": M.triplet_accuracy(*(phi_vis[t] for t in trip)),
        "triplet_acc_pro": M.triplet_accuracy(*(phi_pro[t] for t in trip)),
        "knn_acc_vis": M.knn_accuracy(phi_vis[tr], labels[tr], phi_vis[va], labels[va], cfg.knn_k),
        "knn_acc_pro": M.knn_accuracy(phi_pro[tr], labels[tr], phi_pro[va], labels[va], cfg.knn_k),
        "rank_acc_vis": M.ranking_accuracy(u_vis[va], ranks[va]),
        "rank_acc_pro": M.ranking_accuracy(u_pro[va], ranks[va]),
        "u_agreement_mse": mse, "u_agreement_corr": corr,
        "n_val": int(len(va)),
    }
    return metrics
