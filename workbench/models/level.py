"""The level of a trained utility: the ranking loss fixes its differences only, the planner reads exp(-u) whole."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from .model import PaternModel


def anchor_level(model: PaternModel, phi_views: np.ndarray, views: np.ndarray, target: float) -> float:
    """Shift u_vis's last bias by c (returned) so that its mean over the samples (each the mean over its valid views,
    as `PaternModel.embed_views` gives it) is `target`.

    The ranking loss fixes only differences of utility, so a retrained u_vis can sit at any level; the planner reads
    exp(-u) against distance, and a level 2 higher makes every terrain 7× cheaper (the preference 7× weaker). The
    bias is inside the softplus, so the shift is found by bisection on the mean (monotone in c)."""
    n, v, d = phi_views.shape
    last = model.u_vis.net[-1]
    assert isinstance(last, nn.Linear)
    bias = last.bias
    z = torch.from_numpy(np.ascontiguousarray(phi_views.reshape(-1, d), np.float32)).to(bias.device)
    mask = torch.from_numpy(np.asarray(views, np.float64))
    count = mask.sum(1).clamp(min=1)
    with torch.no_grad():
        pre = model.u_vis.net(z).squeeze(-1).double().cpu().reshape(n, v)

        def mean_at(c: float) -> float:
            return float(((torch.nn.functional.softplus(pre - c) * mask).sum(1) / count).mean())
        lo, hi = -50.0, 50.0  # mean_at falls from ~50 to ~0 over this range
        for _ in range(80):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if mean_at(mid) > target else (lo, mid)
        c = (lo + hi) / 2
        bias.sub_(c)
    return float(c)
