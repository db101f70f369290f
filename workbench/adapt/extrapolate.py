"""Give each novel cluster the preference of the known terrain it feels like, or say that none does.

The paper's rule: the nearest known cluster in Φ_pro, accepted within μ. f_pro was trained on the known terrains
only, so a feel unlike any of them can still land near one (an MLP maps unseen inputs anywhere); the decision
therefore also checks the features themselves: the cluster's mean must lie within half the distance from that
terrain to its nearest other known terrain, in units of the terrains' own spread.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.meta import LatentCluster


@dataclass
class FeelReference:
    """The known terrains in feature space: centroids and pooled within-terrain spread (normalised features)."""

    terrains: list[str]
    centroids: np.ndarray  # (T, F)
    scale: np.ndarray  # (F,)

    @classmethod
    def fit(cls, x: np.ndarray, labels: np.ndarray) -> FeelReference:
        terrains = sorted(set(labels.tolist()))
        cents = np.array([x[labels == t].mean(0) for t in terrains])
        scale = np.mean([x[labels == t].std(0) for t in terrains], axis=0) + 1e-6
        return cls(terrains, cents, scale)

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.sqrt(np.mean(((a - b) / self.scale) ** 2)))

    def guard(self, terrain: str) -> float:
        i = self.terrains.index(terrain)
        others = [self.distance(self.centroids[i], self.centroids[j]) for j in range(len(self.terrains)) if j != i]
        return 0.5 * min(others) if others else float("inf")


@dataclass
class Decision:
    nearest_known: str
    distance: float  # in Φ_pro, to the nearest known cluster's centroid
    distances: dict[str, float]
    feature_distance: float
    feature_guard: float
    decision: str  # "extrapolated" or "no_match"
    assigned_terrain: str | None
    reason: str
    decided_by: str  # the test that rejected it ("mu", "feature_guard"), or those that accepted it ("mu+feature_guard")


def decide(phi_pro: np.ndarray, x: np.ndarray, known_pro: dict[str, LatentCluster], feel: FeelReference, mu: float,
           guard: bool = True) -> Decision:
    """The decision for one novel cluster: its φ_pro and normalised features (N, .). `guard=False` is the paper's
    rule, μ alone (the feature distance is still measured, for the report)."""
    c = phi_pro.mean(0)
    dists = {t: float(np.linalg.norm(c - np.asarray(k.centroid))) for t, k in sorted(known_pro.items())}
    nearest = min(dists, key=lambda t: dists[t])
    fd = feel.distance(x.mean(0), feel.centroids[feel.terrains.index(nearest)]) if nearest in feel.terrains else np.inf
    limit = feel.guard(nearest) if nearest in feel.terrains else 0.0
    seen = (nearest, dists[nearest], dists, fd, limit)
    if dists[nearest] > mu:
        return Decision(*seen, "no_match", None,
                        f"nearest known cluster {nearest} is {dists[nearest]:.2f} away in Φ_pro, beyond μ = {mu:g}",
                        "mu")
    if not guard:
        return Decision(*seen, "extrapolated", nearest,
                        f"feels like {nearest}: {dists[nearest]:.2f} in Φ_pro (μ = {mu:g}; feature guard off)", "mu")
    if fd > limit:
        return Decision(*seen, "no_match", None,
                        f"within μ of {nearest} in Φ_pro, but its features are {fd:.2f} from {nearest}'s, beyond "
                        f"{limit:.2f}: f_pro never saw anything like it", "feature_guard")
    return Decision(*seen, "extrapolated", nearest,
                    f"feels like {nearest}: {dists[nearest]:.2f} in Φ_pro (μ = {mu:g}), features {fd:.2f} "
                    f"(≤ {limit:.2f})", "mu+feature_guard")
