"""What models are made from: labeled datasets refused when their features are not finite, and their provenance."""

from __future__ import annotations

import numpy as np
import pytest

from tests.datasets.conftest import TERRAINS, make_content, write
from workbench.errors import WorkbenchError
from workbench.models.data import labeled_data
from workbench.models.preferences import parse

PREFS = parse([[t] for t in TERRAINS])


def test_labeled_data_and_its_provenance(tmp_path):
    out = write(tmp_path / "ds", make_content(n=30))
    data, meta = labeled_data([str(out)], PREFS, "prefs.toml")
    assert len(data.labels) == 28 and meta.n_unlabeled_skipped == 2  # two samples of make_content are unlabeled
    assert meta.datasets[0].path == str(out) and len(meta.datasets[0].sha256) == 64
    assert meta.stage == "patern-" and meta.preferences == [[t] for t in TERRAINS]


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_features_that_are_not_finite_are_refused(tmp_path, value):
    c = make_content(n=30)
    c.rows["features"][7, 2] = value  # an edited or damaged dataset: ingest never writes one
    out = write(tmp_path / "ds", c)
    with pytest.raises(WorkbenchError, match="NaN or infinite features") as e:
        labeled_data([str(out)], PREFS, "prefs.toml")
    assert str(out) in str(e.value)
