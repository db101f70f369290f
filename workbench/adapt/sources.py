"""The new data adaptation reads: novel sources (datasets, or recordings ingested as the model's data was), checked
against the model's feature schema and patch geometry."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import from_dict
from ..datasets import load as load_dataset
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ingest.config import IngestConfig
from ..models.model import PaternModel
from ..models.training import TrainingData


@dataclass
class Novel:
    data: TrainingData  # labels unused ("")
    names: list[str]  # per source index: the SOURCE as given (SOURCE:recording inside a multi-recording dataset)
    digests: list[str]  # per SOURCE


def ingest_config_of(model: PaternModel) -> IngestConfig:
    """The configuration the model's data was ingested with: new recordings are ingested the same way."""
    raw = dict(model.meta.get("ingest_config") or {})
    raw.pop("workbench_version", None)
    return from_dict(IngestConfig, raw)


def load_novel(sources: list[str], model: PaternModel, tmp: Path) -> Novel:
    """Datasets as they are; recordings ingested on the fly with the model's ingest configuration."""
    from ..ingest.pipeline import Labels, ingest

    parts, names, digests, sources_of = [], [], [], []
    for i, src in enumerate(sources):
        path = Path(src)
        if not (path / "info.json").is_file():
            out = tmp / f"novel-{i}"
            ingest([path], out, ingest_config_of(model), Labels())
            path = out
        ds = load_dataset(path)
        check_schema(model, ds, src)
        parts.append(ds)
        digests.append(sha256(path))
        # Time ranges are per recording: a dataset of several recordings names each as SOURCE:recording.
        inner = [s.path for s in ds.info.sources]
        base_index = len(names)
        names += [src] if len(inner) == 1 else [f"{src}:{p}" for p in inner]
        sources_of.append(base_index + ds.samples["source"].to_numpy())
    n = sum(len(d) for d in parts)
    if n == 0:
        raise WorkbenchError("the novel set is empty (no samples)", ", ".join(sources))
    cat = lambda f: np.concatenate([f(d) for d in parts])  # noqa: E731
    data = TrainingData(cat(lambda d: np.asarray(d.patches)), cat(lambda d: d.views), cat(lambda d: d.features),
                        np.array([""] * n, dtype=object).astype(str), np.concatenate(sources_of),
                        cat(lambda d: d.samples["time_s"].to_numpy()))
    return Novel(data, names, digests)


def check_schema(model: PaternModel, ds, where: str) -> None:
    if list(ds.feature_names) != model.feature_names:
        raise WorkbenchError("the model and the data have different feature schemas "
                             f"({model.n_features} vs {len(ds.feature_names)} features)", where)
    patch = model.meta.get("patch")
    if patch and ds.info.patch.to_dict() != patch:
        raise WorkbenchError(f"the model and the data have different patch geometry ({patch} vs "
                             f"{ds.info.patch.to_dict()})", where)
