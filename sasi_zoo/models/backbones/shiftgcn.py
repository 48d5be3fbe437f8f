"""Shift-GCN (one stream), with the CUDA temporal shift re-written in pure PyTorch.

Paper: K. Cheng, Y. Zhang, X. He, W. Chen, J. Cheng, H. Lu, "Skeleton-Based Action Recognition with Shift
Graph Convolutional Network", CVPR 2020.
Official code: https://github.com/kchengiva/Shift-GCN (``model/shift_gcn.py::Model`` and the CUDA op
``model/Temporal_shift/cuda``; CC BY-NC 4.0); this is an independent re-implementation from the notes in
``shared/research/baselines_a.md`` section 3.

Faithful to the released network (non-local spatial shift with adaptive mask + adaptive temporal shift):

* data BN over ``M*V*C`` channels, persons folded into the batch; ten blocks
  ``ReLU(ShiftTCN(ShiftGCN(x)) + residual(x))`` (residual none / identity / strided 1x1 conv + BN);
* ``ShiftGCN`` per frame on ``X (V x C_in)``: shift-in ``X'[v, c] = X[(v + c) mod V, c]``, adaptive mask
  ``X' * (tanh(M) + 1)`` (``M`` init 0), point-wise linear ``W`` ~ N(0, sqrt(1 / C_out)) with zero bias,
  shift-out ``Y'[v, c] = Y[(v - c) mod V, c]``, ``BatchNorm1d(V * C_out)``, plus ``down(x)``, ReLU; the
  skeleton graph is not used (as upstream); the shift index tables are buffers, not parameters;
* ``ShiftTCN``: ``BN -> temporal shift -> 1x1 conv -> ReLU -> temporal shift (stride) -> BN``; every
  temporal shift moves channel ``c`` by a learnable fractional offset ``s_c`` (init U(-1, 1), +0.5 when the
  stride is 2) with linear interpolation and zeros outside the clip:
  ``out[c, h] = (1 - d_c) x[c, h*stride + f_c] + d_c x[c, h*stride + f_c + 1]``, ``f = floor(s)``,
  ``d = s - f``; exact input gradient (autograd), and the CUDA op's **constrained position gradient**:
  ``grad s_c <- 0.01 sign(g_c)`` (``1e-4`` where ``g_c == 0``);
* head: mean over (T', V'), mean over persons, ``Linear(256, classes)`` (weight ~ N(0, sqrt(2 / classes)),
  default bias); initialisation otherwise as upstream (kaiming fan-out convs, BN (1, 0)).

Deliberate deviations:

* **690,141 parameters** with 60 classes and one person (705,561 with 120) instead of the official 692,957
  (708,377): the CUDA ``Shift`` modules also own a joint-axis offset ``xpos`` (init U(-1e-8, 1e-8)) whose
  gradient the kernel forces to 0; it never learns and its bilinear joint shift is the identity in float32,
  so these 2,816 dead parameters (one per channel of the 20 shift modules) are left out (-0.41%);
* the frame count after a strided shift is ``ceil(T / 2)`` (the CUDA op floors), so odd ``T`` matches the
  strided 1x1 residual instead of failing; even ``T`` (300, 500, 64, ...) is unchanged;
* ``V`` comes from ``num_joints`` (25 hard-coded upstream); no hard-coded CUDA device; ``np.int`` gone;
* the constrained position gradient is ``0.01 sign(g)`` per backward pass. Upstream ran
  ``nn.DataParallel`` on 4 GPUs, whose summed replica gradients may reach 4 x 0.01; under AMP with a
  ``GradScaler`` our constant is divided by the loss scale (use bf16 autocast or fp32);
* ``base_channels`` / ``stage_blocks`` options (official 64 and ten blocks) give test-sized versions;
  ``drop_out`` adds a head dropout before the classifier (0 = the official head);
* ``forward_features`` returns the last block's map ``(N, M, D, T', V')``.

Optimiser note (see ``recipes/shiftgcn.yaml``): upstream hard-codes weight decay per parameter: 1e-3 on
the point-wise linear weights (``Linear_weight``), 0 on the masks (``Feature_Mask``), 1e-4 elsewhere.
``weight_decay_groups()`` returns these groups for a task that supports them.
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
    conv_bn,
    residual_branch,
)
from sasi_zoo.models.registry import register_model


class _ConstrainedShiftGrad(torch.autograd.Function):
    """Identity forward; backward replaces the shift gradient as the CUDA kernel does:
    ``0.01 * sign(g)``, and ``1e-4`` where ``g`` is exactly 0."""

    @staticmethod
    def forward(ctx: torch.autograd.function.FunctionCtx, shift: Tensor) -> Tensor:
        return shift.clone()

    @staticmethod
    def backward(ctx: torch.autograd.function.FunctionCtx, grad: Tensor) -> Tensor:
        return torch.where(grad != 0, 0.01 * torch.sign(grad), torch.full_like(grad, 1e-4))


def temporal_shift(x: Tensor, shift: Tensor, stride: int = 1) -> Tensor:
    """Per-channel fractional shift along T with linear interpolation and zero padding.

    ``x``: ``(N, C, T, V)``, ``shift``: ``(C,)``. Output ``(N, C, ceil(T / stride), V)`` with
    ``out[:, c, h] = (1 - d_c) x[:, c, h*stride + f_c] + d_c x[:, c, h*stride + f_c + 1]``, where
    ``f = floor(shift)``, ``d = shift - f`` and frames outside ``[0, T)`` read as 0.
    """
    n, c, t, v = x.shape
    floor = torch.floor(shift).detach()
    frac = shift - floor  # gradient w.r.t. the shift flows through the interpolation weight
    t_out = -(-t // stride)
    base = torch.arange(t_out, device=x.device)[None] * stride + floor.long()[:, None]  # (C, T_out)
    out = x.new_zeros(n, c, t_out, v)
    for offset, weight in ((0, 1 - frac), (1, frac)):
        src = base + offset
        valid = ((src >= 0) & (src < t)).to(x.dtype)
        index = src.clamp(0, t - 1)[None, :, :, None].expand(n, c, t_out, v)
        out = out + torch.gather(x, 2, index) * (weight[:, None] * valid)[None, :, :, None]
    return out


class TemporalShift(nn.Module):
    """One adaptive temporal shift (the CUDA ``Shift`` module without its dead joint-axis offset)."""

    def __init__(self, channels: int, stride: int = 1, init_scale: float = 1.0) -> None:
        super().__init__()
        self.stride = stride
        self.ypos = nn.Parameter(torch.empty(channels).uniform_(-init_scale, init_scale))

    def forward(self, x: Tensor) -> Tensor:
        shift = _ConstrainedShiftGrad.apply(self.ypos)
        if self.stride != 1:
            shift = shift + 0.5
        return temporal_shift(x, shift, self.stride)


def shift_index(num_joints: int, channels: int, direction: int) -> Tensor:
    """Gather index on the flattened ``(v, c)`` axis: output ``(v, c)`` reads input
    ``((v + direction * c) mod V, c)``."""
    v = torch.arange(num_joints)[:, None]
    c = torch.arange(channels)[None, :]
    return (((v + direction * c) % num_joints) * channels + c).reshape(-1)


class ShiftGCN(nn.Module):
    """Non-local spatial shift graph convolution with an adaptive mask."""

    def __init__(self, in_channels: int, out_channels: int, num_joints: int) -> None:
        super().__init__()
        self.out_channels = out_channels
        self.Linear_weight = nn.Parameter(torch.empty(in_channels, out_channels))
        nn.init.normal_(self.Linear_weight, 0, math.sqrt(1.0 / out_channels))
        self.Linear_bias = nn.Parameter(torch.zeros(out_channels))
        self.Feature_Mask = nn.Parameter(torch.zeros(num_joints, in_channels))
        self.bn = nn.BatchNorm1d(num_joints * out_channels)
        self.register_buffer("shift_in", shift_index(num_joints, in_channels, +1), persistent=False)
        self.register_buffer("shift_out", shift_index(num_joints, out_channels, -1), persistent=False)
        self.down: nn.Module = (
            conv_bn(in_channels, out_channels) if in_channels != out_channels else nn.Identity()
        )
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x0: Tensor) -> Tensor:
        n, c, t, v = x0.shape
        x = x0.permute(0, 2, 3, 1).reshape(n * t, v * c)
        x = x.index_select(1, self.shift_in).reshape(n * t, v, c)
        x = x * (torch.tanh(self.Feature_Mask) + 1)
        x = x @ self.Linear_weight + self.Linear_bias  # (N*T, V, C_out)
        x = x.reshape(n * t, v * self.out_channels).index_select(1, self.shift_out)
        x = self.bn(x).reshape(n, t, v, self.out_channels).permute(0, 3, 1, 2)
        return self.relu(x + self.down(x0))


class ShiftTCN(nn.Module):
    """``BN -> shift -> 1x1 conv -> ReLU -> shift(stride) -> BN``: temporal mixing by shifts only."""

    def __init__(self, channels: int, stride: int = 1) -> None:
        super().__init__()
        self.bn = nn.BatchNorm2d(channels)
        self.shift_in = TemporalShift(channels, stride=1)
        self.temporal_linear = nn.Conv2d(channels, channels, 1)
        nn.init.kaiming_normal_(self.temporal_linear.weight, mode="fan_out")
        self.relu = nn.ReLU(inplace=True)
        self.shift_out = TemporalShift(channels, stride=stride)
        self.bn2 = nn.BatchNorm2d(channels)
        bn_init(self.bn2, 1)

    def forward(self, x: Tensor) -> Tensor:
        x = self.relu(self.temporal_linear(self.shift_in(self.bn(x))))
        return self.bn2(self.shift_out(x))


class ShiftBlock(GCNTCNBlock):
    """``ReLU(ShiftTCN(ShiftGCN(x)) + residual(x))``."""

    def __init__(
        self, in_channels: int, out_channels: int, num_joints: int, stride: int, residual: bool
    ) -> None:
        super().__init__(
            ShiftGCN(in_channels, out_channels, num_joints),
            ShiftTCN(out_channels, stride=stride),
            residual_branch(in_channels, out_channels, stride, residual),
        )


class ShiftGCNNet(StagedBackbone):
    """Shift-GCN backbone: data BN over (M, V, C), ten shift blocks, mean-pool head."""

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
        super().__init__(
            lambda s: ShiftBlock(s.in_channels, s.out_channels, num_joints, s.stride, s.residual),
            num_classes,
            in_channels,
            num_joints,
            num_persons,
            graph,
            base_channels,
            stage_blocks,
            drop_out,
        )

    def weight_decay_groups(self, weight_decay: float = 1e-4) -> list[dict]:
        """Upstream's hard-coded decay: 1e-3 on ``Linear_weight``, 0 on ``Feature_Mask``, else
        ``weight_decay`` (1e-4 upstream; biases, BN and shift offsets included)."""
        groups: dict[float, list[nn.Parameter]] = {}
        for name, p in self.named_parameters():
            leaf = name.rsplit(".", 1)[-1]
            wd = 1e-3 if leaf == "Linear_weight" else 0.0 if leaf == "Feature_Mask" else weight_decay
            groups.setdefault(wd, []).append(p)
        return [{"params": ps, "weight_decay": wd} for wd, ps in groups.items()]


@register_model(tiny={"base_channels": 8, "stage_blocks": [1, 1, 1]})
def shiftgcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    drop_out: float = 0.0,
) -> ShiftGCNNet:
    """Shift-GCN (CVPR 2020), one stream, pure-PyTorch temporal shift."""
    return ShiftGCNNet(
        num_classes=num_classes, in_channels=in_channels, num_joints=num_joints, num_persons=num_persons,
        graph=graph, base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else OFFICIAL_STAGE_BLOCKS,
        drop_out=drop_out,
    )  # fmt: skip
