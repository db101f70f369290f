"""What models are made from: labeled datasets checked against a ranking, the provenance a model records of them
(and finding those inputs again), and the checks that new data fits a model (features, patches, ingest)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..config import from_dict
from ..datasets import load
from ..datasets.patch_store import take_rows
from ..datasets.reader import Dataset
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ingest.config import IngestConfig
from .meta import Adaptation, DatasetRef, ModelMeta
from .model import PaternModel
from .preferences import Preferences
from .training import TrainConfig, TrainingData, train


def training_data(ds: Dataset, idx: np.ndarray, labels: np.ndarray) -> TrainingData:
    """The samples `idx` of a dataset, with their `labels` (terrain names, "" where none); features that are not
    finite are refused (ingest never writes them: the dataset was damaged or edited)."""
    features = ds.features[idx]
    check_finite(features, ds.path or ", ".join(map(str, ds.paths)))
    # The patches stay on disk (read as training asks for them): memory does not grow with the data.
    return TrainingData(take_rows(ds.patches, idx), ds.views[idx], features, labels,
                        ds.samples["source"].to_numpy()[idx], ds.samples["time_s"].to_numpy()[idx])


def check_finite(features: np.ndarray, where: object) -> None:
    """Refuse NaN or ±inf features: they would train a model of NaN weights or flag nothing, silently."""
    bad = ~np.isfinite(features).all(axis=1) if len(features) else np.zeros(0, bool)
    if bad.any():
        raise WorkbenchError(f"{int(bad.sum())} samples have NaN or infinite features (first: sample "
                             f"{int(np.flatnonzero(bad)[0])}); re-ingest the recordings", where)


def provenance(paths: Sequence[str], ds: Dataset, preferences: Preferences, stage: str) -> ModelMeta:
    """The metadata a model starts from: its ranking, the datasets (with their hashes) and how they were made."""
    refs = [dataset_ref(p) for p in paths]
    return ModelMeta(preferences=preferences.to_json(), feature_names=list(ds.feature_names), stage=stage,
                     datasets=refs, feature_groups=dict(ds.info.features.groups), patch=ds.info.patch.to_dict(),
                     ingest_config=ds.info.config)  # so that recordings given later (adapt) are ingested alike


def dataset_ref(path: str | Path) -> DatasetRef:
    """What a model records of a dataset it is made from."""
    return DatasetRef(str(path), sha256(path), int(load(path).info.n_samples))


def find_dataset(ref: DatasetRef, at: str | Path | None = None) -> tuple[Path | None, str]:
    """The dataset a model recorded, where model.json says it is (`load` resolved that from the model folder) or
    `at`: (its folder, "") when it is there and holds the very bytes the model saw, else (None, why), naming the
    path. A dataset of other bytes is not the model's data, whatever its name."""
    path = Path(ref.path if at is None else at)
    if not (path / "info.json").is_file():
        return None, f"{path}: not found"
    if sha256(path) != ref.sha256:
        return None, f"{path}: not the dataset the model saw (its sha256 differs from the one model.json records)"
    return path, ""


def is_base(adaptation: Adaptation, model_path: str | Path) -> bool:
    """Whether the model folder at `model_path` is the base this adaptation started from: by its bytes where they
    were recorded (the base may have moved), else by its resolved path."""
    if adaptation.base_sha256 is not None:
        return Path(model_path).is_dir() and sha256(model_path) == adaptation.base_sha256
    return Path(adaptation.base_model).resolve() == Path(model_path).resolve()


def labeled_data(paths: Sequence[str], prefs: Preferences, prefs_path: object) -> tuple[TrainingData, ModelMeta]:
    """The labeled samples of the datasets at `paths`, checked against the ranking `prefs` (read from
    `prefs_path`, named in errors), and the provenance of a PATERN⁻ model trained on them."""
    ds = load(list(paths) if len(paths) > 1 else paths[0])
    labels = ds.labels
    labeled = np.array([t is not None for t in labels])
    if not labeled.any():
        raise WorkbenchError("no labeled samples; ingest with --terrain or --labels", ", ".join(map(str, paths)))
    present = sorted({t for t in labels if t is not None})
    ranked = set(prefs.terrains)
    missing = [t for t in present if t not in ranked]
    absent = [t for t in prefs.terrains if t not in present]
    if missing:
        also = f"; it ranks {', '.join(absent)}, which the data lacks (a typo?)" if absent else ""
        raise WorkbenchError(f"the data has terrain(s) the ranking omits: {', '.join(missing)}{also}", prefs_path)
    if absent:
        raise WorkbenchError(f"ranks terrain(s) absent from the data: {', '.join(absent)} "
                             f"(the data has {', '.join(present)})", prefs_path)
    if len(present) < 2:
        raise WorkbenchError(f"needs at least two terrains to learn from, the data has {present[0]} only",
                             ", ".join(map(str, paths)))
    idx = np.flatnonzero(labeled)
    data = training_data(ds, idx, np.array([labels[i] for i in idx], dtype=object).astype(str))
    meta = dataclasses.replace(provenance(paths, ds, prefs, "patern-"), n_unlabeled_skipped=int((~labeled).sum()))
    return data, meta


