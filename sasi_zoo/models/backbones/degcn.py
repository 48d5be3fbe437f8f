"""DeGCN: deformable temporal graph convolution, two jointly trained streams (as released).

Paper: W. Myung, N. Su, J.-H. Xue, G. Wang, "DeGCN: Deformable Graph Convolutional Networks for
Skeleton-Based Action Recognition", IEEE Transactions on Image Processing 33, 2024.
Official code: https://github.com/WoominM/DeGCN_pytorch (``model/degcn.py::Model``, ``model/modules.py``;
MIT). Independent re-implementation from ``shared/research/baselines_b.md`` section 4.

What the released code trains (the paper's deformable *spatial* GC, DeSGC, was never released; its
author ships CTR-GC in its place, and so do we): ``data_bn`` over (M, V, C), then ``num_streams = 2``
independent backbones of ten blocks (64 x 4, 128 x 3, 256 x 3 channels, stride 2 at blocks 5 and 8),
each with its own classifier. A block is ``x1 = LReLU(gcn(x) + res1(x))``,
``LReLU(tcn(x1) + res2(x))``: the first block's GCN is a plain 3-subset graph conv on a learnable A,
the others a 4-scale grouped CTR-GC; the TCN has four branches of ``out/4`` channels, two of them a
deformable temporal GC (DeTGC: ``eta = 4`` learnable fractional offsets, initialised to
``linspace(-r, r, 4)``, linear interpolation between frames, then a ``(eta, 1, 1)`` Conv3d + BN) with
dilation 1 and 2, a max-pool and a strided 1x1 conv. LeakyReLU 0.1 everywhere; convs kaiming-normal
(a = 0.1, fan-out), BNs 1/0, classifiers ``N(0, sqrt(2 / classes))`` with PyTorch's default bias.
With 60 classes, 3 channels, 25 joints and one person it has 1,380,604 parameters (1,411,444 with 120),
the official counts.

Loss (``forward_train``): the sum over streams of the cross entropy of each stream's logits (the recipe
sets label smoothing 0.1, as the official ``LabelSmoothingCrossEntropy``); the prediction is the sum of
the streams' logits.

Deviations:

* **Index clamp (upstream bug).** The official DeTGC clamps its sampling indices to a hard-coded
  ``num_frame - 1`` (63, 31 and 15 for the three stages, i.e. a 64-frame input), so at any other length
  every frame beyond the 64th is silently read as frame 63. Ours clamps to the actual input length of
  each layer; at T = 64 the two are identical.
* Any ``T`` works (the output length is ``ceil(T / stride)``, like the other branches); upstream needs
  ``T`` divisible by 4.
* "First block" decides the plain graph conv and the ungrouped residual (upstream tests
  ``in_channels == 3``, which fails for 4 input channels: the timestamp channel would give CTR-GC zero
  relation channels).
* ``forward_features`` returns both streams' last maps concatenated along channels,
  ``(N, M, num_streams * 256, T', V)``; ``forward_head`` splits them again, so the logits are unchanged.
* ``base_channels`` / ``stage_blocks`` are options (defaults official) for test-sized versions;
  ``base_channels`` must be a multiple of 32 (the grouped CTR-GC needs ``3 * in / 8`` divisible by 4).
* No apex / half-precision flags (use the trainer's precision setting).
* Implementation only: DeTGC's ``(eta, 1, 1)`` Conv3d is evaluated as the equivalent 1x1 Conv2d over
  (channel, tap) pairs with the Conv3d's own weights (same parameters and initialisation, ~5x faster on
  CPU). No block is shared with ``ctrgcn.py``: DeGCN's CTR-GC is grouped and its TCN differs (LeakyReLU,
  DeTGC branches).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import check_graph, person_data_bn
from sasi_zoo.models.backbones.base import SkeletonBackbone, bn_init, check_input
from sasi_zoo.models.graph import get_layout, spatial_graph
from sasi_zoo.models.registry import register_model

LEAKY = 0.1
NUM_SCALES = 4


def _init_block(module: nn.Module) -> None:
    """DeGCN's ``init_param``: kaiming-normal (a = 0.1, leaky ReLU, fan-out) convs with zero bias, BN 1/0."""
    if isinstance(module, (nn.Conv2d, nn.Conv3d)):
        nn.init.kaiming_normal_(module.weight, a=LEAKY, mode="fan_out", nonlinearity="leaky_relu")
        if module.bias is not None:
            nn.init.zeros_(module.bias)
    elif isinstance(module, (nn.BatchNorm2d, nn.BatchNorm3d)):
        nn.init.ones_(module.weight)
        nn.init.zeros_(module.bias)


