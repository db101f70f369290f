"""The new data adaptation reads: novel sources (datasets, or recordings ingested as the model's data was), checked
against the model's feature schema and patch geometry."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets import load as load_dataset
from ..datasets.reader import Dataset
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ingest.fleet import ingest
from ..ingest.pipeline import Labels
from ..models.data import check_finite, check_schema, ingest_config_of
from ..models.model import PaternModel
from ..models.training import TrainingData


@dataclass
class Novel:
    data: TrainingData  # labels unused ("")
    names: list[str]  # per source index: the SOURCE as given (SOURCE:recording inside a multi-recording dataset)
    digests: list[str]  # per SOURCE


def load_novel(sources: list[str], model: PaternModel, tmp: Path) -> Novel:
    """Datasets as they are; recordings ingested on the fly with the model's ingest configuration."""
    parts: list[Dataset] = []
    names: list[str] = []
    digests: list[str] = []
    sources_of = []
    for i, src in enumerate(sources):
        path = Path(src)
        if not (path / "info.json").is_file():
            out = tmp / f"novel-{i}"
            ingest([path], out, ingest_config_of(model), Labels())
            path = out
        ds = load_dataset(path)
        check_schema(model, ds, src)
        check_finite(ds.features, src)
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
    # Read whole: recordings were ingested into `tmp`, which goes once this returns (and a novel set is small).
    data = TrainingData(np.concatenate([np.asarray(d.patches) for d in parts]),
                        np.concatenate([d.views for d in parts]), np.concatenate([d.features for d in parts]),
                        np.array([""] * n, dtype=object).astype(str), np.concatenate(sources_of),
                        np.concatenate([d.samples["time_s"].to_numpy() for d in parts]))
    return Novel(data, names, digests)
