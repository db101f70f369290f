"""`workbench review DATASET`: a patch grid per terrain and the latent spaces, read back from the .rrd."""

from __future__ import annotations

import numpy as np

from workbench.cli import main
from workbench.viz.dataset_review import patch_grid, review_dataset
from workbench.viz.rrd import read_summary


def test_dataset_review_has_a_grid_per_terrain_and_the_latent_spaces(known_datasets, trained_model, fake_plus,
                                                                     tmp_path):
    out = tmp_path / "ds.rrd"
    s = review_dataset(str(known_datasets[1]), [str(trained_model), str(fake_plus)], out)
    rrd = read_summary(out)
    assert s.terrains == {"grass": s.n_samples}
    assert rrd.entities["/patches/grass"].archetypes == {"Image"}
    for model in ("patern_minus", "patern_plus"):
        for space in ("phi_vis", "phi_pro"):
            for part in ("dataset", "known", "centroids"):
                e = rrd.entities[f"/latent/{model}/{space}/{part}"]
                assert e.static and "Points3D" in e.archetypes
    assert rrd.blueprints == 1


def test_cli_reviews_a_dataset(known_datasets, trained_model, tmp_path, capsys):
    out = tmp_path / "ds.rrd"
    assert main(["review", str(known_datasets[0]), "--model", str(trained_model), "--out", str(out)]) == 0
    assert f"rerun {out}" in capsys.readouterr().out
    assert "/patches/concrete" in read_summary(out).entities


def test_patch_grid_spreads_samples_over_the_set():
    patches = np.zeros((3, 2, 4, 4, 3), np.uint8)
    for i in range(3):
        patches[i, 1] = 10 * (i + 1)  # only the second view is valid
    views = np.zeros((3, 2), bool)
    views[:, 1] = True
    g = patch_grid(patches, views, n=2)
    assert g.shape == (8, 8, 3)
    assert g[0, 0, 0] == 10 and g[0, 4, 0] == 20 and g[4, 0, 0] == 30 and g[4, 4, 0] == 0
