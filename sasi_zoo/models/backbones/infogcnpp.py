"""InfoGCN++: causal skeleton encoder with latent future prediction (the released ``SODE`` model).

Paper: S. Chi, H.-g. Chi, Q. Huang, K. Ramani, "InfoGCN++: Learning Representation by Predicting the
Future for Online Skeleton-Based Action Recognition", IEEE TPAMI 47(1), 2024 (arXiv 2310.10547).
Official code: https://github.com/stnoah1/infogcn2 (``model/sode.py::SODE``, ``model/modules.py``,
``loss.py``, ``main.py``; no licence file); this is an independent re-implementation from the notes in
``shared/research/baselines_a.md`` section 6, checked against the released code.

The network, as released (NTU defaults: C = 64, depth 4, N_f = ``n_step`` = 3, T = 64):

1. joint embedding ``Linear(in_channels -> C)`` plus a learnable joint embedding (randn);
2. causal temporal Transformer over each joint's sequence (sinusoidal time encoding; ``depth`` pre-norm
   layers; 4 heads of C / 4; FF ``C -> 2C -> C`` with GELU): the q/k/v projection is an SA-GC graph
   convolution per frame (3 graph heads on the learnable topology initialised to
   ``A_norm = D^-1/2 (A + 2I) D^-1/2``, times an LN + linear self-attention over joints; BN gamma 1e-6,
   ``down`` conv + BN, final ReLU); attention is masked to frames <= t; every ``Linear`` / ``LayerNorm``
   of the encoder re-initialised to N(0, 0.02) / (1, 0);
3. latent extrapolation: each frame's latent ``z_0[t]`` is the initial state of an ODE solved with one
   Euler step per unit time, ``z_{k+1} = z_k + f(k, z_k)``, ``k = 0 .. N_f - 1``; ``f`` adds the sinusoidal
   encoding of index ``t + k``, then ``A_norm`` -> 1x1 conv -> LeakyReLU, twice, then a 1x1 projection;
   ``z_hat_n[t]`` predicts the latent n steps after t;
4. reconstruction decoder (training only): two GCNs (learnable topology, no attention) and a 1x1 conv to 3
   coordinates, applied to the *shifted* predictions ``z_hat_n[t - n]`` (zero for t < n);
5. classification decoder: two GCNs on ``[z_0, z_hat_1 .. z_hat_N_f]`` (unshifted) ``-> (N_f + 1) C / 2``
   channels, mean over persons and joints, a 1x1 ``Conv1d`` -> per-frame logits ``(N, classes, T)``.

Losses (``forward_train``, weights as ``args.py``): ``lambda_cls = 1`` x label-smoothed CE over every
(observed) frame (the sequence label broadcast to all frames; the recipe sets label smoothing 0.1),
``lambda_recon = 0.1`` x masked reconstruction ``sum (x_hat - x)^2 mask / sum mask`` where the mask counts
valid (frame, person) positions with ``t >= n`` (a sum over the coordinates and joints, averaged over
positions), and ``lambda_feat = 0.1`` x the masked MSE between ``z_hat_n[t - n]`` and ``z_0[t]`` (no
stop-gradient). The upstream KL / information-bottleneck term is commented out there (weight 0) and is
not built. Upstream clips gradients to norm 1.0 (``trainer.gradient_clip_val`` in the recipe).

Early recognition. The official model is evaluated online: one pass over the 64-frame clip, and the
prediction at observation ratio r is the logit at frame ``ceil(64 r) - 1``, which by causality only
depends on the first ``ceil(64 r)`` frames. Our OR protocol gives the model the observed prefix followed
by zeros; ``forward`` reads the per-frame logits at the **last observed frame** (the last frame with a
non-zero value; the zero tail cannot influence it), which is the official readout. Training at a reduced
observation ratio only scores observed frames. ``forward_frames`` returns all per-frame logits.

Frame count. The released model is built for one T (its mask, encodings and shift tables are sized at
construction) and trained on clips resampled to 64 frames. Here ``num_frames`` (default 64) is that size:
any input length is linearly resampled to ``num_frames`` (``align_corners=False``, as the official
feeder's resize), and the readout frame is the last resampled frame whose interpolation reads only
observed input frames, so a prefix at 500 frames maps onto the same prefix fraction at 64 frames.
``num_frames=None`` runs at the input length (nothing in the architecture needs a fixed T: the encodings
and the causal mask are built per call).

Deliberate deviations:

* **544,087 parameters** with 60 classes (551,827 with 120) instead of 613,747 (691,147): the official
  model builds ten classifier heads ``c0 .. c9`` and uses only ``c0`` (``num_cls = 1``); the nine unused
  heads (69,660 parameters) are not built;
* reconstruction targets the first 3 input channels (xyz) also when the timestamp channel is present
  (upstream reconstructs the 3 input coordinates);
* losses and readout ignore frames after the observed prefix (upstream never sees zero padding);
* no hard-coded ``.cuda()``, person count or frame count; ``torchdiffeq`` replaced by the explicit Euler
  steps it performs; the per-frame classifier chunks (``num_cls > 1``) are not supported;
* ``drop_out`` adds a dropout before the classifier (0 = the official head); ``base_channels``,
  ``depth`` and ``n_step`` give test-sized versions.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.models.backbones._resample import resample_frames
from sasi_zoo.models.backbones._stages import check_graph
from sasi_zoo.models.backbones.agcn2s import conv_branch_init
from sasi_zoo.models.backbones.base import (
    SkeletonBackbone,
    bn_init,
    check_input,
    conv_init,
    register_fixed_graph,
)
from sasi_zoo.models.graph import get_layout, symmetric_normalized_adjacency
from sasi_zoo.models.registry import register_model


def sinusoidal_encoding(length: int, dim: int, device: torch.device | None = None) -> Tensor:
    """The standard ``(length, dim)`` sin/cos table (sin on even, cos on odd channels)."""
    position = torch.arange(length, device=device, dtype=torch.float32)[:, None]
    div = torch.exp(torch.arange(0, dim, 2, device=device, dtype=torch.float32) * (-math.log(10000.0) / dim))
    pe = torch.zeros(length, dim, device=device)
    pe[:, 0::2] = torch.sin(position * div)
    pe[:, 1::2] = torch.cos(position * div)
    return pe


class GraphConvHeads(nn.Module):
    """InfoGCN's ``GCN`` / ``SA_GC``: ``sum_h conv_h(A_h x)`` per frame (``A x`` convention), BN (gamma
    1e-6), ``+ down(x)``, ReLU. With ``attention``, ``A_h`` is the learnable topology times an LN + linear
    self-attention over the joints of each frame (``SA_GC``); without, the topology alone (``GCN``)."""

    def __init__(self, in_channels: int, out_channels: int, topology: Tensor, attention: bool) -> None:
        super().__init__()
        self.num_heads = topology.shape[0]
        self.shared_topology = nn.Parameter(topology.clone())
        self.conv_d = nn.ModuleList(nn.Conv2d(in_channels, out_channels, 1) for _ in range(self.num_heads))
        self.down: nn.Module = nn.Identity()
        if in_channels != out_channels:
            self.down = nn.Sequential(nn.Conv2d(in_channels, out_channels, 1), nn.BatchNorm2d(out_channels))
        self.bn = nn.BatchNorm2d(out_channels)
        self.relu = nn.ReLU(inplace=True)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                conv_init(m)
            elif isinstance(m, nn.BatchNorm2d):
                bn_init(m, 1)
        bn_init(self.bn, 1e-6)
        for conv in self.conv_d:
            conv_branch_init(conv, self.num_heads)
        self.rel_channels = max(1, in_channels // 8)
        self.ln: nn.Module | None = None
        self.to_qk: nn.Linear | None = None
        if attention:
            self.ln = nn.LayerNorm(in_channels)
            self.to_qk = nn.Linear(in_channels, 2 * self.rel_channels * self.num_heads)
            nn.init.normal_(self.to_qk.weight, 0, 1)

    def topology(self, x: Tensor) -> Tensor:
        """``(N*T or 1, H, V, V)``: the topology, times the per-frame joint attention for SA-GC."""
        if self.to_qk is None or self.ln is None:
            return self.shared_topology[None]
        n, _, t, v = x.shape
        qk = self.to_qk(self.ln(x.permute(0, 2, 3, 1)))  # (N, T, V, 2 H R)
        q, k = qk.reshape(n * t, v, 2, self.num_heads, self.rel_channels).permute(2, 0, 3, 1, 4)
        attn = torch.softmax(q @ k.transpose(-1, -2) * self.rel_channels**-0.5, dim=-1)
        return attn * self.shared_topology[None]

    def forward(self, x: Tensor) -> Tensor:
        n, c, t, v = x.shape
        a = self.topology(x)
        feature = x.permute(0, 2, 3, 1).reshape(n * t, v, c)
        out = 0
        for h, conv in enumerate(self.conv_d):
            z = (a[:, h] @ feature).reshape(n, t, v, c).permute(0, 3, 1, 2)
            out = out + conv(z)
        return self.relu(self.bn(out) + self.down(x))


class CausalGraphAttention(nn.Module):
    """Temporal self-attention per joint with SA-GC q/k/v projections and a causal mask."""

    def __init__(self, dim: int, heads: int, dim_head: int, topology: Tensor) -> None:
        super().__init__()
        self.heads = heads
        inner = heads * dim_head
        self.to_qkv = GraphConvHeads(dim, 3 * inner, topology, attention=True)
        self.to_out = nn.Linear(inner, dim)

    def forward(self, x: Tensor, num_joints: int) -> Tensor:
        bv, t, c = x.shape
        b = bv // num_joints
        qkv = self.to_qkv(x.reshape(b, num_joints, t, c).permute(0, 3, 2, 1))  # (B, 3 inner, T, V)
        qkv = qkv.permute(0, 3, 2, 1).reshape(bv, t, 3, self.heads, -1).permute(2, 0, 3, 1, 4)
        out = F.scaled_dot_product_attention(qkv[0], qkv[1], qkv[2], is_causal=True)  # (BV, H, T, D)
        return self.to_out(out.transpose(1, 2).reshape(bv, t, -1))


class TemporalEncoder(nn.Module):
    """Sinusoidal time encoding + ``depth`` pre-norm layers ``x += Attn(LN x); x += FF(LN x)``."""

    def __init__(self, dim: int, depth: int, heads: int, topology: Tensor) -> None:
        super().__init__()
        self.layers = nn.ModuleList()
        for _ in range(depth):
            layer = nn.ModuleDict({
                "norm1": nn.LayerNorm(dim),
                "attn": CausalGraphAttention(dim, heads, dim // heads, topology),
                "norm2": nn.LayerNorm(dim),
                "ff": nn.Sequential(nn.Linear(dim, 2 * dim), nn.GELU(), nn.Linear(2 * dim, dim)),
            })  # fmt: skip
            self.layers.append(layer)
        self.apply(self._init_weights)

    @staticmethod
    def _init_weights(module: nn.Module) -> None:
        if isinstance(module, nn.Linear):
            nn.init.normal_(module.weight, 0.0, 0.02)
            if module.bias is not None:
                nn.init.zeros_(module.bias)
        elif isinstance(module, nn.LayerNorm):
            nn.init.ones_(module.weight)
            nn.init.zeros_(module.bias)

    def forward(self, x: Tensor) -> Tensor:
        """``(B, C, T, V) -> (B, C, T, V)``; frame t only sees frames <= t."""
        b, c, t, v = x.shape
        x = x.permute(0, 3, 2, 1).reshape(b * v, t, c) + sinusoidal_encoding(t, c, x.device)
        for layer in self.layers:
            x = x + layer["attn"](layer["norm1"](x), v)
            x = x + layer["ff"](layer["norm2"](x))
        return x.reshape(b, v, t, c).permute(0, 3, 2, 1)


class LatentODE(nn.Module):
    """``f(k, z)`` of the latent ODE, integrated with one Euler step per unit time."""

    def __init__(self, dim: int, adjacency: Tensor) -> None:
        super().__init__()
        register_fixed_graph(self, "A", adjacency)
        self.conv1 = nn.Conv1d(dim, dim, 1)
        self.conv2 = nn.Conv1d(dim, dim, 1)
        self.proj = nn.Conv1d(dim, dim, 1)
        self.act = nn.LeakyReLU(0.01)

    def func(self, z: Tensor, pe: Tensor) -> Tensor:
        """``z``: ``(B, T, C, V)``, ``pe``: ``(T, C)`` encodings of the indices ``t + k``."""
        b, t, c, v = z.shape
        z = (z + pe[None, :, :, None]).reshape(b * t, c, v)
        z = self.act(self.conv1(torch.einsum("vu,ncu->ncv", self.A, z)))
        z = self.act(self.conv2(torch.einsum("vu,ncu->ncv", self.A, z)))
        return self.proj(z).reshape(b, t, c, v)

    def forward(self, z0: Tensor, n_step: int) -> list[Tensor]:
        """``z0``: ``(B, T, C, V)`` -> ``[z_1 .. z_n_step]``, ``z_{k+1} = z_k + f(k, z_k)``."""
        t, c = z0.shape[1], z0.shape[2]
        table = sinusoidal_encoding(t + n_step, c, z0.device)
        zs, z = [], z0
        for k in range(n_step):
            z = z + self.func(z, table[k : k + t])
            zs.append(z)
        return zs


class InfoGCNPP(SkeletonBackbone):
    """InfoGCN++ (``SODE``): causal graph Transformer encoder, Euler latent ODE, reconstruction and per-frame
    classification decoders."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        num_frames: int | None = 64,
        base_channels: int = 64,
        depth: int = 4,
        heads: int = 4,
        graph_heads: int = 3,
        n_step: int = 3,
        lambda_cls: float = 1.0,
        lambda_recon: float = 0.1,
        lambda_feat: float = 0.1,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        if in_channels < 3:
            raise ValueError(f"InfoGCN++ reconstructs xyz and needs in_channels >= 3, got {in_channels}")
        if n_step < 1 or base_channels % heads or base_channels % 2:
            raise ValueError(
                f"InfoGCN++ needs n_step >= 1 and base_channels divisible by heads={heads} and 2, got "
                f"n_step={n_step}, base_channels={base_channels}"
            )
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.fixed_num_frames = num_frames
        self.n_step = n_step
        self.loss_weights = {"cls": lambda_cls, "recon": lambda_recon, "feat": lambda_feat}
        a_norm = torch.from_numpy(symmetric_normalized_adjacency(layout))
        topology = a_norm[None].repeat(graph_heads, 1, 1)

        c = base_channels
        self.to_joint_embedding = nn.Linear(in_channels, c)
        self.pos_embedding = nn.Parameter(torch.randn(1, num_joints, c))
        self.temporal_encoder = TemporalEncoder(c, depth, heads, topology)
        self.ode = LatentODE(c, a_norm)
        self.recon_decoder = nn.Sequential(
            GraphConvHeads(c, c, topology, attention=False),
            GraphConvHeads(c, c, topology, attention=False),
            nn.Conv2d(c, 3, 1),
        )
        cls_in, cls_out = c * (n_step + 1), c * (n_step + 1) // 2
        self.cls_decoder = nn.Sequential(
            GraphConvHeads(cls_in, cls_out, topology, attention=False),
            GraphConvHeads(cls_out, cls_out, topology, attention=False),
        )
        self.feature_dim = cls_out
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Conv1d(cls_out, num_classes, 1)

    def resample(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Resample to ``num_frames`` and find each sample's last fully observed frame there.

        Returns ``x`` ``(N, C, T1, V, M)`` and ``last`` ``(N,)``: frame ``j`` of the resampled clip
        interpolates input frames ``floor(s), floor(s) + 1`` with ``s = (j + 0.5) T0 / T1 - 0.5``; it is
        observed when ``s <= L - 1`` for ``L`` observed input frames.
        """
        t0 = x.shape[2]
        observed = x.ne(0).flatten(3).any(dim=1).any(dim=-1)  # (N, T0): any value at that frame
        frames = torch.arange(1, t0 + 1, device=x.device)
        length = (observed * frames).amax(dim=1)  # L: last non-zero frame + 1 (0 when empty)
        t1 = self.fixed_num_frames or t0
        if t1 == t0:
            return x, (length - 1).clamp(min=0)
        x = resample_frames(x, t1)
        last = torch.floor((length.to(x.dtype) - 0.5) * t1 / t0 - 0.5).long()
        return x, last.clamp(0, t1 - 1)

    def _encode(self, x: Tensor) -> tuple[Tensor, list[Tensor]]:
        """``(N, C, T, V, M) -> z_0 (N*M, T, C', V)`` and the ODE predictions ``[z_hat_1 ..]``."""
        n, c, t, v, m = x.shape
        e = self.to_joint_embedding(x.permute(0, 4, 2, 3, 1)) + self.pos_embedding  # (N, M, T, V, C')
        z = self.temporal_encoder(e.reshape(n * m, t, v, -1).permute(0, 3, 1, 2))  # (N*M, C', T, V)
        z0 = z.permute(0, 2, 1, 3)
        return z0, self.ode(z0, self.n_step)

    def _classify_map(self, z0: Tensor, z_hat: list[Tensor], n: int) -> Tensor:
        """Classification decoder on ``[z_0, z_hat_1 ..]`` (unshifted) -> ``(N, M, D, T, V)``."""
        z = torch.cat([z0, *z_hat], dim=2).permute(0, 2, 1, 3)
        z = self.cls_decoder(z)
        return z.reshape(n, -1, *z.shape[1:])

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        x, _ = self.resample(x)
        z0, z_hat = self._encode(x)
        return self._classify_map(z0, z_hat, x.shape[0])

    def forward_frames_head(self, features: Tensor) -> Tensor:
        """Per-frame logits ``(N, classes, T)``: mean over persons and joints, then the 1x1 classifier."""
        return self.fc(self.drop_out(features.mean(dim=1).mean(dim=-1)))

    def forward_head(self, features: Tensor, last_frame: Tensor | None = None) -> Tensor:
        """Logits at ``last_frame`` (per sample; default the last frame of the map). A caller that holds
        only the features of a prefix-padded input gets the official readout with
        ``last_frame = self.resample(x)[1]``."""
        frames = self.forward_frames_head(features)
        if last_frame is None:
            return frames[..., -1]
        return frames.gather(2, last_frame.view(-1, 1, 1).expand(-1, frames.shape[1], 1)).squeeze(2)

    def forward_frames(self, x: Tensor) -> Tensor:
        """All per-frame logits ``(N, classes, num_frames)`` (frame t depends on frames <= t only)."""
        return self.forward_frames_head(self.forward_features(x))

    def forward(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        x, last = self.resample(x)
        z0, z_hat = self._encode(x)
        return self.forward_head(self._classify_map(z0, z_hat, x.shape[0]), last)

    def forward_train(
        self, x: Tensor, y: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        check_input(x, self.in_channels, self.num_joints)
        x, last = self.resample(x)
        n, _, t, v, m = x.shape
        z0, z_hat = self._encode(x)
        frames = self.forward_frames_head(self._classify_map(z0, z_hat, n))  # (N, classes, T)
        time = torch.arange(t, device=x.device)
        observed = time[None] <= last[:, None]  # (N, T)
        logits = frames.gather(2, last.view(-1, 1, 1).expand(-1, frames.shape[1], 1)).squeeze(2)

        per_frame = frames.permute(0, 2, 1)[observed]
        cls = F.cross_entropy(per_frame, y[:, None].expand(n, t)[observed], label_smoothing=label_smoothing)

        # reconstruction of frame t from the prediction made at t - k (valid frame-person slots, t >= k)
        person_valid = x[:, :3].ne(0).any(dim=1).any(dim=-2) & observed[..., None]  # (N, T, M)
        recon, feat = x.new_zeros(()), x.new_zeros(())
        recon_den, feat_den = x.new_zeros(()), x.new_zeros(())
        target = x[:, :3].permute(0, 4, 2, 1, 3)  # (N, M, T, 3, V)
        for k, zk in enumerate(z_hat, start=1):
            shifted = torch.zeros_like(zk)
            shifted[:, k:] = zk[:, :-k]  # z_hat_k[t - k] at frame t, zero for t < k
            x_hat = self.recon_decoder(shifted.permute(0, 2, 1, 3)).permute(0, 2, 1, 3)  # (N*M, T, 3, V)
            x_hat = x_hat.reshape(n, m, t, 3, v)
            mask = (person_valid.permute(0, 2, 1) & (time >= k)).to(x.dtype)  # (N, M, T)
            recon = recon + ((x_hat - target) ** 2 * mask[..., None, None]).sum()
            recon_den = recon_den + mask.sum()
            fmask = (observed & (time >= k)).to(x.dtype).repeat_interleave(m, dim=0)  # (N*M, T)
            feat = feat + ((shifted - z0) ** 2 * fmask[..., None, None]).sum()
            feat_den = feat_den + fmask.sum() * zk.shape[2] * zk.shape[3]
        losses = {
            "cls": self.loss_weights["cls"] * cls,
            "recon": self.loss_weights["recon"] * recon / recon_den.clamp(min=1),
            "feat": self.loss_weights["feat"] * feat / feat_den.clamp(min=1),
        }
        return logits, losses


@register_model(tiny={"base_channels": 16, "depth": 1, "n_step": 2, "num_frames": 16})
def infogcnpp(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    num_frames: int | None = 64,
    base_channels: int = 64,
    depth: int = 4,
    n_step: int = 3,
    lambda_cls: float = 1.0,
    lambda_recon: float = 0.1,
    lambda_feat: float = 0.1,
    drop_out: float = 0.0,
) -> InfoGCNPP:
    """InfoGCN++ (TPAMI 2024), the released ``SODE`` model; inputs are resampled to ``num_frames``."""
    return InfoGCNPP(
        num_classes=num_classes, in_channels=in_channels, num_joints=num_joints, num_persons=num_persons,
        graph=graph, num_frames=num_frames, base_channels=base_channels, depth=depth, n_step=n_step,
        lambda_cls=lambda_cls, lambda_recon=lambda_recon, lambda_feat=lambda_feat, drop_out=drop_out,
    )  # fmt: skip
