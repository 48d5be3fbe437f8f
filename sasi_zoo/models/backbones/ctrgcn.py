"""CTR-GCN: channel-wise topology refinement graph convolution.

Paper: Y. Chen, Z. Zhang, C. Yuan, B. Li, Y. Deng, W. Hu, "Channel-wise Topology Refinement Graph
Convolution for Skeleton-Based Action Recognition", ICCV 2021.
Official code: https://github.com/Uason-Chen/CTR-GCN (``model/ctrgcn.py::Model``, CC BY-NC 4.0); this is
an independent re-implementation from notes (``shared/research/baselines_a.md`` section 4).

Faithful to the official network: the same ten blocks (``stage_blocks=[4, 3, 3]``), the same
parameter tensors (1,446,522 parameters with 60 classes, 3 channels, 25 joints and one person; 1,461,942
with 120 classes) and the same initialisation (kaiming fan-out convs, GCN-output BN gamma 1e-6, MS-TCN BN
gamma ~ N(1, 0.02), classifier ~ N(0, sqrt(2 / classes))).

Deviations, all off the official path unless the corresponding option is changed:

* ``in_channels`` other than 3 or 9 (4 with the SASI timestamp channel): the official rule
  ``rel = in_channels // 8`` gives zero relation channels for the raw input, which cannot be built. The
  input block always uses the official raw-input width ``rel = 8``; deeper blocks keep ``in // 8``
  (at least 1, so that test-sized ``base_channels`` below 8 still build).
* ``base_channels`` and ``stage_blocks`` are options (the official code hard-codes 64 and ten blocks) so
  that CPU- and test-sized versions exist; the defaults are the official values.
* ``num_persons`` defaults to 1 (BABEL); the official NTU configs use 2 (1,446,672 parameters).
* ``forward_features`` returns the last block's map ``(N, M, D, T', V')`` before pooling (the official
  forward pools inside); the head (mean over T'V', then M, dropout, linear) is unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import (
    OFFICIAL_STAGE_BLOCKS,
    BlockSpec,
    GCNTCNBlock,
    StagedBackbone,
)
from sasi_zoo.models.backbones.base import (
    bn_init,
    conv_bn,
    conv_init,
    residual_branch,
)
from sasi_zoo.models.backbones.ctrgcn_fused import fused_block
from sasi_zoo.models.graph import get_layout, spatial_graph
from sasi_zoo.models.registry import register_model


def _ms_tcn_init(module: nn.Module) -> None:
    """The MS-TCN's own initialisation: kaiming fan-out convs with zero bias, BN gamma ~ N(1, 0.02)."""
    if isinstance(module, nn.Conv2d):
        conv_init(module)
    elif isinstance(module, nn.BatchNorm2d):
        nn.init.normal_(module.weight, 1.0, 0.02)
        nn.init.zeros_(module.bias)


class CTRGC(nn.Module):
    """Channel-wise topology refinement for one adjacency subset.

    ``Q = alpha * conv4(tanh(pool_T(conv1 x)_u - pool_T(conv2 x)_v)) + A`` gives one ``V x V`` topology per
    output channel, applied to ``conv3 x`` as ``out[n, c, t, u] = sum_v Q[n, c, u, v] x3[n, c, t, v]``.
    """

    def __init__(self, in_channels: int, out_channels: int, rel_channels: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, rel_channels, 1)
        self.conv2 = nn.Conv2d(in_channels, rel_channels, 1)
        self.conv3 = nn.Conv2d(in_channels, out_channels, 1)
        self.conv4 = nn.Conv2d(rel_channels, out_channels, 1)
        for conv in (self.conv1, self.conv2, self.conv3, self.conv4):
            conv_init(conv)

    def forward(self, x: Tensor, a: Tensor, alpha: Tensor) -> Tensor:
        x1 = self.conv1(x).mean(dim=-2)  # (N, R, V): pooled over time before the relation
        x2 = self.conv2(x).mean(dim=-2)
        relation = torch.tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2))  # (N, R, V, V)
        topology = self.conv4(relation) * alpha + a[None, None]  # (N, C_out, V, V)
        return torch.einsum("ncuv,nctv->nctu", topology, self.conv3(x))


