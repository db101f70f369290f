"""The palette: every line the viewer draws over its own background is readable on both themes, and clusters take
the colour family of the terrain they were given, by adaptation or by an operator."""

from __future__ import annotations

import pytest

from workbench.models.meta import ClusterReport
from workbench.viz import colors


def test_contrast_is_wcag():
    assert colors.contrast((255, 255, 255), (0, 0, 0)) == pytest.approx(21.0)
    assert colors.contrast((128, 128, 128), (128, 128, 128)) == pytest.approx(1.0)
    assert colors.contrast((255, 255, 255), (200, 200, 200)) < 2  # the old τ grey on the light theme


@pytest.mark.parametrize("theme", sorted(colors.THEME_BACKGROUNDS))
def test_every_series_and_plan_colour_reads_on_both_themes(theme):
    bg = colors.THEME_BACKGROUNDS[theme]
    lines = [*colors.MODEL, colors.NOVELTY, colors.THRESHOLD, colors.SPEED, colors.GOAL]
    assert min(colors.contrast(c, bg) for c in lines) >= 3.0


def test_models_and_the_novelty_pair_are_told_apart():
    assert len(set(colors.MODEL)) == len(colors.MODEL) and colors.model_color(3) == colors.model_color(0)
    assert colors.NOVELTY != colors.THRESHOLD


def _cluster(name: str, decision: str, terrain: str | None) -> ClusterReport:
    return ClusterReport(name=name, sources=[], time_ranges=[], n_samples=1, novelty_mean=0, vis_distance_mean=0,
                         nearest_known="grass", distance=0, threshold=1, distances={}, feature_distance=0,
                         feature_guard=1, decision=decision, assigned_terrain=terrain)


def test_extrapolated_and_labeled_clusters_share_their_terrains_family():
    ext = colors.decision_color(_cluster("novel-1≈grass", "extrapolated", "grass"))
    lab = colors.decision_color(_cluster("novel-1=grass", "labeled", "grass"))
    assert ext == lab != colors.NO_MATCH
    assert ext[1] > ext[0] and ext[1] > ext[2]  # still green, as grass is
    assert colors.decision_color(_cluster("novel-2", "no_match", None)) == colors.NO_MATCH


@pytest.mark.parametrize("name", sorted(colors.TERRAIN))
def test_centroid_labels_read_on_both_themes_and_keep_their_hue(name):
    c = colors.TERRAIN[name]
    r = colors.readable(c)
    assert min(colors.contrast(r, bg) for bg in colors.THEME_BACKGROUNDS.values()) >= 3.0
    assert sorted(range(3), key=lambda i: r[i]) == sorted(range(3), key=lambda i: c[i]) or len(set(c)) < 3
    if min(colors.contrast(c, bg) for bg in colors.THEME_BACKGROUNDS.values()) >= 3.0:
        assert r == c  # a colour that already reads is left alone
