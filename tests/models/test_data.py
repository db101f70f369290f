"""What models are made from: labeled datasets refused when their features are not finite, and their provenance;
data refused when its feature groups are not the model's, naming the groups (a log without an IMU has no inertial)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.datasets.conftest import TERRAINS, make_content, write
from workbench.errors import WorkbenchError
from workbench.ingest.features import FeatureConfig, feature_names
from workbench.models.data import check_features, labeled_data
from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel
from workbench.models.networks import Architecture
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



def _model(groups: tuple[str, ...]) -> PaternModel:
    names = feature_names(FeatureConfig(), groups)
    return PaternModel(Architecture(), len(names), ModelMeta([["concrete"], ["grass"]], names))


@pytest.mark.parametrize("model_groups,data_groups,says", [
    (("inertial", "joints", "feet"), ("joints", "feet"),
     "(210 vs 180 features: the data lacks the inertial feature group the model was trained with)"),
    (("inertial", "joints", "feet"), ("joints",),
     "(210 vs 144 features: the data lacks the inertial, feet feature groups the model was trained with)"),
    (("joints",), ("inertial", "joints"), "(144 vs 174 features: the model was trained without the inertial feature "
                                          "group)"),
])
def test_data_without_a_group_the_model_has_is_refused_naming_the_group(model_groups, data_groups, says):
    model = _model(model_groups)
    with pytest.raises(WorkbenchError) as e:
        check_features(model, feature_names(FeatureConfig(), data_groups), "spot_ros2_ds")
    msg = str(e.value)
    assert msg.startswith("spot_ros2_ds: the model and the data have different feature schemas") and says in msg, msg
    assert "\n" not in msg
    check_features(model, feature_names(FeatureConfig(), model_groups), "ds")  # its own schema passes