def pointwise(in_channels: int, out_channels: int, stride: int = 1, groups: int = 1) -> nn.Sequential:
    """``PointWiseTCN``: a (grouped, strided) 1x1 conv and BN."""
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1), groups=groups),
        nn.BatchNorm2d(out_channels),
    )


def deformable_temporal_sample(x: Tensor, positions: Tensor) -> Tensor:
    """Linear interpolation of ``x`` ``(N, C, T, V)`` at fractional frame ``positions`` ``(P,)``.

    Returns ``(N, C, P, V)``. Indices are clamped to ``[0, T - 1]`` (edge frames repeat); the weights come
    from the unclamped positions, so gradients reach ``positions`` through them.
    """
    t = x.shape[2]
    low = positions.detach().floor()
    high = low + 1
    w_low = (high - positions).view(1, 1, -1, 1)
    x_low = x.index_select(2, low.clamp(0, t - 1).long())
    x_high = x.index_select(2, high.clamp(0, t - 1).long())
    return x_low * w_low + x_high * (1 - w_low)


class DeTGC(nn.Module):
    """Deformable temporal GC: ``eta`` shared learnable offsets around each output frame, interpolated,
    then mixed by a ``(eta, 1, 1)`` Conv3d + BN3d."""

    def __init__(
        self, channels: int, eta: int, kernel_size: int = 5, stride: int = 1, dilation: int = 1
    ) -> None:
        super().__init__()
        self.stride, self.eta = stride, eta
        reach = (kernel_size + (kernel_size - 1) * (dilation - 1) - 1) // 2
        self.offsets = nn.Parameter(torch.linspace(-reach, reach, eta))
        self.conv_out = nn.Sequential(nn.Conv3d(channels, channels, (eta, 1, 1)), nn.BatchNorm3d(channels))

    def forward(self, x: Tensor) -> Tensor:
        n, c, t, v = x.shape
        centres = torch.arange(0, t, self.stride, dtype=x.dtype, device=x.device)
        positions = (centres[None, :] + self.offsets.to(x.dtype)[:, None]).reshape(-1)  # (eta * T_out,)
        sampled = deformable_temporal_sample(x, positions).reshape(n, c * self.eta, centres.numel(), v)
        # the (eta, 1, 1) Conv3d as the equivalent 1x1 Conv2d over (channel, tap) pairs: same weights and
        # initialisation as upstream, ~5x faster on CPU than PyTorch's Conv3d
        conv, bn = self.conv_out
        y = F.conv2d(sampled, conv.weight.reshape(conv.out_channels, -1, 1, 1), conv.bias)
        return bn(y.unsqueeze(2)).squeeze(2)


class GraphConv(nn.Module):
    """``ST_GC`` (first block): ``BN(sum_k A_k x W_k)`` on a learnable ``A`` initialised to the graph."""

    def __init__(self, in_channels: int, out_channels: int, adjacency: Tensor) -> None:
        super().__init__()
        self.A = nn.Parameter(adjacency.clone())
        self.conv = nn.Conv2d(in_channels, out_channels * adjacency.shape[0], 1)
        self.bn = nn.BatchNorm2d(out_channels)

    def forward(self, x: Tensor) -> Tensor:
        n, _, t, v = x.shape
        y = self.conv(x).reshape(n, self.A.shape[0], -1, t, v)
        return self.bn(torch.einsum("hvu,nhctu->nctv", self.A, y))