class UnitGCN(nn.Module):
    """Sum of the K subset CTRGCs on a learnable ``PA`` (initialised to A), BN (gamma 1e-6), residual,
    ReLU."""

    def __init__(self, in_channels: int, out_channels: int, adjacency: Tensor, rel_channels: int) -> None:
        super().__init__()
        self.convs = nn.ModuleList(
            CTRGC(in_channels, out_channels, rel_channels) for _ in range(adjacency.shape[0])
        )
        self.PA = nn.Parameter(adjacency.clone())
        self.alpha = nn.Parameter(torch.zeros(1))
        self.bn = nn.BatchNorm2d(out_channels)
        self.down: nn.Module = (
            conv_bn(in_channels, out_channels) if in_channels != out_channels else nn.Identity()
        )
        bn_init(self.bn, 1e-6)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x: Tensor) -> Tensor:
        y = sum(conv(x, self.PA[k], self.alpha) for k, conv in enumerate(self.convs))
        return self.relu(self.bn(y) + self.down(x))


class MultiScaleTCN(nn.Module):
    """Four parallel temporal branches of ``channels / 4`` each (two dilated 5x1 convs, a max-pool and a
    strided 1x1), concatenated; no inner residual, no final activation."""

    def __init__(
        self, channels: int, stride: int = 1, kernel_size: int = 5, dilations: tuple[int, ...] = (1, 2)
    ) -> None:
        super().__init__()
        num_branches = len(dilations) + 2
        if channels % num_branches:
            raise ValueError(f"CTR-GCN's MS-TCN needs channels divisible by {num_branches}, got {channels}")
        b = channels // num_branches

        def entry() -> list[nn.Module]:
            return [nn.Conv2d(channels, b, 1), nn.BatchNorm2d(b), nn.ReLU(inplace=True)]

        branches: list[nn.Module] = []
        for d in dilations:
            pad = (kernel_size + (kernel_size - 1) * (d - 1) - 1) // 2
            conv = nn.Conv2d(b, b, (kernel_size, 1), padding=(pad, 0), stride=(stride, 1), dilation=(d, 1))
            branches.append(nn.Sequential(*entry(), conv, nn.BatchNorm2d(b)))
        pool = nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0))
        branches.append(nn.Sequential(*entry(), pool, nn.BatchNorm2d(b)))
        branches.append(nn.Sequential(nn.Conv2d(channels, b, 1, stride=(stride, 1)), nn.BatchNorm2d(b)))
        self.branches = nn.ModuleList(branches)
        self.apply(_ms_tcn_init)

    def forward(self, x: Tensor) -> Tensor:
        return torch.cat([branch(x) for branch in self.branches], dim=1)


class TCNGCNBlock(GCNTCNBlock):
    """``ReLU(MS-TCN(UnitGCN(x)) + residual(x))``; the residual is none, identity or a strided 1x1 conv
    + BN. ``fused = False`` keeps the module path in eval too (for speed comparisons)."""

    fused: bool = True

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        adjacency: Tensor,
        rel_channels: int,
        stride: int = 1,
        residual: bool = True,
    ) -> None:
        super().__init__(
            UnitGCN(in_channels, out_channels, adjacency, rel_channels),
            MultiScaleTCN(out_channels, stride=stride),
            residual_branch(in_channels, out_channels, stride, residual),
        )
        self.stride = stride

    def forward(self, x: Tensor) -> Tensor:
        """Inference (eval, no autograd) runs the same function in fewer, larger kernels
        (``ctrgcn_fused.py``, in-place); training and eval with gradients take the module path."""
        if self.training or not self.fused or torch.is_grad_enabled():
            return super().forward(x)
        return fused_block(self, x)


class CTRGCN(StagedBackbone):
    """CTR-GCN backbone: data BN over (M, V, C), stages of ``TCNGCNBlock`` s, mean-pool head (zero bias)."""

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

        def make_block(s: BlockSpec) -> TCNGCNBlock:
            rel = max(1, s.in_channels // 8) if s.residual else 8  # the input block: rel = 8
            return TCNGCNBlock(s.in_channels, s.out_channels, adjacency, rel, s.stride, s.residual)

        super().__init__(
            make_block,
            num_classes,
            in_channels,
            num_joints,
            num_persons,
            graph,
            base_channels,
            stage_blocks,
            drop_out,
        )
        nn.init.zeros_(self.fc.bias)


@register_model(tiny={"base_channels": 8, "stage_blocks": [1, 1, 1]})
def ctrgcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    drop_out: float = 0.0,
) -> CTRGCN:
    """CTR-GCN (ICCV 2021) with the official ten-block layout unless ``stage_blocks`` says otherwise."""
    return CTRGCN(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else OFFICIAL_STAGE_BLOCKS,
        drop_out=drop_out,
    )
