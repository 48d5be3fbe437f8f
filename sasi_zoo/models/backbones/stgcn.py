"""ST-GCN: spatial temporal graph convolutional networks.

Paper: S. Yan, Y. Xiong, D. Lin, "Spatial Temporal Graph Convolutional Networks for Skeleton-Based Action
Recognition", AAAI 2018.
Official code: https://github.com/yysijie/st-gcn (``net/st_gcn.py::Model``, ``net/utils/tgcn.py``,
``net/utils/graph.py``; BSD-2-Clause); this is an independent re-implementation from the notes in
``shared/research/baselines_a.md`` section 1.

Faithful to the official network:

* data BN over ``V*C`` channels with the persons folded into the batch (persons share statistics);
* ten blocks: GCN (one 1x1 conv to ``K*C_out`` with bias, then
  ``y[c, t, w] = sum_k sum_v z[k, c, t, v] (A_k * M_k)[v, w]``), TCN ``BN -> ReLU -> Conv(9x1, stride) ->
  BN -> Dropout``, residual none (block 1) / identity / strided 1x1 conv + BN, ``ReLU`` after the sum;
* the "spatial" partition (K = 3, centre joint 21) of ``graph.stgcn_graph``, fixed (a buffer), times a
  learnable per-block edge-importance mask initialised to ones (multiplicative, not shared);
* dropout (0.5 in the NTU configs) in blocks 2-10 only, after the TCN's last BN;
* head: mean over (T', V'), mean over persons, a 1x1 classifier;
* initialisation of ``processor/recognition.py::weights_init``: conv weights ~ N(0, 0.02) with zero bias,
  BN gamma ~ N(1, 0.02) and beta 0, edge importance 1.

3,098,832 parameters with 60 classes (3,114,252 with 120), as the official model (3 channels, 25 joints).

Deviations:

* the classifier is an ``nn.Linear`` (the official 1x1 ``Conv2d`` on a 1x1 map is the same map and the same
  parameter count), initialised like the official conv;
* ``base_channels`` / ``stage_blocks`` options (official 64 and ten blocks) give test-sized versions;
  ``drop_out`` adds a head dropout before the classifier (0 = the official head);
* ``forward_features`` returns the last block's map ``(N, M, D, T', V')`` (the official forward pools
  inside).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import (
    OFFICIAL_STAGE_BLOCKS,
    block_plan,
    check_graph,
    shared_data_bn,
)
from sasi_zoo.models.backbones.base import SkeletonBackbone, check_input, register_fixed_graph
from sasi_zoo.models.graph import get_layout, stgcn_graph
from sasi_zoo.models.registry import register_model


def stgcn_init(module: nn.Module) -> None:
    """The official ``weights_init``: conv ~ N(0, 0.02) with zero bias, BN gamma ~ N(1, 0.02), beta 0."""
    if isinstance(module, nn.Conv1d | nn.Conv2d | nn.Linear):
        nn.init.normal_(module.weight, 0.0, 0.02)
        if module.bias is not None:
            nn.init.zeros_(module.bias)
    elif isinstance(module, nn.BatchNorm1d | nn.BatchNorm2d):
        nn.init.normal_(module.weight, 1.0, 0.02)
        nn.init.zeros_(module.bias)


class GraphConv(nn.Module):
    """``ConvTemporalGraphical``: a 1x1 conv to ``K * C_out`` then the ``x A`` contraction per subset."""

    def __init__(self, in_channels: int, out_channels: int, num_subsets: int) -> None:
        super().__init__()
        self.num_subsets = num_subsets
        self.conv = nn.Conv2d(in_channels, out_channels * num_subsets, 1)

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        n, _, t, v = x.shape
        z = self.conv(x).reshape(n, self.num_subsets, -1, t, v)
        return torch.einsum("nkctv,kvw->nctw", z, a)


class STGCNBlock(nn.Module):
    """``ReLU(TCN(GCN(x, A * M)) + residual(x))`` with its own edge-importance mask ``M`` (init 1)."""

    def __init__(
        self, in_channels: int, out_channels: int, num_subsets: int, num_joints: int,
        stride: int, residual: bool, dropout: float,
    ) -> None:  # fmt: skip
        super().__init__()
        self.gcn = GraphConv(in_channels, out_channels, num_subsets)
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(out_channels),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_channels, out_channels, (9, 1), stride=(stride, 1), padding=(4, 0)),
            nn.BatchNorm2d(out_channels),
            nn.Dropout(dropout) if dropout else nn.Identity(),
        )
        self.residual: nn.Module | None
        if not residual:
            self.residual = None
        elif in_channels == out_channels and stride == 1:
            self.residual = nn.Identity()
        else:
            self.residual = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1)), nn.BatchNorm2d(out_channels)
            )
        self.edge_importance = nn.Parameter(torch.ones(num_subsets, num_joints, num_joints))
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: Tensor, a: Tensor) -> Tensor:
        y = self.tcn(self.gcn(x, a * self.edge_importance))
        if self.residual is not None:
            y = y + self.residual(x)
        return self.relu(y)


class STGCN(SkeletonBackbone):
    """ST-GCN backbone: data BN over (V, C) per person, ten ST-GCN blocks, mean-pool head."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        strategy: str = "spatial",
        base_channels: int = 64,
        stage_blocks: Sequence[int] = OFFICIAL_STAGE_BLOCKS,
        dropout: float = 0.5,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        register_fixed_graph(self, "A", torch.from_numpy(stgcn_graph(layout, strategy)))
        k = self.A.shape[0]

        self.data_bn = nn.BatchNorm1d(in_channels * num_joints)
        self.blocks = nn.ModuleList(
            STGCNBlock(s.in_channels, s.out_channels, k, num_joints, s.stride, s.residual,
                       dropout if s.residual else 0.0)
            for s in block_plan(in_channels, base_channels, stage_blocks)
        )  # fmt: skip
        self.feature_dim = self.blocks[-1].tcn[2].out_channels
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(self.feature_dim, num_classes)
        self.apply(stgcn_init)
        for block in self.blocks:
            nn.init.ones_(block.edge_importance)

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        x = shared_data_bn(x, self.data_bn)  # persons share the data-BN statistics
        for block in self.blocks:
            x = block(x, self.A)
        return x.reshape(n, m, *x.shape[1:])


@register_model(tiny={"base_channels": 8, "stage_blocks": [1, 1, 1]})
def stgcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    strategy: str = "spatial",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    dropout: float = 0.5,
    drop_out: float = 0.0,
) -> STGCN:
    """ST-GCN (AAAI 2018), official NTU configuration; ``dropout`` is the in-block dropout (0.5 in the
    configs), ``drop_out`` an optional head dropout (absent officially)."""
    return STGCN(
        num_classes=num_classes, in_channels=in_channels, num_joints=num_joints, num_persons=num_persons,
        graph=graph, strategy=strategy, base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else OFFICIAL_STAGE_BLOCKS,
        dropout=dropout, drop_out=drop_out,
    )  # fmt: skip
