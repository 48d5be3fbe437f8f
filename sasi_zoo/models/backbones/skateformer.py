"""SkateFormer: skeletal-temporal transformer with partition-specific attention.

Paper: J. Do, M. Kim, "SkateFormer: Skeletal-Temporal Transformer for Human Action Recognition",
ECCV 2024. Official code: https://github.com/KAIST-VICLab/SkateFormer (``model/SkateFormer.py::
SkateFormer_``, MIT with a research-only note in the README); this is an independent re-implementation
from notes (``shared/research/baselines_b.md`` section 3), checked against the official file.

The network as the official code builds it (``SkateFormer_`` with the NTU config): stem of three 1x1
convs (C -> 2C -> 3C -> 96, GELU), the Skate-Embedding ``E[c, t, p] = TE(index_t)[t, c] * J[c, p]`` with
a sinusoidal ``index_t`` encoding and a learnable ``(96, P)`` joint-person table, four stages of depth 2
(96, 192, 192, 192 channels; a (7x1, stride 2) conv + BN starts stages 2-4), and a mean-pool + linear
head. Each block: LN, Linear(C -> 2C) split into G-Conv (one learnable ``P x P`` map per chunk of
channels, ``num_heads / 4`` chunks), a grouped 7x1 T-Conv, and four Skate-MSA partition types
(neighbouring / distant joints x local / global motion, partition sizes ``[8, 8], [8, 12], [8, 8],
[8, 12]``, ``num_heads / 8`` heads each, q scaled by ``heads^-0.5`` as upstream, relative
bias tables, attention dropout 0.5), Linear(C -> C), drop path (0 -> 0.2), then an LN + MLP(4C).
PyTorch default initialisation except ``trunc_normal(0.02)`` on G-Conv, the joint-person table and the
bias tables, as upstream. 3,503,187 parameters with 60 classes, 3 channels, one person (3,514,767 with
120), exactly the official count. Trained with label smoothing 0.1 (the recipe's ``label_smoothing``).

Input transform (the official feeder's, moved into the model): joint 21 (spine shoulder) is dropped and
the other 24 NTU joints are reordered into six 4-joint parts (right arm, left arm, right leg, left leg,
h-torso, w-torso: 1-based ``[7, 8, 22, 23], [11, 12, 24, 25], [13, 14, 15, 16], [17, 18, 19, 20],
[5, 9, 6, 10], [2, 3, 1, 4]``); persons are folded into the point axis, ``p = m * 24 + v``, so
``forward_features`` returns ``(N, M, D, T', 24)``: 24 joints, not 25.

Frame count: every stage's T must be a multiple of the temporal partition sizes, so T must be a multiple
of ``2**(stages - 1) * lcm(N, M)`` = 64 (the official feeder samples exactly 64 frames). The input is
linearly resampled inside the model to ``num_frames`` when given (64 reproduces the official setting),
otherwise to the nearest multiple of 64 at or above T (T = 500 -> 512).

Reproduced upstream quirk: the relative bias of the neighbouring-joint types 1 and 3 is meant to
depend on the frame offset inside a window, but the official expansion tiles the table, so it depends on
``(r1 mod 8) - (r2 mod 8)`` of the time-major token indices, i.e. on the joint offset (see
``PartitionAttention``). It is kept: it is what the official weights and numbers were trained with.

Deviations:

* ``index_t``: upstream the feeder passes each sampled frame's normalised position in the original clip,
  ``2 t_orig / valid_len - 1``. The zoo's batches are already uniformly resampled, so here frame ``t`` of
  the model's ``T`` frames gets ``2 t / T - 1`` (the same value for a whole-clip uniform sampling).
* The official feeder's augmentations (Skeleton-AdaIN, part flips, joint drops, ...) are data-side and
  not part of this model; the zoo's DataModule applies its own random rotation.
* ``depths``, ``channels``, ``embed_dim``, ``num_heads`` and the partition sizes are options (official
  defaults) so that test-sized versions exist; ``num_persons`` defaults to 1 (BABEL; NTU uses 2 and
  has 3,616,083 parameters); ``drop_out`` is the official ``head_drop`` (0).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._resample import resample_frames
from sasi_zoo.models.backbones.base import SkeletonBackbone, check_input
from sasi_zoo.models.registry import register_model

# The official NTU part order (0-based), joint 21 (spine shoulder, index 20) left out.
NTU25_SKATE_ORDER: tuple[int, ...] = tuple(
    j - 1
    for part in (
        (7, 8, 22, 23),
        (11, 12, 24, 25),
        (13, 14, 15, 16),
        (17, 18, 19, 20),
        (5, 9, 6, 10),
        (2, 3, 1, 4),
    )
    for j in part
)
JOINT_ORDERS: dict[str, tuple[int, ...]] = {"ntu25": NTU25_SKATE_ORDER}

# Partition types: (temporal axis strided?, point axis strided?) = (global motion?, distant joints?)
PARTITION_TYPES: tuple[tuple[bool, bool], ...] = ((False, False), (False, True), (True, False), (True, True))


def partition(x: Tensor, size: tuple[int, int], t_strided: bool, p_strided: bool) -> Tensor:
    """``(B, C, T, P) -> (B * windows, size_t * size_p, C)``, tokens time-major inside a window.

    Unstrided axes take ``size`` consecutive positions per window (``t = a * size + i``); strided axes take
    ``size`` positions spaced ``T / size`` apart (``t = i * (T / size) + a``), window fixed by ``a``.
    """
    b, c, t, p = x.shape
    st, sp = size
    t_shape = (st, t // st) if t_strided else (t // st, st)
    p_shape = (sp, p // sp) if p_strided else (p // sp, sp)
    x = x.reshape(b, c, *t_shape, *p_shape)
    t_win, t_tok = (3, 2) if t_strided else (2, 3)
    p_win, p_tok = (5, 4) if p_strided else (4, 5)
    return x.permute(0, t_win, p_win, t_tok, p_tok, 1).reshape(-1, st * sp, c)


def reverse_partition(
    windows: Tensor, shape: tuple[int, int, int, int], size: tuple[int, int], t_strided: bool, p_strided: bool
) -> Tensor:
    """The inverse of ``partition``: ``(B * windows, size_t * size_p, C) -> (B, C, T, P)``."""
    b, c, t, p = shape
    st, sp = size
    x = windows.reshape(b, t // st, p // sp, st, sp, c)  # (b, t_win, p_win, t_tok, p_tok, c)
    t_win, t_tok = (3, 2) if t_strided else (2, 3)
    p_win, p_tok = (5, 4) if p_strided else (4, 5)
    order = [0, t_win, p_win, t_tok, p_tok, 1]
    inverse = [order.index(d) for d in range(6)]
    t_shape = (st, t // st) if t_strided else (t // st, st)
    p_shape = (sp, p // sp) if p_strided else (p // sp, sp)
    return x.permute(*inverse).reshape(b, c, *t_shape, *p_shape).reshape(b, c, t, p)


class PartitionAttention(nn.Module):
    """Multi-head self-attention inside the windows of one partition type, with a learnable relative
    bias; the input already holds ``[q, k, v]`` (no projection of its own).

    Tokens are ``r = i * size_p + j`` (frame i, point j of the window). Distant-joint types (2, 4) look
    up ``table[i1 - i2 + N - 1, j1, j2]``. Neighbouring-joint types (1, 3) reproduce the official
    expansion of their ``(2N - 1, heads)`` table, ``repeat`` with one size too many, which tiles instead
    of interleaving: the bias is ``table[(r1 mod N) - (r2 mod N) + N - 1]``; with the official
    ``N = L = 8`` that is the offset of the points ``j1 - j2`` inside the window, not of the frames.
    """

    def __init__(
        self, channels: int, num_heads: int, size: tuple[int, int], distant_joints: bool, attn_drop: float
    ) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.scale = num_heads**-0.5  # upstream scales by the head count, not the head width
        st, sp = size
        table_shape = (2 * st - 1, sp, sp, num_heads) if distant_joints else (2 * st - 1, num_heads)
        self.bias_table = nn.Parameter(torch.zeros(table_shape))
        nn.init.trunc_normal_(self.bias_table, std=0.02)
        tokens = torch.arange(st * sp)
        if distant_joints:
            i, j = tokens // sp, tokens % sp
            n = st * sp
            index = (i[:, None] - i[None, :] + st - 1, j[:, None].expand(n, n), j[None, :].expand(n, n))
        else:
            r = tokens % st
            index = (r[:, None] - r[None, :] + st - 1,)
        self.register_buffer("bias_index", torch.stack(index), persistent=False)
        self.attn_drop = nn.Dropout(attn_drop)

    def relative_bias(self) -> Tensor:
        """``(heads, n, n)``: the bias of every (query token, key token) pair of a window."""
        return self.bias_table[tuple(self.bias_index)].permute(2, 0, 1)

    def forward(self, tokens: Tensor) -> Tensor:
        b, n, _ = tokens.shape
        q, k, v = tokens.reshape(b, n, 3, self.num_heads, -1).permute(2, 0, 3, 1, 4)
        attn = (q * self.scale) @ k.transpose(-2, -1) + self.relative_bias()
        attn = self.attn_drop(attn.softmax(dim=-1))
        return (attn @ v).transpose(1, 2).reshape(b, n, -1)


class DropPath(nn.Module):
    """Stochastic depth: zero a sample's residual branch with probability ``p``, rescale the rest."""

    def __init__(self, p: float) -> None:
        super().__init__()
        self.p = p

    def forward(self, x: Tensor) -> Tensor:
        if not self.training or self.p == 0.0:
            return x
        keep = 1.0 - self.p
        mask = x.new_empty((x.shape[0],) + (1,) * (x.dim() - 1)).bernoulli_(keep)
        return x * mask / keep


