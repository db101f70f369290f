"""The four networks of the paper: f_vis, f_pro (triplet-trained encoders) and u_vis, u_pro (utilities)."""

from __future__ import annotations

import typing
from dataclasses import dataclass

import torch
from torch import nn
from torch.nn import functional as F


@dataclass(frozen=True)
class Architecture:
    embed_dim: int = 8  # φ_vis and φ_pro size (the paper)
    vis_channels: tuple[int, int, int] = (32, 64, 128)  # 3 conv layers of 5x5 kernels: ~260k parameters
    # The 150 px/m BEV oversamples the camera beyond ~1.5 m (it resolves ~1 cm there), so the patch is averaged
    # 2x2 first: no measurable loss, and a cost map 4x cheaper.
    vis_pool: int = 2
    # Valid (unpadded) convolutions: a tile's φ_vis is then exactly a crop of the whole BEV's feature map, so a
    # cost map is computed fully convolutionally (plan/costmap.py). 2 = the zero-padded layers of earlier models.
    vis_padding: int = 0
    pro_hidden: int = 16  # f_pro: n_features -> 16 -> 16 -> 8, ~4k parameters for ~210 features
    utility_hidden: int = 16  # u: 8 -> 16 -> 1
    # Embeddings on the unit sphere (as the original code): the triplet margin, and so μ, then has a fixed scale,
    # and held-out windows of a known terrain stay in its cluster (free φ_pro drifted: k-NN fell to ~80 %).
    normalize_vis: bool = True
    normalize_pro: bool = True


class VisualEncoder(nn.Module):
    """64x64 RGB patch (uint8 or [0,1] float, NCHW) -> φ_vis."""

    def __init__(self, arch: Architecture):
        super().__init__()
        c1, c2, c3 = arch.vis_channels
        pad = arch.vis_padding
        self.convs = nn.ModuleList([nn.Conv2d(3, c1, 5, stride=2, padding=pad),
                                    nn.Conv2d(c1, c2, 5, stride=2, padding=pad),
                                    nn.Conv2d(c2, c3, 5, stride=2, padding=pad)])
        self.head = nn.Linear(c3, arch.embed_dim)
        self.pool: int = arch.vis_pool
        self.normalize: bool = arch.normalize_vis

    def layers(self) -> list[nn.Conv2d]:
        """The convolutions, in order."""
        return [typing.cast(nn.Conv2d, c) for c in self.convs]

    def features(self, x: torch.Tensor, last_stride: int = 2) -> torch.Tensor:
        """The conv trunk on an image batch (NCHW); `last_stride` > 2 samples the last layer more sparsely."""
        if x.dtype == torch.uint8:
            x = x.float() / 255.0
        x = x - 0.5
        if self.pool > 1:
            x = F.avg_pool2d(x, self.pool)
        return self.convolve(x, last_stride)

    def convolve(self, x: torch.Tensor, last_stride: int = 2,
                 weights: list[torch.Tensor] | None = None) -> torch.Tensor:
        """The convolutions of `features` on its normalised, pooled input (NCHW, any memory format: a channels-last
        one runs ~2x faster in oneDNN and gives channels-last features). `weights`: the layers' weights in another
        memory format (`channels_last_weights`), the same values: a channels-last input otherwise has each weight
        copied channels-last on every call."""
        for i, conv in enumerate(self.layers()):
            stride = last_stride if i == len(self.convs) - 1 else conv.stride
            w = conv.weight if weights is None else weights[i]
            x = F.relu(F.conv2d(x, w, conv.bias, stride=stride, padding=conv.padding))
        return x

    def channels_last_weights(self) -> list[torch.Tensor]:
        """The convolutions' weights copied channels-last, for `convolve` on several channels-last inputs."""
        return [conv.weight.detach().contiguous(memory_format=torch.channels_last) for conv in self.layers()]

    def embed(self, pooled: torch.Tensor) -> torch.Tensor:
        """φ_vis from trunk features averaged over space (N, C)."""
        z = self.head(pooled)
        return F.normalize(z, dim=1) if self.normalize else z

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed(self.features(x).mean(dim=(2, 3)))


class ProprioEncoder(nn.Module):
    """Normalised proprioceptive feature vector -> φ_pro."""

    def __init__(self, n_features: int, arch: Architecture):
        super().__init__()
        h = arch.pro_hidden
        self.net = nn.Sequential(nn.Linear(n_features, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                                 nn.Linear(h, arch.embed_dim))
        self.normalize = arch.normalize_pro

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = self.net(x)
        return F.normalize(z, dim=1) if self.normalize else z


class Utility(nn.Module):
    """φ -> a non-negative preference utility (higher: more preferred)."""

    def __init__(self, arch: Architecture):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(arch.embed_dim, arch.utility_hidden), nn.ReLU(),
                                 nn.Linear(arch.utility_hidden, 1))

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return F.softplus(self.net(z)).squeeze(-1)


def n_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
