"""Temporal resampling for backbones whose architecture fixes or constrains the frame count."""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor


def resample_frames(x: Tensor, num_frames: int) -> Tensor:
    """Linearly resample ``(N, C, T, V, M)`` to ``num_frames`` frames (``F.interpolate``, linear,
    ``align_corners=False``: the CTR-GCN-family feeders' crop-resize); a no-op when ``T`` already fits."""
    n, c, t, v, m = x.shape
    if t == num_frames:
        return x
    flat = x.permute(0, 1, 3, 4, 2).reshape(n, c * v * m, t)
    flat = F.interpolate(flat, size=num_frames, mode="linear", align_corners=False)
    return flat.reshape(n, c, v, m, num_frames).permute(0, 1, 4, 2, 3)
