"""The layouts a review opens with: camera | BEV + cost | latent spaces, time series below, so nothing needs
arranging by hand."""

from __future__ import annotations

import rerun.blueprint as rrb


def recording(models: list[tuple[str, str]]) -> rrb.Blueprint:
    """`models`: (entity id, display name) of each reviewed model, in command-line order."""
    cost = [rrb.Spatial2DView(name=f"cost · {name}", origin="/", contents=[f"+ /cost/{mid}/**", f"+ /plan/{mid}/**",
                                                                          "+ /plan/goal"])
            for mid, name in models]
    bev = rrb.Spatial2DView(name="BEV + planned trajectories", origin="/", contents=["+ /bev/**", "+ /plan/**"])
    world = rrb.Spatial2DView(name="world (top-down, x right, y up)", origin="/world")
    latent = [rrb.Spatial3DView(name=f"{space} · {name}", origin=f"/latent/{mid}/{space}")
              for mid, name in models for space in ("phi_vis", "phi_pro")]
    series = [rrb.TimeSeriesView(name="u_vis", origin="/timeseries/u_vis"),
              rrb.TimeSeriesView(name="u_pro", origin="/timeseries/u_pro"),
              rrb.TimeSeriesView(name="novelty (u_vis − u_pro)² and threshold", origin="/timeseries/novelty"),
              rrb.TimeSeriesView(name="speed m/s", origin="/timeseries/speed"),
              rrb.TextLogView(name="adaptation decisions", origin="/events")]
    top = rrb.Horizontal(
        rrb.Vertical(rrb.Spatial2DView(name="camera", origin="/camera"), world, row_shares=[1, 1]),
        rrb.Vertical(bev, rrb.Horizontal(*cost), row_shares=[1, 1]),
        rrb.Grid(*latent, grid_columns=2),
        column_shares=[1, 1.4, 1.2])
    return rrb.Blueprint(rrb.Vertical(top, rrb.Horizontal(*series), row_shares=[3, 1]),
                         rrb.TimePanel(timeline="log_time"), collapse_panels=False)


def dataset(terrains: list[str], models: list[tuple[str, str]]) -> rrb.Blueprint:
    grids = [rrb.Spatial2DView(name=f"patches · {t}", origin=f"/patches/{t}") for t in terrains]
    latent = [rrb.Spatial3DView(name=f"{space} · {name}", origin=f"/latent/{mid}/{space}")
              for mid, name in models for space in ("phi_vis", "phi_pro")]
    return rrb.Blueprint(rrb.Horizontal(rrb.Grid(*grids), rrb.Grid(*latent, grid_columns=2), column_shares=[1, 1]),
                         collapse_panels=True)