class GroupedCTRGC(nn.Module):
    """DeGCN's ``CTR_GC``: CTR-GC split into ``num_scales`` channel groups, one shared learnable ``A``.

    ``W = alpha * conv4(tanh(q_u - k_v)) + A`` with grouped 1x1 convs (``rel = in / 8``), aggregated as
    ``y[g, c, t, v] = sum_{a, u} W[g, a, c, v, u] * conv3(x)[g, a, c, t, u]``, then BN.
    """

    def __init__(self, in_channels: int, out_channels: int, adjacency: Tensor, num_scales: int) -> None:
        super().__init__()
        k = adjacency.shape[0]
        rel = in_channels // 8
        if rel < 1 or (rel * k) % num_scales or out_channels % num_scales:
            raise ValueError(
                f"DeGCN grouped CTR-GC cannot split {in_channels}->{out_channels} channels into {num_scales}"
                " scales; use base_channels that are a multiple of 32"
            )
        self.num_scales = num_scales
        self.A = nn.Parameter(adjacency.clone())
        self.conv1 = nn.Conv2d(in_channels, rel * k, 1, groups=num_scales)
        self.conv2 = nn.Conv2d(in_channels, rel * k, 1, groups=num_scales)
        self.conv3 = nn.Conv2d(in_channels, out_channels * k, 1, groups=num_scales)
        self.conv4 = nn.Conv2d(rel * k, out_channels * k, 1, groups=num_scales * k)
        self.alpha = nn.Parameter(torch.zeros(1))
        self.bn = nn.BatchNorm2d(out_channels)

    def forward(self, x: Tensor) -> Tensor:
        n, _, t, v = x.shape
        g, k = self.num_scales, self.A.shape[0]
        q, key = self.conv1(x).mean(dim=-2), self.conv2(x).mean(dim=-2)  # (N, rel*K, V)
        values = self.conv3(x).reshape(n, g, k, -1, t, v)
        weights = self.conv4(torch.tanh(q.unsqueeze(-1) - key.unsqueeze(-2))).reshape(n, g, k, -1, v, v)
        weights = weights * self.alpha + self.A.reshape(1, 1, k, 1, v, v)
        y = torch.einsum("ngacvu,ngactu->ngctv", weights, values).reshape(n, -1, t, v)
        return self.bn(y)


class MultiScaleDeformableTCN(nn.Module):
    """Four branches of ``channels / 4``: PW-LReLU-DeTGC(d=1), PW-LReLU-DeTGC(d=2), PW-LReLU-maxpool-BN,
    strided PW; concatenated."""

    def __init__(self, channels: int, eta: int, stride: int = 1) -> None:
        super().__init__()
        width = channels // NUM_SCALES

        def entry() -> list[nn.Module]:
            return [*pointwise(channels, width), nn.LeakyReLU(LEAKY)]

        self.branches = nn.ModuleList(
            [
                nn.Sequential(*entry(), DeTGC(width, eta, stride=stride, dilation=1)),
                nn.Sequential(*entry(), DeTGC(width, eta, stride=stride, dilation=2)),
                nn.Sequential(
                    *entry(), nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0)), nn.BatchNorm2d(width)
                ),
                pointwise(channels, width, stride=stride),
            ]
        )

    def forward(self, x: Tensor) -> Tensor:
        return torch.cat([branch(x) for branch in self.branches], dim=1)


class DeGCNBlock(nn.Module):
    """``Basic_Block``: ``x1 = LReLU(gcn(x) + res1(x))``; ``LReLU(tcn(x1) + res2(x))`` (res2 from ``x``)."""

    def __init__(
        self, in_channels: int, out_channels: int, adjacency: Tensor, eta: int, stride: int, first: bool
    ) -> None:
        super().__init__()
        groups = 1 if first else NUM_SCALES
        self.gcn: nn.Module = (
            GraphConv(in_channels, out_channels, adjacency)
            if first
            else GroupedCTRGC(in_channels, out_channels, adjacency, NUM_SCALES)
        )
        self.tcn = MultiScaleDeformableTCN(out_channels, eta, stride=stride)
        same = in_channels == out_channels
        self.residual1: nn.Module = (
            nn.Identity() if same else pointwise(in_channels, out_channels, groups=groups)
        )
        self.residual2: nn.Module | None
        if first:
            self.residual2 = None
        elif same and stride == 1:
            self.residual2 = nn.Identity()
        else:
            self.residual2 = pointwise(in_channels, out_channels, stride=stride, groups=groups)
        self.relu = nn.LeakyReLU(LEAKY)
        self.apply(_init_block)

    def forward(self, x: Tensor) -> Tensor:
        y = self.relu(self.gcn(x) + self.residual1(x))
        y = self.tcn(y)
        if self.residual2 is not None:
            y = y + self.residual2(x)
        return self.relu(y)


