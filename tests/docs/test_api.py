"""Each package states its public names (`__all__`), each resolves to a documented object, the pipeline's entry
points have Google-style sections (the API reference renders them), and importing a package stays cheap."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import workbench

PACKAGES = ["workbench", *(f"workbench.{m.name}" for m in pkgutil.iter_modules(workbench.__path__) if m.ispkg)]

# The calls "Using the workbench from Python" makes: each says what it takes, returns and raises.
ENTRY_POINTS = ["workbench.ros.open_recording", "workbench.ros.inspect_recording", "workbench.ingest.ingest",
                "workbench.ingest.load_ingest_config", "workbench.datasets.load", "workbench.models.load",
                "workbench.models.train_from_datasets", "workbench.models.read_preferences", "workbench.adapt.adapt",
                "workbench.viz.review_recording", "workbench.export.export", "workbench.executors.make_executor",
                "workbench.cli.main"]


def test_every_package_is_listed():
    assert len(PACKAGES) >= 13 and "workbench.ingest" in PACKAGES and "workbench.viz" in PACKAGES


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_and_is_documented(package):
    module = importlib.import_module(package)
    names = module.__all__
    assert names and len(set(names)) == len(names)
    for name in names:
        value = getattr(module, name)
        if inspect.isclass(value) or inspect.isfunction(value):
            doc = inspect.getdoc(value) or ""
            assert doc and not doc.startswith(f"{name}("), (package, name)  # not the dataclass's generated one
            assert doc.splitlines()[0].strip(), (package, name)
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize("dotted", ENTRY_POINTS)
def test_entry_points_have_google_sections(dotted):
    package, name = dotted.rsplit(".", 1)
    func = getattr(importlib.import_module(package), name)
    doc = inspect.getdoc(func) or ""
    summary, _, rest = doc.partition("\n")
    assert summary.endswith(".") and len(summary) <= 116, summary  # one line, then the sections
    params = [p for p in inspect.signature(func).parameters if p not in ("self",)]
    if params:
        assert "\nArgs:\n" in f"\n{rest}", dotted
        for param in params:  # every argument is described
            assert f"    {param}: " in rest, (dotted, param)
    assert "\nReturns:\n" in f"\n{rest}", dotted


def test_importing_a_package_imports_nothing_heavy():
    code = ("import sys, workbench.ingest, workbench.ros, workbench.adapt, workbench.plan, workbench.evaluate, "
            "workbench.export, workbench.viz, workbench.sim, workbench.cli; "
            "print(sorted(m for m in ('torch', 'cv2', 'rerun', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
