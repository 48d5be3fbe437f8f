"""Pieces shared by the ST-GCN family: the block plan (ST-GCN, 2s-AGCN, Shift-GCN, CTR-GCN), the
``relu(tcn(gcn(x)) + residual(x))`` block and the data-BN + blocks + pooled-head trunk (2s-AGCN, Shift-GCN,
CTR-GCN), the data BN over ``M*V*C`` (also DeGCN, MixFormer, BlockGCN), the ``V*C`` one shared by the
persons (ST-GCN, ProtoGCN) and the graph check.

The four stack ten blocks ``3 -> 64 (no residual), 64 x3, 64 -> 128 (stride 2), 128 x2, 128 -> 256
(stride 2), 256 x2``, i.e. ``stage_blocks = (4, 3, 3)`` with ``base_channels = 64``; the first block of
every later stage doubles the width and halves the frames. Smaller plans build the test-sized versions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

from torch import Tensor, nn

from sasi_zoo.models.backbones.base import SkeletonBackbone, bn_init, check_input
from sasi_zoo.models.graph import get_layout

OFFICIAL_STAGE_BLOCKS: tuple[int, ...] = (4, 3, 3)


class BlockSpec(NamedTuple):
    in_channels: int
    out_channels: int
    stride: int
    residual: bool


def block_plan(in_channels: int, base_channels: int, stage_blocks: Sequence[int]) -> list[BlockSpec]:
    """The (C_in, C_out, stride, residual) of every block; the very first block has no residual."""
    if not stage_blocks or min(stage_blocks) < 1:
        raise ValueError(f"stage_blocks must list at least one block per stage, got {list(stage_blocks)}")
    plan: list[BlockSpec] = []
    c_in = in_channels
    for stage, n_blocks in enumerate(stage_blocks):
        c_out = base_channels * 2**stage
        for i in range(n_blocks):
            plan.append(BlockSpec(c_in, c_out, 2 if stage > 0 and i == 0 else 1, bool(plan)))
            c_in = c_out
    return plan


def person_data_bn(x: Tensor, bn: nn.BatchNorm1d) -> Tensor:
    """2s-AGCN-style data BN over ``M*V*C`` channels (own statistics per person slot), then persons
    folded into the batch: ``(N, C, T, V, M) -> (N*M, C, T, V)``."""
    n, c, t, v, m = x.shape
    if bn.num_features != m * v * c:
        raise ValueError(
            f"data BN was built for {bn.num_features} = M*V*C channels but the input has M={m}, V={v}, "
            f"C={c}; build the model with num_persons={m}"
        )
    x = bn(x.permute(0, 4, 3, 1, 2).reshape(n, m * v * c, t))
    return x.reshape(n, m, v, c, t).permute(0, 1, 3, 4, 2).reshape(n * m, c, t, v)


def shared_data_bn(x: Tensor, bn: nn.BatchNorm1d) -> Tensor:
    """ST-GCN / PYSKL ``'VC'`` data BN over ``V*C`` channels with the persons folded into the batch first
    (all person slots share the statistics): ``(N, C, T, V, M) -> (N*M, C, T, V)``."""
    n, c, t, v, m = x.shape
    x = bn(x.permute(0, 4, 3, 1, 2).reshape(n * m, v * c, t))
    return x.reshape(n, m, v, c, t).permute(0, 1, 3, 4, 2).reshape(n * m, c, t, v)


def check_graph(num_joints: int, layout_joints: int, graph: str) -> None:
    if layout_joints != num_joints:
        raise ValueError(f"graph {graph!r} has {layout_joints} joints but num_joints={num_joints}")


class GCNTCNBlock(nn.Module):
    """The family's block: ``relu(tcn(gcn(x)) + residual(x))``, with no residual when ``residual`` is None."""

    def __init__(self, gcn: nn.Module, tcn: nn.Module, residual: nn.Module | None) -> None:
        super().__init__()
        self.gcn = gcn
        self.tcn = tcn
        self.residual = residual
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: Tensor) -> Tensor:
        y = self.tcn(self.gcn(x))
        if self.residual is not None:
            y = y + self.residual(x)
        return self.relu(y)


class StagedBackbone(SkeletonBackbone):
    """Data BN over ``(M, V, C)``, one block per ``block_plan`` entry (``make_block(spec)``), mean-pool
    head with the classifier drawn from ``N(0, 2 / num_classes)``: the trunk of 2s-AGCN, Shift-GCN and
    CTR-GCN, which differ only in their blocks."""

    def __init__(
        self,
        make_block: Callable[[BlockSpec], nn.Module],
        num_classes: int,
        in_channels: int,
        num_joints: int,
        num_persons: int,
        graph: str,
        base_channels: int,
        stage_blocks: Sequence[int],
        drop_out: float,
    ) -> None:
        super().__init__()
        check_graph(num_joints, get_layout(graph).num_joints, graph)
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.data_bn = nn.BatchNorm1d(num_persons * num_joints * in_channels)
        bn_init(self.data_bn, 1)
        plan = block_plan(in_channels, base_channels, stage_blocks)
        self.blocks = nn.Sequential(*(make_block(spec) for spec in plan))
        self.feature_dim = plan[-1].out_channels
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(self.feature_dim, num_classes)
        nn.init.normal_(self.fc.weight, 0, math.sqrt(2.0 / num_classes))

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        x = self.blocks(person_data_bn(x, self.data_bn))
        return x.reshape(n, m, *x.shape[1:])
