"""Validation metrics: triplet accuracy, k-NN terrain accuracy, ranking accuracy, utility agreement."""

from __future__ import annotations

import numpy as np

from .meta import LatentCluster


def triplet_accuracy(anchor: np.ndarray, positive: np.ndarray, negative: np.ndarray) -> float:
    """Fraction of triplets whose positive is nearer the anchor than the negative."""
    if len(anchor) == 0:
        return float("nan")
    dp = np.linalg.norm(anchor - positive, axis=1)
    dn = np.linalg.norm(anchor - negative, axis=1)
    return float(np.mean(dp < dn))


def knn_accuracy(train: np.ndarray, train_labels: np.ndarray, query: np.ndarray, query_labels: np.ndarray,
                 k: int = 5) -> float:
    """Fraction of queries whose k nearest training embeddings vote for their terrain (ties: the nearest)."""
    if len(query) == 0:
        return float("nan")
    correct = 0
    for i, row in enumerate(_nearest(train, query, k)):
        votes: dict[str, int] = {}
        for j in row:
            votes[train_labels[j]] = votes.get(train_labels[j], 0) + 1
        best = max(votes.values())
        winner = next(train_labels[j] for j in row if votes[train_labels[j]] == best)
        correct += winner == query_labels[i]
    return correct / len(query)


KNN_BLOCK_BYTES = 64 * 2**20  # distances computed at a time: a query block, not all [Q, T] at once (GBs at scale)


def _nearest(train: np.ndarray, query: np.ndarray, k: int) -> list[np.ndarray]:
    """Per query, the indices of its k nearest training rows, nearest first, ties by index (a stable sort's)."""
    block = max(1, KNN_BLOCK_BYTES // max(1, train.size * train.itemsize))
    out = []
    for a in range(0, len(query), block):
        d = ((query[a:a + block, None, :] - train[None, :, :]) ** 2).sum(-1)
        if d.shape[1] <= k:
            out += list(np.argsort(d, axis=1, kind="stable"))
            continue
        kth = np.partition(d, k - 1, axis=1)[:, k - 1:k]
        for row, limit in zip(d, kth):
            cand = np.flatnonzero(row <= limit)  # every row a stable sort could put in the first k
            out.append(cand[np.argsort(row[cand], kind="stable")][:k])
    return out


def ranking_accuracy(utility: np.ndarray, ranks: np.ndarray, max_pairs: int = 200_000,
                     rng: np.random.Generator | None = None) -> float:
    """Fraction of pairs of differently ranked samples that the utility orders as the ranks do (rank 0 best)."""
    n = len(utility)
    if n < 2:
        return float("nan")
    n_pairs = n * (n - 1) // 2
    if n_pairs > max_pairs:
        # The same pairs as picking from every (i < j) in order, without listing them all (GBs at the paper's
        # volume): the k-th pair in that order is found from where each row's pairs start.
        pick = (rng or np.random.default_rng(0)).choice(n_pairs, max_pairs, replace=False)
        starts = np.arange(n) * n - np.arange(n) * (np.arange(n) + 1) // 2  # index of pair (i, i+1)
        i = np.searchsorted(starts, pick, side="right") - 1
        j = pick - starts[i] + i + 1
    else:
        i, j = np.triu_indices(n, 1)
    differ = ranks[i] != ranks[j]
    i, j = i[differ], j[differ]
    if len(i) == 0:
        return float("nan")
    better_i = ranks[i] < ranks[j]
    return float(np.mean(np.where(better_i, utility[i] > utility[j], utility[j] > utility[i])))


def agreement(u_vis: np.ndarray, u_pro: np.ndarray) -> tuple[float, float]:
    """(mean squared difference, Pearson correlation) of paired utilities."""
    if len(u_vis) < 2:
        return float("nan"), float("nan")
    mse = float(np.mean((u_vis - u_pro) ** 2))
    corr = float(np.corrcoef(u_vis, u_pro)[0, 1]) if u_vis.std() > 0 and u_pro.std() > 0 else float("nan")
    return mse, corr


def clusters(embeddings: np.ndarray, labels: np.ndarray) -> dict[str, LatentCluster]:
    """Per terrain: centroid, spread (RMS distance to the centroid) and count."""
    out = {}
    for t in sorted(set(labels)):
        e = embeddings[labels == t]
        c = e.mean(0)
        out[str(t)] = LatentCluster(c.tolist(), float(np.sqrt(((e - c) ** 2).sum(1).mean())), int(len(e)))
    return out