class SkateFormerBlock(nn.Module):
    """G-Conv + T-Conv + four partition attentions on one Linear(C -> 2C) mapping, then an MLP."""

    def __init__(
        self,
        channels: int,
        num_points: int,
        num_heads: int,
        partition_sizes: list[tuple[int, int]],
        kernel_size: int = 7,
        attn_drop: float = 0.5,
        drop_path: float = 0.0,
        mlp_ratio: float = 4.0,
    ) -> None:
        super().__init__()
        if channels % 8 or num_heads % 8 or (channels // 4) % (num_heads // 4):
            raise ValueError(
                f"SkateFormer needs channels and heads divisible by 8, got {channels}, {num_heads}"
            )
        self.channels = channels
        self.partition_sizes = partition_sizes
        self.norm1 = nn.LayerNorm(channels)
        self.mapping = nn.Linear(channels, 2 * channels)
        self.gconv = nn.Parameter(torch.zeros(num_heads // 4, num_points, num_points))
        nn.init.trunc_normal_(self.gconv, std=0.02)
        c4 = channels // 4
        self.tconv = nn.Conv2d(
            c4, c4, (kernel_size, 1), padding=((kernel_size - 1) // 2, 0), groups=num_heads // 4
        )
        self.attention = nn.ModuleList(
            PartitionAttention(channels // 8, num_heads // 8, tuple(size), p_strided, attn_drop)
            for size, (_, p_strided) in zip(partition_sizes, PARTITION_TYPES)
        )
        self.proj = nn.Linear(channels, channels)
        self.drop_path = DropPath(drop_path)
        self.norm2 = nn.LayerNorm(channels)
        hidden = int(mlp_ratio * channels)
        self.mlp = nn.Sequential(nn.Linear(channels, hidden), nn.GELU(), nn.Linear(hidden, channels))

    def forward(self, x: Tensor) -> Tensor:
        b, c, t, p = x.shape
        skip = x.permute(0, 2, 3, 1)  # (B, T, P, C)
        f = self.mapping(self.norm1(skip)).permute(0, 3, 1, 2)  # (B, 2C, T, P)
        g_in, t_in, f_attn = f.split([c // 4, c // 4, 3 * c // 2], dim=1)
        groups = self.gconv.shape[0]
        g = torch.einsum("bgctu,gvu->bgctv", g_in.reshape(b, groups, -1, t, p), self.gconv).reshape(
            b, -1, t, p
        )
        outputs = [g, self.tconv(t_in)]
        for chunk, attn, size, (ts, ps) in zip(
            f_attn.chunk(4, dim=1), self.attention, self.partition_sizes, PARTITION_TYPES
        ):
            tokens = attn(partition(chunk, size, ts, ps))
            outputs.append(reverse_partition(tokens, (b, c // 8, t, p), size, ts, ps))
        y = skip + self.drop_path(self.proj(torch.cat(outputs, dim=1).permute(0, 2, 3, 1)))
        y = y + self.drop_path(self.mlp(self.norm2(y)))
        return y.permute(0, 3, 1, 2)


class SkateFormer(SkeletonBackbone):
    """SkateFormer backbone: stem, Skate-Embedding, stages of SkateFormer blocks, mean-pool head."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        depths: tuple[int, ...] = (2, 2, 2, 2),
        channels: tuple[int, ...] = (96, 192, 192, 192),
        embed_dim: int = 96,
        num_heads: int = 32,
        partition_sizes: tuple[tuple[int, int], ...] = ((8, 8), (8, 12), (8, 8), (8, 12)),
        kernel_size: int = 7,
        mlp_ratio: float = 4.0,
        attn_drop: float = 0.5,
        drop_path: float = 0.2,
        num_frames: int | None = None,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        if graph not in JOINT_ORDERS:
            raise ValueError(f"SkateFormer has a part order for {sorted(JOINT_ORDERS)} only, not {graph!r}")
        if num_joints != 25:
            raise ValueError(f"SkateFormer's {graph} part order needs num_joints=25, got {num_joints}")
        if len(depths) != len(channels) or len(partition_sizes) != 4:
            raise ValueError("give one channel width per stage and four partition sizes")
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.register_buffer("joint_order", torch.tensor(JOINT_ORDERS[graph]), persistent=False)
        num_points = len(JOINT_ORDERS[graph]) * num_persons
        sizes = [tuple(s) for s in partition_sizes]
        for _, sp in sizes:
            if num_points % sp:
                raise ValueError(f"partition size {sp} does not divide the {num_points} points")
        self.frame_multiple = 2 ** (len(depths) - 1) * math.lcm(*(st for st, _ in sizes))
        if num_frames is not None and num_frames % self.frame_multiple:
            raise ValueError(f"num_frames={num_frames} must be a multiple of {self.frame_multiple}")
        self.num_frames = num_frames
        self.fixed_num_frames = num_frames

        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, 2 * in_channels, 1),
            nn.GELU(),
            nn.Conv2d(2 * in_channels, 3 * in_channels, 1),
            nn.GELU(),
            nn.Conv2d(3 * in_channels, embed_dim, 1),
        )
        self.joint_person_embedding = nn.Parameter(torch.zeros(embed_dim, num_points))
        nn.init.trunc_normal_(self.joint_person_embedding, std=0.02)
        rates = torch.linspace(0.0, drop_path, sum(depths)).tolist()
        layers: list[nn.Module] = []
        c_in = embed_dim
        for stage, (depth, c_out) in enumerate(zip(depths, channels)):
            for i in range(depth):
                if stage > 0 and i == 0:
                    conv = nn.Conv2d(
                        c_in, c_out, (kernel_size, 1), stride=(2, 1), padding=((kernel_size - 1) // 2, 0)
                    )
                    layers.append(nn.Sequential(conv, nn.BatchNorm2d(c_out)))
                block = SkateFormerBlock(
                    c_out, num_points, num_heads, sizes, kernel_size, attn_drop, rates.pop(0), mlp_ratio
                )
                layers.append(block)
                c_in = c_out
        self.layers = nn.Sequential(*layers)
        self.feature_dim = c_in
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(c_in, num_classes)

    def target_frames(self, t: int) -> int:
        """The frame count the input is resampled to: ``num_frames``, else the next multiple at or above T."""
        return self.num_frames or -(-t // self.frame_multiple) * self.frame_multiple

    def temporal_encoding(self, t: int, device: torch.device) -> Tensor:
        """``(T, C)`` sinusoid of ``index_t = 2 t / T - 1``: sin on even channels, cos on odd."""
        c = self.joint_person_embedding.shape[0]
        index_t = 2.0 * torch.arange(t, device=device, dtype=torch.float32) / t - 1.0
        freq = torch.exp(torch.arange(0, c, 2, device=device, dtype=torch.float32) * -(math.log(10000.0) / c))
        te = torch.zeros(t, c, device=device)
        te[:, 0::2] = torch.sin(index_t[:, None] * freq)
        te[:, 1::2] = torch.cos(index_t[:, None] * freq)
        return te

    def to_points(self, x: Tensor) -> Tensor:
        """``(N, C, T, 25, M) -> (N, C, T, M * 24)``: part-ordered joints, persons folded, p = m*24 + v."""
        x = x.index_select(3, self.joint_order)
        n, c, t, v, m = x.shape
        return x.permute(0, 1, 2, 4, 3).reshape(n, c, t, m * v)

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, _, t, _, m = x.shape
        if m != self.num_persons:
            raise ValueError(f"SkateFormer was built for num_persons={self.num_persons}, got M={m}")
        x = resample_frames(x, self.target_frames(t))
        h = self.stem(self.to_points(x))
        te = self.temporal_encoding(h.shape[2], h.device)
        h = h + torch.einsum("tc,cp->ctp", te, self.joint_person_embedding)
        h = self.layers(h)
        d, t_out = h.shape[1], h.shape[2]
        return h.reshape(n, d, t_out, m, -1).permute(0, 3, 1, 2, 4)


@register_model(
    tiny={
        "depths": [1, 1],
        "channels": [16, 16],
        "embed_dim": 16,
        "num_heads": 8,
        "partition_sizes": [[2, 8], [2, 12], [2, 8], [2, 12]],
        "mlp_ratio": 1.0,
    }
)
def skateformer(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    depths: list[int] | None = None,
    channels: list[int] | None = None,
    embed_dim: int = 96,
    num_heads: int = 32,
    partition_sizes: list[list[int]] | None = None,
    kernel_size: int = 7,
    mlp_ratio: float = 4.0,
    attn_drop: float = 0.5,
    drop_path: float = 0.2,
    num_frames: int | None = None,
    drop_out: float = 0.0,
) -> SkateFormer:
    """SkateFormer (ECCV 2024), the official ``SkateFormer_`` NTU configuration unless overridden."""
    return SkateFormer(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        depths=tuple(depths) if depths is not None else (2, 2, 2, 2),
        channels=tuple(channels) if channels is not None else (96, 192, 192, 192),
        embed_dim=embed_dim,
        num_heads=num_heads,
        partition_sizes=(
            tuple(tuple(s) for s in partition_sizes)
            if partition_sizes
            else ((8, 8), (8, 12), (8, 8), (8, 12))
        ),
        kernel_size=kernel_size,
        mlp_ratio=mlp_ratio,
        attn_drop=attn_drop,
        drop_path=drop_path,
        num_frames=num_frames,
        drop_out=drop_out,
    )
