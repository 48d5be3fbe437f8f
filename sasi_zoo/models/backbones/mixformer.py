"""Skeleton-MixFormer: multivariate topology representation with spatial and temporal mix attention.

Paper: W. Xin, Q. Miao, Y. Liu, R. Liu, C. Pun, C. Shi, "Skeleton MixFormer: Multivariate Topology
Representation for Skeleton-based Action Recognition", ACM MM 2023.
Official code: https://github.com/ElricXin/Skeleton-MixFormer (``model/ske_mixf.py::Model``; no licence
file); this is an independent re-implementation from notes (``shared/research/baselines_b.md``
section 1), checked against the official files.

The network as the official code builds it: per-joint Linear(C -> 80) plus a ``randn`` positional
embedding, data BN over (M, V, 80), ten ``Ske_MixF`` blocks (80 x4, 160 x3, 320 x3; stride 2 at blocks 5
and 8; block 1 without residual, 1x1 conv + BN residual where the shape changes), the "Retrospect"
fusion (block-4 and block-7 outputs average-pooled in time, 1x1 conv to 320, BN, ReLU, added to the
block-10 output) and a mean-pool + linear head (~ N(0, sqrt(2 / classes)), no dropout).

* **Spatial MixFormer**: 1x1 conv to 3 subsets x C; per subset the channels form four groups, each
  giving a ``V x V`` softmax map from scalar-per-joint Q/K (means over half the group's channels and
  time, one shared Linear(V, V) + ReLU), mixed with softmax maps between neighbouring groups (a second
  shared Linear(V, V) on the raw pooled K_g, Q_{g+1}): ``S1/2 + M12/4``, ``S2/2 + M12/4 + M23/4``, ...;
  the aggregation map is ``0.5 * attention + (A + A_learn)`` with ``A_learn`` (3, 8, V, V) initialised
  to A and tiled so that channel c uses group ``c mod 8``, contracted as upstream,
  ``y[c, t, w] = sum_v x[c, t, v] map[c, v, w]``; then ECA-style channel reforming
  ``y + y * sigmoid(conv1d_3(pool(y)))``, BN, residual, ReLU. A is the 3-subset ``(I, In, Out)`` graph of
  the official ``graph/ntu_rgb_d.py`` (``graph.ntu25_mixformer_layout``): CTR-GCN's 24 NTU bones, but 23 of
  them pointing the other way, so In and Out are roughly CTR-GCN's swapped. On the same weights our
  network gives the official logits to 1.2e-5 with this graph and 3.9 off with CTR-GCN's (scale 18,
  random weights, ``benchmarks/mixformer_official_check.py``; 7.3 off with the official trained weights,
  issue 9). The graph is a checked buffer (``base.register_fixed_graph``): weights trained on another
  graph are refused at loading.
* **Temporal MixFormer**: five branches of C/5 channels: two dilated (1, 2) 5x1 convs, max-pool, the
  temporal transformer (per-frame mean / max of the two channel halves, one shared Linear(F, F) + ReLU,
  ``sigmoid(Q_t K_m)`` un-normalised, BN) and sequential holding (per-frame mean and max over (C, V),
  Conv 2 -> 1, sigmoid gate), each followed by BN.
* **Initialisation**: as the official model's final loop, every Conv2d is kaiming-normal (fan-out)
  with zero bias and every BatchNorm2d has gamma 1, beta 0 (this also overrides the spatial BN's 1e-6
  and the MS-TCN's N(1, 0.02) of the sub-modules); Linear / Conv1d layers keep PyTorch's defaults.

**Fixed length**: ``Linear(F, F)`` fixes the frames at every stage (64, 32, 16), so the model resamples
its input linearly to ``num_frames`` (64, the official window) inside ``forward_features`` and sets
``fixed_num_frames``; ``forward_features`` returns ``(N, M, 320, num_frames / 4, V)``.

Deviations:

* **Unused parameters dropped**: the official modules create tensors their forward never uses, per
  block an ``alpha`` (1), a ``Linear(50, 25)`` (1,275), ``Spa_Atten.bn`` (C/2) and ``Tem_Seq_h.bn``
  (2C/5): 14,344 parameters in all. Ours has 2,046,704 parameters with 60 classes, 3 channels, 25
  joints and one person (official 2,061,048 = ours + 14,344; 2,065,964 vs 2,080,308 with 120 classes).
* The InfoGCN input transform ``x <- (I - A_out^8) x`` is left out: with k = 8 hard-coded and the
  skeleton tree 7 deep, ``A_out^8 = 0`` and it is the identity (the notes checked it numerically).
* Device-agnostic (upstream hard-codes ``.cuda()`` and a CUDA ``A_final`` buffer); the (N, 3, C, V, V)
  aggregation map is never materialised: the attention part is applied per group and the learnable
  topology per ``c mod 8`` group, which is the same sum.
* The fixed graph ``A`` is a persistent buffer per block (upstream ``A_SE`` is a plain tensor outside the
  state dict), so official weights load with ``strict=False`` or after adding these keys;
  ``graph="ntu25"`` selects the official MixFormer edges, any other layout name its own edges.
* The joint count is a parameter (upstream hard-codes 25 in ``Linear(25, 25)`` and reshapes).
* ``base_channels``, ``stage_blocks`` and ``num_frames`` are options (official 80, ``[4, 3, 3]``, 64)
  for test-sized versions; ``num_persons`` defaults to 1 (BABEL; the NTU configs use 2).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._resample import resample_frames
from sasi_zoo.models.backbones._stages import check_graph, person_data_bn
from sasi_zoo.models.backbones.base import (
    SkeletonBackbone,
    bn_init,
    check_input,
    conv_init,
    register_fixed_graph,
)
from sasi_zoo.models.graph import get_layout, ntu25_mixformer_layout, spatial_graph
from sasi_zoo.models.registry import register_model


def _joint_attention(q: Tensor, k: Tensor, linear: nn.Linear) -> Tensor:
    """``softmax_w(ReLU(L q)_v * ReLU(L k)_w)``: ``(N, V), (N, V) -> (N, V, V)``."""
    return torch.einsum("nv,nw->nvw", torch.relu(linear(q)), torch.relu(linear(k))).softmax(dim=-1)


class SpatialMixFormer(nn.Module):
    """Spatial MixFormer: grouped joint attention with cross-group mixing plus a learnable topology."""

    def __init__(self, in_channels: int, out_channels: int, adjacency: Tensor, groups: int = 8) -> None:
        super().__init__()
        if out_channels % (2 * 4) or out_channels % groups:
            raise ValueError(
                f"Spatial MixFormer needs out_channels divisible by 8 and {groups}: {out_channels}"
            )
        k, v, _ = adjacency.shape
        self.num_subsets = k
        self.groups = groups
        self.out_channels = out_channels
        register_fixed_graph(self, "A", adjacency)
        self.A_learn = nn.Parameter(adjacency[:, None].repeat(1, groups, 1, 1))
        self.conv = nn.Conv2d(in_channels, out_channels * k, 1)
        self.att_linear = nn.Linear(v, v)  # upstream Spa_Atten.linear, shared by groups and subsets
        self.mix_linear = nn.Linear(v, v)  # upstream Spatial_MixFormer.linear, for the cross-group maps
        self.reform = nn.Conv1d(1, 1, 3, padding=1, bias=False)
        self.bn = nn.BatchNorm2d(out_channels)
        if in_channels != out_channels:
            self.down: nn.Module = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1), nn.BatchNorm2d(out_channels)
            )
        else:
            self.down = nn.Identity()

    def group_maps(self, m: Tensor) -> Tensor:
        """``(N, C, T, V)`` features of one subset -> ``(N, 4, V, V)`` mixed attention maps of its groups."""
        n, c, t, v = m.shape
        halves = m.reshape(n, 4, 2, c // 8, t, v).mean(dim=(3, 4))  # (N, group, half, V): Q, K per group
        q, k = halves[:, :, 0], halves[:, :, 1]
        self_maps = [_joint_attention(q[:, g], k[:, g], self.att_linear) for g in range(4)]
        mix = [_joint_attention(k[:, g], q[:, g + 1], self.mix_linear) for g in range(3)]
        maps = [
            self_maps[0] / 2 + mix[0] / 4,
            self_maps[1] / 2 + mix[0] / 4 + mix[1] / 4,
            self_maps[2] / 2 + mix[1] / 4 + mix[2] / 4,
            self_maps[3] / 2 + mix[2] / 4,
        ]
        return torch.stack(maps, dim=1)

    def forward(self, x: Tensor) -> Tensor:
        n, _, t, v = x.shape
        c = self.out_channels
        feats = self.conv(x).reshape(n, self.num_subsets, c, t, v)
        topology = self.A[:, None] + self.A_learn  # (K, groups, V, V); channel c uses group c mod groups
        y = 0
        for i in range(self.num_subsets):
            m = feats[:, i]
            att = self.group_maps(m)
            by_group = m.reshape(n, 4, c // 4, t, v)
            y_att = torch.einsum("ngctv,ngvw->ngctw", by_group, 0.5 * att).reshape(n, c, t, v)
            by_tile = m.reshape(n, c // self.groups, self.groups, t, v)
            y_top = torch.einsum("njrtv,rvw->njrtw", by_tile, topology[i]).reshape(n, c, t, v)
            y = y + y_att + y_top
        gate = self.reform(y.mean(dim=(2, 3))[:, None])  # (N, 1, C): conv along the channel axis
        y = y + y * torch.sigmoid(gate)[:, 0, :, None, None]
        return torch.relu(self.bn(y) + self.down(x))


class TemporalTransformer(nn.Module):
    """Branch 4: ``BN(sum_t z[c, t, v] sigmoid(Q_t K_m))`` with per-frame mean (Q) and max (K) descriptors
    of the two channel halves through one shared Linear(F, F) + ReLU."""

    def __init__(self, in_channels: int, out_channels: int, frames: int, stride: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1))
        self.linear = nn.Linear(frames, frames)
        self.bn = nn.BatchNorm2d(out_channels)
        self.frames = frames

    def forward(self, x: Tensor) -> Tensor:
        z = self.conv(x)
        if z.shape[2] != self.frames:
            raise ValueError(f"the temporal transformer was built for {self.frames} frames, got {z.shape[2]}")
        c = z.shape[1]
        q = torch.relu(self.linear(z[:, : c // 2].mean(dim=(1, 3))))
        k = torch.relu(self.linear(z[:, c // 2 :].amax(dim=(1, 3))))
        att = torch.sigmoid(torch.einsum("nt,nm->ntm", q, k))
        return self.bn(torch.einsum("nctv,ntm->ncmv", z, att))


class SequentialHolding(nn.Module):
    """Branch 5: a per-frame gate ``sigmoid(conv_{2->1}([mean_{C,V}, max_{C,V}]))`` on a strided 1x1 conv."""

    def __init__(self, in_channels: int, out_channels: int, stride: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1))
        self.combine = nn.Conv2d(2, 1, 1)

    def forward(self, x: Tensor) -> Tensor:
        z = self.conv(x)
        pooled = torch.stack([z.mean(dim=(1, 3)), z.amax(dim=(1, 3))], dim=1)[..., None]  # (N, 2, T, 1)
        return z * torch.sigmoid(self.combine(pooled))


class TemporalMixFormer(nn.Module):
    """Five concatenated branches of ``channels / 5``: dilated convs (1, 2), max-pool, temporal
    transformer, sequential holding; each ends in BN; no inner residual."""

    def __init__(self, channels: int, frames: int, stride: int = 1, kernel_size: int = 5) -> None:
        super().__init__()
        if channels % 5:
            raise ValueError(f"Temporal MixFormer needs channels divisible by 5, got {channels}")
        b = channels // 5

        def entry() -> list[nn.Module]:
            return [nn.Conv2d(channels, b, 1), nn.BatchNorm2d(b), nn.ReLU(inplace=True)]

        branches: list[nn.Module] = []
        for d in (1, 2):
            pad = (kernel_size + (kernel_size - 1) * (d - 1) - 1) // 2
            conv = nn.Conv2d(b, b, (kernel_size, 1), padding=(pad, 0), stride=(stride, 1), dilation=(d, 1))
            branches.append(nn.Sequential(*entry(), conv, nn.BatchNorm2d(b)))
        pool = nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0))
        branches.append(nn.Sequential(*entry(), pool, nn.BatchNorm2d(b)))
        branches.append(nn.Sequential(TemporalTransformer(channels, b, frames, stride), nn.BatchNorm2d(b)))
        branches.append(nn.Sequential(SequentialHolding(channels, b, stride), nn.BatchNorm2d(b)))
        self.branches = nn.ModuleList(branches)

    def forward(self, x: Tensor) -> Tensor:
        return torch.cat([branch(x) for branch in self.branches], dim=1)


class MixFormerBlock(nn.Module):
    """``ReLU(TemporalMixFormer(SpatialMixFormer(x)) + residual(x))`` (the official ``Ske_MixF``)."""

    def __init__(
        self, in_channels: int, out_channels: int, adjacency: Tensor, frames: int, stride: int, residual: bool
    ) -> None:
        super().__init__()
        self.spatial = SpatialMixFormer(in_channels, out_channels, adjacency)
        self.temporal = TemporalMixFormer(out_channels, frames, stride)
        self.residual: nn.Module | None
        if not residual:
            self.residual = None
        elif in_channels == out_channels and stride == 1:
            self.residual = nn.Identity()
        else:
            conv = nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1))
            self.residual = nn.Sequential(conv, nn.BatchNorm2d(out_channels))

    def forward(self, x: Tensor) -> Tensor:
        y = self.temporal(self.spatial(x))
        return torch.relu(y if self.residual is None else y + self.residual(x))


class SkeletonMixFormer(SkeletonBackbone):
    """Skeleton-MixFormer backbone at a fixed input length (resampled inside), with Retrospect fusion."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        base_channels: int = 80,
        stage_blocks: tuple[int, ...] | list[int] = (4, 3, 3),
        num_frames: int = 64,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = ntu25_mixformer_layout() if graph == "ntu25" else get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        if len(stage_blocks) != 3 or min(stage_blocks) < 1:
            raise ValueError(f"stage_blocks must give three stages of >= 1 block, got {list(stage_blocks)}")
        if num_frames % 4:
            raise ValueError(f"num_frames must be a multiple of 4 (two stride-2 stages), got {num_frames}")
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.fixed_num_frames = num_frames
        adjacency = torch.from_numpy(spatial_graph(layout))

        self.joint_embed = nn.Linear(in_channels, base_channels)
        self.pos_embed = nn.Parameter(torch.randn(1, num_joints, base_channels))
        self.data_bn = nn.BatchNorm1d(num_persons * base_channels * num_joints)
        stages: list[nn.Sequential] = []
        c_in = base_channels
        for stage, n_blocks in enumerate(stage_blocks):
            c_out, frames = base_channels * 2**stage, num_frames // 2**stage
            blocks = []
            for i in range(n_blocks):
                stride = 2 if stage > 0 and i == 0 else 1
                first = stage == 0 and i == 0
                blocks.append(MixFormerBlock(c_in, c_out, adjacency, frames, stride, residual=not first))
                c_in = c_out
            stages.append(nn.Sequential(*blocks))
        self.stages = nn.ModuleList(stages)
        self.retrospect = nn.ModuleList(
            nn.Sequential(nn.AvgPool2d((pool, 1)), nn.Conv2d(width, c_in, 1), nn.BatchNorm2d(c_in), nn.ReLU())
            for pool, width in ((4, base_channels), (2, 2 * base_channels))
        )
        self.feature_dim = c_in
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(c_in, num_classes)
        for module in self.modules():  # the official model's final initialisation loop
            if isinstance(module, nn.Conv2d):
                conv_init(module)
            elif isinstance(module, nn.BatchNorm2d):
                bn_init(module, 1)
        bn_init(self.data_bn, 1)
        nn.init.normal_(self.fc.weight, 0, math.sqrt(2.0 / num_classes))

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        if m != self.num_persons:
            raise ValueError(f"Skeleton-MixFormer was built for num_persons={self.num_persons}, got M={m}")
        x = resample_frames(x, self.fixed_num_frames)
        h = self.joint_embed(x.permute(0, 4, 2, 3, 1)) + self.pos_embed  # (N, M, T, V, D)
        h = person_data_bn(h.permute(0, 4, 2, 3, 1), self.data_bn)  # (N*M, D, T, V)
        first = self.stages[0](h)
        second = self.stages[1](first)
        h = self.stages[2](second) + self.retrospect[0](first) + self.retrospect[1](second)
        return h.reshape(n, m, *h.shape[1:])


@register_model(tiny={"base_channels": 40, "stage_blocks": [1, 1, 1], "num_frames": 16})
def mixformer(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 80,
    stage_blocks: list[int] | None = None,
    num_frames: int = 64,
    drop_out: float = 0.0,
) -> SkeletonMixFormer:
    """Skeleton-MixFormer (ACM MM 2023), official ten-block layout, input resampled to ``num_frames``."""
    return SkeletonMixFormer(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else (4, 3, 3),
        num_frames=num_frames,
        drop_out=drop_out,
    )