def train_from_datasets(paths: Sequence[str], prefs: Preferences, prefs_path: object, *, seed: int = 0,
                        epochs: int | None = None, log: Callable[[str], None] | None = None,
                        config: TrainConfig | None = None, device: str | None = None) -> PaternModel:
    """Train PATERN⁻ on labeled datasets, as `workbench train` does.

    Args:
        paths: the labeled dataset folders.
        prefs: the operator's ranking of every terrain in them (`read_preferences`).
        prefs_path: where the ranking came from, recorded in model.json.
        seed: every random choice derives from it: same data and seed, same weights.
        epochs: caps every network's epochs (the encoders' 40 and the utilities' 150 by default).
        log: called with each line of progress (one per epoch of each network).
        config: the training settings (`TrainConfig()`: the paper's).
        device: `cpu` or `cuda`, overriding the config's.

    Returns:
        The model, with its validation metrics in `model.meta.metrics`; `model.save(path)` writes it.

    Raises:
        WorkbenchError: for unlabeled or unranked data, data of differing feature groups, NaN features.
    """
    data, meta = labeled_data(paths, prefs, prefs_path)
    cfg = config or TrainConfig()
    if epochs:
        cfg = dataclasses.replace(cfg, epochs=epochs, utility_epochs=min(epochs, cfg.utility_epochs))
    cfg = dataclasses.replace(cfg, seed=seed, device=device or cfg.device)
    return train(data, dataclasses.replace(meta, preferences_file=str(prefs_path)), cfg, log=log)


def ingest_config_of(model: PaternModel) -> IngestConfig:
    """The configuration the model's data was ingested with: new recordings are ingested the same way."""
    raw = dict(model.meta.ingest_config or {})
    raw.pop("workbench_version", None)
    return from_dict(IngestConfig, raw, source="the model's ingest_config")


def check_features(model: PaternModel, names: Sequence[str], where: object) -> None:
    """Refuse features (of data, or of another model) other than the ones `model` was trained on, in one line
    naming both: the feature groups one side lacks (data from a log without an IMU has no inertial group), else
    the first column that differs (another robot's joints), and the model's folder."""
    if list(names) != model.feature_names:
        ours, theirs = _groups(model.feature_names), _groups(names)
        lacks = [g for g in ours if g not in theirs]
        extra = [g for g in theirs if g not in ours]
        why = ([f"the data lacks the {_listed(lacks)} the model was trained with"] if lacks else []) + (
            [f"the model was trained without the {_listed(extra)}"] if extra else [])
        if not why:
            i = next((k for k, (a, b) in enumerate(zip(model.feature_names, names)) if a != b),
                     min(len(names), model.n_features))
            mine = model.feature_names[i] if i < model.n_features else "nothing"
            yours = names[i] if i < len(names) else "nothing"
            why = [f"column {i} is {mine} in the model, {yours} in the data (another robot, or other feature "
                   "settings: ingest with the model's)"]
        named = f"; the model: {model.path}" if model.path is not None else ""
        raise WorkbenchError("the model and the data have different feature schemas "
                             f"({model.n_features} vs {len(names)} features: {'; '.join(why)}){named}", where)


def _groups(names: Sequence[str]) -> list[str]:
    """The feature groups of `names` (`inertial.ang_vel_x.mean` is in group inertial), in vector order."""
    return list(dict.fromkeys(n.split(".", 1)[0] for n in names))


def _listed(groups: list[str]) -> str:
    return f"{', '.join(groups)} feature group{'s' if len(groups) > 1 else ''}"


def check_schema(model: PaternModel, ds: Dataset, where: object) -> None:
    """Refuse data the model cannot read: other features, or patches of another geometry."""
    check_features(model, ds.feature_names, where)
    patch = model.meta.patch
    if patch and ds.info.patch.to_dict() != patch:
        raise WorkbenchError(f"the model and the data have different patch geometry ({patch} vs "
                             f"{ds.info.patch.to_dict()})", where)
