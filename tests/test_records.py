"""Typed records to and from JSON: nested records, optional keys, NaN, and errors that name the key."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest

from workbench.adapt.report import AdaptReport, SourceNovelty
from workbench.models.meta import CalibrationRecord, ClusterReport, TimeRange
from workbench.records import RecordError, from_json, keep_none, to_json


@dataclass
class Inner:
    a: float
    b: int | None = keep_none()


@dataclass
class Outer:
    name: str
    inner: list[Inner]
    by: dict[str, Inner] = field(default_factory=dict)
    note: str | None = None


def test_round_trip_and_optional_keys():
    rec = Outer("x", [Inner(1.5), Inner(math.nan, 3)], {"k": Inner(2.0, 1)})
    data = to_json(rec)
    assert data == {"name": "x", "inner": [{"a": 1.5, "b": None}, {"a": None, "b": 3}],
                    "by": {"k": {"a": 2.0, "b": 1}}}  # note (None) left out, b (keep_none) written as null
    back = from_json(Outer, data)
    assert back.inner[0] == Inner(1.5) and math.isnan(back.inner[1].a) and back.by["k"].b == 1


@pytest.mark.parametrize("data, words", [
    ({"name": "x", "inner": [{"a": "one"}]}, "Outer.inner[0].a: expected float"),
    ({"name": "x", "inner": [{"b": 1}]}, "Outer.inner[0]: missing key(s) a"),
    ({"name": "x", "inner": [], "colour": "red"}, "unknown key(s) colour"),
    ({"name": "x", "inner": [{"a": 1.0, "b": True}]}, "Outer.inner[0].b"),
])
def test_errors_name_the_key(data, words):
    with pytest.raises(RecordError) as e:
        from_json(Outer, data)
    assert words in str(e.value)


def test_the_adapt_report_keeps_its_documented_keys():
    cluster = ClusterReport(name="novel-1", sources=["a.mcap"], time_ranges=[TimeRange("a.mcap", 1.0, 2.0)],
                            n_samples=9, novelty_mean=1.0, vis_distance_mean=2.0, nearest_known="concrete",
                            distance=1.4, threshold=1.0, distances={"concrete": 1.4}, feature_distance=3.0,
                            feature_guard=1.0, decision="no_match", reason="far", decided_by="mu")
    report = AdaptReport(model="m", known=["k"], novel=["a.mcap"], mu=1.0, rule="workbench", feature_guard=True,
                         keep_familiar=True, calibration=CalibrationRecord(0.4, {"concrete": 0.3}),
                         n_novel_samples=10, n_flagged=9, novel_stretches=[TimeRange("a.mcap", 1.0, 2.0)],
                         per_source=[SourceNovelty("a.mcap", 10, 0.9, {"utility_gap": 0.8})], clusters=[cluster],
                         needs_operator_label=["novel-1"], retrained=False)
    data = to_json(report)
    assert data["clusters"][0]["assigned_terrain"] is None and data["clusters"][0]["assigned_rank"] is None
    assert {"model", "n_flagged", "per_source", "clusters", "needs_operator_label", "retrained"} <= set(data)
    assert "metrics_before" not in data  # a dry run has none, as before
    assert from_json(AdaptReport, data) == report
