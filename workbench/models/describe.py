"""What a model is, for `workbench info MODEL`: a dict for JSON and readable text."""

from __future__ import annotations

from typing import Any

from ..records import to_json
from .model import FORMAT, PaternModel
from .networks import n_parameters


def describe_model(model: PaternModel, path: str) -> dict[str, Any]:
    m = model.meta
    return {
        "path": path, "kind": "model", "format": FORMAT, "version": model.file_version, "stage": m.stage,
        "preferences": m.preferences,
        "parameters": {name: n_parameters(mod) for name, mod in model.modules().items()},
        "n_features": model.n_features, "feature_groups": m.feature_groups, "metrics": m.metrics,
        "clusters": to_json(m.clusters), "datasets": to_json(m.datasets),
        "training": {k: v for k, v in to_json(m.training or {}).items() if k != "history"},
        "adaptation": to_json(m.adaptation), "versions": m.versions,
    }


def format_model(d: dict[str, Any]) -> str:
    prefs = " > ".join("=".join(g) for g in d["preferences"] or [])
    lines = [f"model     {d['path']}  ({d['stage']}, {d['format']} v{d['version']})",
             f"ranking   {prefs}",
             "networks  " + ", ".join(f"{k} {v:,} params" for k, v in d["parameters"].items()),
             f"features  {d['n_features']}"]
    if d["metrics"]:
        lines.append("metrics   " + "  ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}"
                                              for k, v in d["metrics"].items()))
    for space in ("pro", "vis"):
        for t, c in (d["clusters"].get(space) or {}).items():
            lines.append(f"cluster   Φ_{space} {t:<16} n {c['count']:5d}  spread {c['spread']:.3f}")
    for ds in d["datasets"]:
        lines.append(f"data      {ds.get('path')}  {ds.get('n_samples')} samples  sha256 {str(ds.get('sha256'))[:12]}")
    return "\n".join(lines)
