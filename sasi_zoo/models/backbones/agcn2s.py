"""2s-AGCN (joint stream): two-stream adaptive graph convolutional network.

Paper: L. Shi, Y. Zhang, J. Cheng, H. Lu, "Two-Stream Adaptive Graph Convolutional Networks for
Skeleton-Based Action Recognition", CVPR 2019.
Official code: https://github.com/lshiwjx/2s-AGCN (``model/agcn.py::Model``, CC BY-NC 4.0); this is an
independent re-implementation from the notes in ``shared/research/baselines_a.md`` section 2.

Faithful to the official joint-stream network (the bone stream is the same network trained on bone
vectors; the two-stream result sums the logits of two separately trained models):

* data BN over ``M*V*C`` channels (each person slot has its own statistics), persons folded into the batch;
* ten ``TCN_GCN_unit`` s ``ReLU(unit_tcn(unit_gcn(x)) + residual(x))``, residual none (block 1) /
  identity / strided 1x1 conv + BN, ``unit_tcn`` = ``Conv(9x1, stride) + BN`` without activation;
* ``unit_gcn``: for each of the K = 3 subsets ``{I, In, Out}`` (``graph.spatial_graph``, contracted as
  ``x A``), ``M_k = A_k + B_k + C_k`` with ``A_k`` fixed (a buffer), ``B_k`` learnable and initialised to
  the constant 1e-6, and the data-dependent
  ``C_k = softmax_dim=-2(theta_k(x)^T phi_k(x) / (C_e T))`` (``C_e = C_out / 4``, softmax over the source
  joint); ``y = BN(sum_k W_k(x M_k))`` with BN gamma 1e-6, plus its own residual ``down(x)``, ReLU;
* head: mean over (T', V'), mean over persons, ``Linear(256, classes)``; no dropout;
* initialisation: kaiming fan-out convs with zero bias, BN (1, 0), the GCN output BN gamma 1e-6,
  ``W_k`` ~ N(0, sqrt(2 / (C_out C_in K))), classifier weight ~ N(0, sqrt(2 / classes)) and PyTorch's
  default classifier bias.

3,469,360 parameters with 60 classes and one person (3,484,780 with 120), as the official model.

Deviations:

* no hard-coded ``.cuda()``: the fixed graph is a buffer and follows the module's device;
* ``base_channels`` / ``stage_blocks`` options (official 64 and ten blocks) give test-sized versions;
  ``drop_out`` adds a head dropout before the classifier (0 = the official head);
* ``forward_features`` returns the last block's map ``(N, M, D, T', V')`` (the official forward pools
  inside).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import (
    OFFICIAL_STAGE_BLOCKS,
    GCNTCNBlock,
    StagedBackbone,
)
from sasi_zoo.models.backbones.base import (
    bn_init,
    conv_init,
    register_fixed_graph,
    residual_branch,
)
from sasi_zoo.models.graph import get_layout, spatial_graph
from sasi_zoo.models.registry import register_model


def conv_branch_init(conv: nn.Conv2d, branches: int) -> None:
    """N(0, sqrt(2 / (C_out C_in k branches))) weights, zero bias (2s-AGCN's ``conv_branch_init``)."""
    c_out, c_in, k = conv.weight.shape[:3]
    nn.init.normal_(conv.weight, 0, math.sqrt(2.0 / (c_out * c_in * k * branches)))
    nn.init.zeros_(conv.bias)


def unit_tcn(in_channels: int, out_channels: int, kernel_size: int = 9, stride: int = 1) -> nn.Sequential:
    """``Conv(k x 1, stride) + BN``, kaiming fan-out conv, BN (1, 0); no activation."""
    conv = nn.Conv2d(in_channels, out_channels, (kernel_size, 1), stride=(stride, 1),
                     padding=((kernel_size - 1) // 2, 0))  # fmt: skip
    bn = nn.BatchNorm2d(out_channels)
    conv_init(conv)
    bn_init(bn, 1)
    return nn.Sequential(conv, bn)


class AdaptiveGCN(nn.Module):
    """``unit_gcn``: per subset ``x (A_k + B_k + C_k)`` then ``W_k``; BN (gamma 1e-6) + ``down``, ReLU."""

    def __init__(
        self, in_channels: int, out_channels: int, adjacency: Tensor, coff_embedding: int = 4
    ) -> None:
        super().__init__()
        k = adjacency.shape[0]
        self.inter_channels = max(1, out_channels // coff_embedding)
        register_fixed_graph(self, "A", adjacency)
        self.PA = nn.Parameter(torch.full_like(adjacency, 1e-6))
        self.conv_a = nn.ModuleList(nn.Conv2d(in_channels, self.inter_channels, 1) for _ in range(k))
        self.conv_b = nn.ModuleList(nn.Conv2d(in_channels, self.inter_channels, 1) for _ in range(k))
        self.conv_d = nn.ModuleList(nn.Conv2d(in_channels, out_channels, 1) for _ in range(k))
        self.down: nn.Module = (
            nn.Sequential(nn.Conv2d(in_channels, out_channels, 1), nn.BatchNorm2d(out_channels))
            if in_channels != out_channels
            else nn.Identity()
        )
        self.bn = nn.BatchNorm2d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                conv_init(m)
            elif isinstance(m, nn.BatchNorm2d):
                bn_init(m, 1)
        bn_init(self.bn, 1e-6)
        for conv in self.conv_d:
            conv_branch_init(conv, k)

    def attention(self, x: Tensor, k: int) -> Tensor:
        """``C_k``: ``(N, V, V)``, each column (target joint) a softmax over the source joints."""
        n, _, t, v = x.shape
        theta = self.conv_a[k](x).permute(0, 3, 1, 2).reshape(n, v, self.inter_channels * t)
        phi = self.conv_b[k](x).reshape(n, self.inter_channels * t, v)
        return torch.softmax(theta @ phi / theta.shape[-1], dim=-2)

    def forward(self, x: Tensor) -> Tensor:
        n, c, t, v = x.shape
        a = self.A + self.PA
        flat = x.reshape(n, c * t, v)
        y = sum(
            self.conv_d[k]((flat @ (a[k] + self.attention(x, k))).reshape(n, c, t, v))
            for k in range(a.shape[0])
        )
        return self.relu(self.bn(y) + self.down(x))


class AGCNBlock(GCNTCNBlock):
    """``TCN_GCN_unit``: ``ReLU(unit_tcn(unit_gcn(x)) + residual(x))``."""

    def __init__(
        self, in_channels: int, out_channels: int, adjacency: Tensor, stride: int, residual: bool
    ) -> None:
        super().__init__(
            AdaptiveGCN(in_channels, out_channels, adjacency),
            unit_tcn(out_channels, out_channels, stride=stride),
            residual_branch(in_channels, out_channels, stride, residual),
        )


class AGCN2s(StagedBackbone):
    """2s-AGCN (one stream): data BN over (M, V, C), ten adaptive-graph blocks, mean-pool head."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        base_channels: int = 64,
        stage_blocks: Sequence[int] = OFFICIAL_STAGE_BLOCKS,
        drop_out: float = 0.0,
    ) -> None:
        adjacency = torch.from_numpy(spatial_graph(get_layout(graph)))
        super().__init__(
            lambda s: AGCNBlock(s.in_channels, s.out_channels, adjacency, s.stride, s.residual),
            num_classes,
            in_channels,
            num_joints,
            num_persons,
            graph,
            base_channels,
            stage_blocks,
            drop_out,
        )


@register_model(tiny={"base_channels": 8, "stage_blocks": [1, 1, 1]})
def agcn2s(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    drop_out: float = 0.0,
) -> AGCN2s:
    """2s-AGCN (CVPR 2019), one stream (joints; feed bone vectors for the bone stream)."""
    return AGCN2s(
        num_classes=num_classes, in_channels=in_channels, num_joints=num_joints, num_persons=num_persons,
        graph=graph, base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else OFFICIAL_STAGE_BLOCKS,
        drop_out=drop_out,
    )  # fmt: skip
