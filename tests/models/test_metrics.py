"""The k-NN accuracy in blocks of queries (bounded memory at the paper's data volume) picks exactly the neighbours a
stable sort of every distance would, ties included."""

from __future__ import annotations

import numpy as np

from workbench.models import metrics as M


def test_blocked_neighbours_equal_a_full_stable_sort(monkeypatch):
    rng = np.random.default_rng(0)
    for _ in range(40):
        train = rng.integers(0, 4, (int(rng.integers(1, 300)), 3)).astype(np.float32)  # small integers: many ties
        query = rng.integers(0, 4, (int(rng.integers(1, 200)), 3)).astype(np.float32)
        k = int(rng.integers(1, 8))
        full = np.argsort(((query[:, None] - train[None]) ** 2).sum(-1), axis=1, kind="stable")[:, :k]
        monkeypatch.setattr(M, "KNN_BLOCK_BYTES", int(rng.integers(1, 5000)))
        got = M._nearest(train, query, k)
        assert len(got) == len(full) and all(np.array_equal(a, b) for a, b in zip(full, got))
        labels = np.array(["a", "b", "c"])[rng.integers(0, 3, len(train))]
        qlabels = np.array(["a", "b", "c"])[rng.integers(0, 3, len(query))]
        acc = M.knn_accuracy(train, labels, query, qlabels, k)
        monkeypatch.setattr(M, "KNN_BLOCK_BYTES", 10**12)
        assert acc == M.knn_accuracy(train, labels, query, qlabels, k)


def test_sampled_ranking_pairs_are_the_ones_picked_from_the_full_list():
    rng = np.random.default_rng(1)
    for n in (2, 3, 50, 701):
        utility, ranks = rng.random(n), rng.integers(0, 3, n)
        i, j = np.triu_indices(n, 1)
        for max_pairs in (1, 7, len(i) - 1, len(i)):
            if max_pairs < 1:
                continue
            pick = np.random.default_rng(0).choice(len(i), max_pairs, replace=False) if len(i) > max_pairs else \
                np.arange(len(i))
            a, b = i[pick], j[pick]
            differ = ranks[a] != ranks[b]
            a, b = a[differ], b[differ]
            want = float(np.mean(np.where(ranks[a] < ranks[b], utility[a] > utility[b], utility[b] > utility[a]))) \
                if len(a) else float("nan")
            got = M.ranking_accuracy(utility, ranks, max_pairs=max_pairs)
            assert got == want or (np.isnan(got) and np.isnan(want)), (n, max_pairs)
