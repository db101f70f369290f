"""What every review shares: the models (named and given entity ids), the known data they were trained on,
and the latent spaces: a projection per model and space fitted on the known data, logged once (static)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr

from ..datasets import load as load_dataset
from ..errors import WorkbenchError
from ..models import load as load_model
from ..models.data import check_schema, find_dataset
from ..models.meta import Adaptation, ClusterReport
from ..models.model import PaternModel
from . import colors
from .latent import Projection, fit, subsample

SPACES = ("phi_vis", "phi_pro")


@dataclass
class Reviewed:
    id: str  # entity path segment
    name: str  # shown in view titles
    path: str
    model: PaternModel

    @property
    def short(self) -> str:
        """The name without its folder ("PATERN⁺", "PATERN⁻ #2"): for view titles and legends, which are narrow."""
        return self.name.split(" (", 1)[0]

    @property
    def adaptation(self) -> Adaptation | None:
        return self.model.meta.adaptation

    @property
    def clusters(self) -> list[ClusterReport]:
        """A PATERN⁺ model's novel clusters and their decisions (none for another model)."""
        return self.adaptation.clusters if self.adaptation is not None else []


def same_source(name: str, path: Path) -> bool:
    """Whether an adaptation report's source name (SOURCE or SOURCE:recording) is this recording."""
    for cand in (name, name.rsplit(":", 1)[-1]):
        p = Path(cand)
        if p.exists() and p.resolve() == path.resolve():
            return True
    return Path(name.rsplit(":", 1)[-1]).name == path.name  # written elsewhere: the file name still tells


def load_models(paths: list[str]) -> list[Reviewed]:
    out: list[Reviewed] = []
    for p in paths:
        if not Path(p).exists():
            raise WorkbenchError("no such model", p)
        model = load_model(p)
        plus = model.meta.stage == "patern+"
        mid, name = ("patern_plus", "PATERN⁺") if plus else ("patern_minus", "PATERN⁻")
        if any(r.id == mid for r in out):  # two models of one stage: tell them apart by position
            mid, name = f"{mid}_{len(out) + 1}", f"{name} #{len(out) + 1}"
        out.append(Reviewed(mid, f"{name} ({Path(p).name})", str(p), model))
    if len(out) == 2 and out[0].model.feature_names != out[1].model.feature_names:
        raise WorkbenchError("the two models have different feature schemas; they cannot review the same data",
                             out[1].path)
    return out


@dataclass
class Known:
    """The labeled data the latent spaces are drawn from (a sample per terrain, enough to show each cluster)."""

    labels: np.ndarray  # (N,) terrain names
    patches: np.ndarray
    views: np.ndarray
    features: np.ndarray
    source: np.ndarray
    time_s: np.ndarray
    paths: list[str]


def known_data(models: list[Reviewed], paths: list[str] | None, per_terrain: int) -> tuple[Known | None, list[str]]:
    """`paths`, or the datasets the first model names in model.json where they are still there, unchanged."""
    notes = []
    if paths is None:
        found = [find_dataset(ref) for ref in models[0].model.meta.datasets]
        paths = [str(p) for p, _ in found if p is not None]
        if missing := [why for p, why in found if p is None]:
            notes.append(f"{'; '.join(missing)}; latent spaces show fewer known samples (give --known DATASET...)")
    if not paths:
        return None, notes + ["no known data: latent spaces show the model's cluster centroids only"]
    ds = load_dataset(paths if len(paths) > 1 else paths[0])
    check_schema(models[0].model, ds, ", ".join(paths))
    labels = ds.labels
    idx = subsample(labels, per_terrain)
    idx = idx[np.array([lab is not None for lab in labels[idx]], bool)]
    if idx.size == 0:
        raise WorkbenchError("the known data has no labeled samples (ingest it with --terrain or --labels)",
                             ", ".join(paths))
    return Known(labels[idx].astype(str), np.asarray(ds.patches[idx]), ds.views[idx], ds.features[idx],
                 ds.samples["source"].to_numpy()[idx], ds.samples["time_s"].to_numpy()[idx], list(paths)), notes


def embed(model: PaternModel, patches: np.ndarray, views: np.ndarray, features: np.ndarray
          ) -> dict[str, np.ndarray]:
    """φ_vis (of each sample's first valid view) and φ_pro."""
    phi, _ = model.embed_views(patches, views)
    first = np.argmax(views, axis=1) if len(views) else np.zeros(0, int)
    return {"phi_vis": phi[np.arange(len(phi)), first], "phi_pro": model.embed_features(features)}


def fit_spaces(m: Reviewed, known_phi: dict[str, np.ndarray] | None, fallback: dict[str, np.ndarray]
               ) -> dict[str, Projection]:
    """A PCA per space on the known data (or, without any, on `fallback` and the cluster centroids)."""
    out = {}
    for space, key in zip(SPACES, ("vis", "pro")):
        cents = np.array([c.centroid for c in m.model.meta.clusters_in(key).values()]
                         ).reshape(-1, m.model.arch.embed_dim)
        data = known_phi[space] if known_phi is not None and len(known_phi[space]) >= 4 else \
            np.concatenate([fallback[space].reshape(-1, cents.shape[1]), cents])
        out[space] = fit(data)
    return out


def log_spaces(rec: rr.RecordingStream, m: Reviewed, projs: dict[str, Projection], known: Known | None,
               known_phi: dict[str, np.ndarray] | None) -> None:
    """Static: the known samples coloured by terrain, and every cluster centroid the model stores (PATERN⁺'s
    novel clusters in their decision's colour), labeled."""
    for space, key in zip(SPACES, ("vis", "pro")):
        base = f"latent/{m.id}/{space}"
        if known is not None and known_phi is not None:  # embeddings come with the known data
            rec.log(f"{base}/known", rr.Points3D(projs[space](known_phi[space]),
                                                 colors=colors.terrain_colors(known.labels), radii=0.01), static=True)
        clusters = m.model.meta.clusters_in(key)
        if clusters:
            names = list(clusters)
            cents = np.array([clusters[n].centroid for n in names])
            readable = np.array([colors.readable(colors.terrain_color(n)) for n in names], np.uint8)  # labels too
            rec.log(f"{base}/centroids", rr.Points3D(projs[space](cents), colors=readable,
                                                     radii=0.04, labels=names, show_labels=True), static=True)