class DeGCN(SkeletonBackbone):
    """DeGCN as released: shared data BN, ``num_streams`` independent block stacks and classifiers."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        base_channels: int = 64,
        stage_blocks: tuple[int, ...] = (4, 3, 3),
        num_streams: int = 2,
        eta: int = 4,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        if not stage_blocks or min(stage_blocks) < 1 or num_streams < 1:
            raise ValueError(
                f"need >= 1 block per stage and >= 1 stream, got {list(stage_blocks)}, {num_streams}"
            )
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        adjacency = torch.from_numpy(spatial_graph(layout))

        self.data_bn = nn.BatchNorm1d(num_persons * in_channels * num_joints)
        bn_init(self.data_bn, 1)
        self.streams = nn.ModuleList(
            self._stream(in_channels, base_channels, stage_blocks, adjacency, eta) for _ in range(num_streams)
        )
        self.stream_dim = base_channels * 2 ** (len(stage_blocks) - 1)
        self.feature_dim = num_streams * self.stream_dim
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.ModuleList(nn.Linear(self.stream_dim, num_classes) for _ in range(num_streams))
        for fc in self.fc:
            nn.init.normal_(fc.weight, 0, math.sqrt(2.0 / num_classes))  # bias: PyTorch default, as upstream

    @staticmethod
    def _stream(
        in_channels: int, base_channels: int, stage_blocks: tuple[int, ...], adjacency: Tensor, eta: int
    ) -> nn.Sequential:
        blocks: list[nn.Module] = []
        c_in = in_channels
        for stage, n_blocks in enumerate(stage_blocks):
            c_out = base_channels * 2**stage
            for i in range(n_blocks):
                stride = 2 if stage > 0 and i == 0 else 1
                blocks.append(DeGCNBlock(c_in, c_out, adjacency, eta, stride, first=not blocks))
                c_in = c_out
        return nn.Sequential(*blocks)

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        if m != self.num_persons:
            raise ValueError(f"DeGCN was built for num_persons={self.num_persons}, got M={m}")
        x = person_data_bn(x, self.data_bn)
        y = torch.cat([stream(x) for stream in self.streams], dim=1)
        return y.reshape(n, m, *y.shape[1:])

    def stream_logits(self, features: Tensor) -> list[Tensor]:
        """One logit tensor per stream from the concatenated features (what the official forward returns)."""
        pooled = self.drop_out(self.pool_features(features)).split(self.stream_dim, dim=1)
        return [fc(p) for fc, p in zip(self.fc, pooled)]

    def forward_head(self, features: Tensor) -> Tensor:
        return torch.stack(self.stream_logits(features)).sum(dim=0)

    def forward_train(
        self, x: Tensor, y: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        per_stream = self.stream_logits(self.forward_features(x))
        losses = {
            f"ce_stream{i}": F.cross_entropy(logits, y, label_smoothing=label_smoothing)
            for i, logits in enumerate(per_stream)
        }
        return torch.stack(per_stream).sum(dim=0), losses


@register_model(tiny={"base_channels": 32, "stage_blocks": [1, 1]})
def degcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    num_streams: int = 2,
    eta: int = 4,
    drop_out: float = 0.0,
) -> DeGCN:
    """DeGCN (IEEE TIP 2024) as released: CTR-GC + DeTGC, two jointly trained streams."""
    return DeGCN(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else (4, 3, 3),
        num_streams=num_streams,
        eta=eta,
        drop_out=drop_out,
    )
