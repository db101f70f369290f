"""The layouts a review opens with: camera | BEV + cost | latent spaces, time series below, so nothing needs
arranging by hand."""

from __future__ import annotations

import rerun.blueprint as rrb

from .sink import CAPTURE_TIME


def recording(models: list[tuple[str, str]], clusters: list[tuple[str, str]] | None = None,
              novelty_top: float | None = None, world: tuple[float, float, float, float] | None = None,
              bev_size: tuple[int, int] | None = None) -> rrb.Blueprint:
    """`models`: (entity id, short display name) of each reviewed model, in command-line order; `clusters`: (entity
    path, title) of each patch grid of a cluster that waits for an operator's label, shown beside the camera;
    `novelty_top`: the largest of the novelty score and τ, to fix that plot's axis from 0; `world`: (x0, x1, y0, y1)
    of the whole recorded path in the world view's coordinates, so the view opens on all of it (fitted to the
    first frame's data, it cut the path off); `bev_size`: (width, height) of the logged BEV-shaped images, so a cost
    view keeps room below its image for the command label."""
    below = rrb.VisualBounds2D(x_range=(0, bev_size[0]), y_range=(0, 1.2 * bev_size[1])) if bev_size else None
    cost = [rrb.Spatial2DView(name=f"cost · {name}", origin="/", contents=[f"+ /cost/{mid}/**", f"+ /plan/{mid}/**",
                                                                          "+ /plan/goal"], visual_bounds=below)
            for mid, name in models]
    # Both models' arcs over the one BEV; their command labels stay in the cost views, where each is alone.
    bev = rrb.Spatial2DView(name="BEV + plans", origin="/",
                            contents=["+ /bev/**", "+ /plan/**", *[f"- /plan/{mid}/command" for mid, _ in models]])
    bounds = rrb.VisualBounds2D(x_range=world[:2], y_range=world[2:]) if world else None
    world_view = rrb.Spatial2DView(name="world · top-down", origin="/world", visual_bounds=bounds)
    # A tab per model: two latent views side by side per tab instead of four in one narrow grid.
    latent = rrb.Tabs(*[rrb.Vertical(*[rrb.Spatial3DView(name=f"{label} · {name}", origin=f"/latent/{mid}/{space}")
                                       for space, label in (("phi_vis", "Φ_vis"), ("phi_pro", "Φ_pro"))], name=name)
                        for mid, name in models])
    series = [rrb.TimeSeriesView(name="u_vis", origin="/timeseries/u_vis"),
              rrb.TimeSeriesView(name="u_pro", origin="/timeseries/u_pro"),
              # From 0, with headroom for the legend: τ is often a tenth of the score, and an axis fitted to the data
              # would leave it on the bottom edge under the legend.
              rrb.TimeSeriesView(name="novelty · τ", origin="/timeseries/novelty",
                                 plot_legend=rrb.PlotLegend(corner="LeftTop"),
                                 axis_y=rrb.ScalarAxis(range=(0.0, 1.5 * novelty_top)) if novelty_top else None),
              rrb.TimeSeriesView(name="speed m/s", origin="/timeseries/speed"),
              rrb.TextLogView(name="events", origin="/events")]
    grids = [rrb.Spatial2DView(name=title, origin=path) for path, title in clusters or []]
    camera = rrb.Spatial2DView(name="camera", origin="/camera")
    left = rrb.Vertical(rrb.Horizontal(camera, *grids, column_shares=[4 / 3] + [1] * len(grids)) if grids else camera,
                        world_view, row_shares=[1, 1])
    top = rrb.Horizontal(left, rrb.Vertical(bev, rrb.Horizontal(*cost), row_shares=[1, 1]), latent,
                         column_shares=[1.2 + 0.5 * len(grids), 1.4, 1])
    # The viewer's own side panels start folded away: at 1600 px they took a third of the width from the views.
    return rrb.Blueprint(rrb.Vertical(top, rrb.Horizontal(*series, column_shares=[1, 1, 1, 0.8, 1.6]),
                                      row_shares=[3, 1]),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(timeline=CAPTURE_TIME, state="expanded"))


def dataset(terrains: list[str], models: list[tuple[str, str]]) -> rrb.Blueprint:
    grids = [rrb.Spatial2DView(name=f"patches · {t}", origin=f"/patches/{t}") for t in terrains]
    latent = [rrb.Spatial3DView(name=f"{space} · {name}", origin=f"/latent/{mid}/{space}")
              for mid, name in models for space in ("phi_vis", "phi_pro")]
    return rrb.Blueprint(rrb.Horizontal(rrb.Grid(*grids), rrb.Grid(*latent, grid_columns=2), column_shares=[1, 1]),
                         collapse_panels=True)
