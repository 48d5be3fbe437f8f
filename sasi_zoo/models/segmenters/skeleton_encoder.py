"""Per-frame skeleton features: the front end that replaces FACT's I3D video features.

SASI says only that FACT was moved "from video features to skeleton-based features" (Implementation
section); how is not stated. The zoo's choice (option (c) of the research notes, ``fact_babel.md`` B.9),
a per-frame MLP, shared by FACT and the ``framewise`` baseline so that the two differ only in the
segmentation head (temporal context comes from FACT's dilated temporal convolutions):

1. translation-invariant frame description: the xyz of every joint relative to the root joint (joint 0,
   the NTU-25 spine base) of the same frame, the root's displacement since the previous frame (0 on the
   first frame; causal, so a prefix never sees later frames), and the remaining input channels (the
   timestamp) as they are; BABEL trajectories wander metres away from the origin, which a per-frame model
   cannot factor out by itself;
2. ``BatchNorm1d`` of that vector (as the GCN backbones' ``data_bn``), with statistics over the observed
   frames only;
3. ``Linear -> ReLU -> Dropout -> Linear -> ReLU`` to ``out_dim``.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


class SkeletonFrameEncoder(nn.Module):
    """``(N, C, T, V, M)`` and ``valid_len`` -> a list of ``(valid_len[i], out_dim)`` frame features."""

    def __init__(
        self,
        in_channels: int,
        num_joints: int,
        num_persons: int,
        hidden_dim: int,
        out_dim: int,
        dropout: float,
    ) -> None:
        super().__init__()
        if in_channels < 3:
            raise ValueError(f"the skeleton encoder needs xyz joints (in_channels >= 3), got {in_channels}")
        in_dim = (in_channels * num_joints + 3) * num_persons
        self.norm = nn.BatchNorm1d(in_dim)
        self.net = nn.Sequential(
            nn.Linear(in_dim, hidden_dim),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(hidden_dim, out_dim),
            nn.ReLU(inplace=True),
        )

    @staticmethod
    def frame_features(x: Tensor) -> Tensor:
        """``(N, C, T, V, M) -> (N, T, (C * V + 3) * M)``: root-relative joints and the extra channels of
        every joint, then the root's step since the previous frame, per person."""
        n, _, t = x.shape[:3]
        xyz, extra = x[:, :3], x[:, 3:]
        root = xyz[:, :, :, :1]
        step = torch.zeros_like(root)
        step[:, :, 1:] = root[:, :, 1:] - root[:, :, :-1]
        joints = torch.cat([xyz - root, extra], dim=1).permute(0, 2, 4, 1, 3).reshape(n, t, -1)
        return torch.cat([joints, step.permute(0, 2, 4, 1, 3).reshape(n, t, -1)], dim=2)

    def forward(self, x: Tensor, valid_len: Tensor) -> list[Tensor]:
        lengths = valid_len.tolist()
        feats = self.frame_features(x)
        observed = torch.cat([feats[i, :length] for i, length in enumerate(lengths)])
        return list(self.net(self.norm(observed)).split(lengths))
