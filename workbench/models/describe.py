"""What a model is, for `workbench info MODEL`: a dict for JSON and readable text."""

from __future__ import annotations

from typing import Any

from .model import PaternModel
from .networks import n_parameters


def describe_model(model: PaternModel, path: str) -> dict[str, Any]:
    m = model.meta
    return {
        "path": path, "kind": "model", "format": m.get("format"), "version": m.get("version"),
        "stage": m.get("stage", "patern-"), "preferences": m.get("preferences"),
        "parameters": {name: n_parameters(mod) for name, mod in model.modules().items()},
        "n_features": model.n_features, "feature_groups": m.get("feature_groups"),
        "metrics": m.get("metrics", {}), "clusters": m.get("clusters", {}), "datasets": m.get("datasets", []),
        "training": {k: v for k, v in (m.get("training") or {}).items() if k != "history"},
        "adaptation": m.get("adaptation"), "versions": m.get("versions", {}),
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
