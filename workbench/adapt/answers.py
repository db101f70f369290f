"""An operator's answers for novel clusters (`workbench label`): which cluster an answer names, whether it fits the
ranking, and the ranking once adaptation's decisions and the answers, in the order given, are applied."""

from __future__ import annotations

import re

from ..errors import WorkbenchError
from ..models.meta import ClusterReport, OperatorAnswer
from ..models.preferences import Preferences

_ID = re.compile(r"novel-\d+(?=$|[≈=])")


def cluster_id(name: str) -> str:
    """novel-K of a cluster name: novel-K, novel-K≈TERRAIN (extrapolated) or novel-K=TERRAIN (labeled)."""
    m = _ID.match(name)
    return m.group(0) if m else name


def find_cluster(clusters: list[ClusterReport], name: str, where: object = None) -> ClusterReport:
    """The cluster called `name`, by its full name or its novel-K id."""
    for c in clusters:
        if name in (c.name, cluster_id(c.name)):
            return c
    listed = ", ".join(f"{c.name} ({c.decision})" for c in clusters) or "none"
    raise WorkbenchError(f"no cluster {name!r}; the model's clusters: {listed}", where)


def check_answer(answer: OperatorAnswer, ranking: Preferences, known: list[str], where: object = None) -> None:
    """Refuse an answer that does not fit the model's ranking: a terrain it does not rank, a rank group past the
    new least-preferred one (counted without the cluster itself, as `apply` places it)."""
    if answer.terrain is not None and answer.terrain not in known:
        novel = " (that is a novel cluster, not a terrain)" if answer.terrain in ranking.rank else ""
        raise WorkbenchError(f"--as {answer.terrain}: not a terrain of the model's ranking{novel}; it ranks "
                             f"{', '.join(known)} (or give --rank N)", where)
    n = sum(1 for g in ranking.order if any(cluster_id(t) != answer.cluster for t in g))
    if answer.rank is not None and not 1 <= answer.rank <= n + 1:
        raise WorkbenchError(f"--rank {answer.rank}: the ranking has {n} rank groups (1 = most preferred); give 1 to "
                             f"{n}, or {n + 1} for a new least-preferred group", where)


def apply(clusters: list[ClusterReport], base: Preferences, answers: list[OperatorAnswer]) -> Preferences:
    """The ranking of the base's terrains and the clusters placed: each extrapolated one in its terrain's group,
    then each answer in turn (a later answer for a cluster replaces an earlier one). Labeled clusters are renamed
    and marked so in place, and every cluster's `assigned_rank` is set from the result."""
    groups = [list(g) for g in base.order]
    for c in clusters:
        if c.assigned_terrain is not None:
            groups[base.rank[c.assigned_terrain]].append(c.name)
    for a in answers:
        c = find_cluster(clusters, a.cluster)
        groups = [kept for kept in ([t for t in g if t != c.name] for g in groups) if kept]
        if a.terrain is not None:
            target = next(i for i, g in enumerate(groups) if a.terrain in g)
            c.name, c.reason = f"{cluster_id(c.name)}={a.terrain}", f"labeled by {a.by}: ranks as {a.terrain}"
        elif a.rank is not None and 1 <= a.rank <= len(groups) + 1:
            target = a.rank - 1
            c.name, c.reason = cluster_id(c.name), f"labeled by {a.by}: rank group {a.rank}"
            if target == len(groups):
                groups.append([])
        else:
            raise WorkbenchError(f"the operator's answer for {a.cluster} gives neither a terrain nor a rank group "
                                 f"of the ranking ({len(groups)} groups)")
        c.decision, c.decided_by, c.assigned_terrain = "labeled", "operator", a.terrain
        groups[target].append(c.name)
    ranking = Preferences(tuple(tuple(g) for g in groups))
    for c in clusters:
        c.assigned_rank = ranking.rank[c.name] + 1 if c.name in ranking.rank else None
    return ranking
