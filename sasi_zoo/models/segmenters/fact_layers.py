"""FACT building blocks (Lu & Elhamifar, "FACT: Frame-Action Cross-Attention Temporal Modeling for
Efficient Action Segmentation", CVPR 2024; official code ``ZijiaLewisLu/CVPR2024-FACT``, ``models/basic.py``),
re-implemented from the specification in ``fact_babel.md`` B.3.

Every tensor here is one sequence (FACT trains on one video at a time): frames ``(T, D)`` and action
tokens ``(A, D)``; the attention modules add the batch dimension of size 1 internally.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn


def process_feature(x: Tensor, num_logits: int) -> tuple[Tensor, Tensor]:
    """FACT's ``process_feature``: the last ``num_logits`` channels of a block output are class logits;
    they are replaced by their softmax so that the features passed on carry the predictions.
    Returns ``(features, logits)``."""
    logits = x[..., -num_logits:]
    return torch.cat([x[..., :-num_logits], logits.softmax(-1)], dim=-1), logits


def add_pos(x: Tensor, pos: Tensor | None) -> Tensor:
    """Add a positional embedding to the first ``pos.size(-1)`` channels of ``x`` only (FACT's convention)."""
    if pos is None:
        return x
    d = pos.size(-1)
    return torch.cat([x[..., :d] + pos, x[..., d:]], dim=-1)


class DilatedResidualLayer(nn.Module):
    """MS-TCN layer: dilated kernel-3 conv, ReLU, 1x1 conv, dropout, residual."""

    def __init__(self, dilation: int, channels: int, dropout: float) -> None:
        super().__init__()
        self.conv_dilated = nn.Conv1d(channels, channels, 3, padding=dilation, dilation=dilation)
        self.conv_1x1 = nn.Conv1d(channels, channels, 1)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: Tensor) -> Tensor:
        return x + self.dropout(self.conv_1x1(F.relu(self.conv_dilated(x))))


class MSTCN(nn.Module):
    """FACT's frame branch ``f='m'`` (one MS-TCN stage): optional 1x1 input map, ``num_layers`` dilated
    residual layers with dilation ``2**i``, 1x1 output conv. ``(T, in_dim) -> (T, out_dim)``."""

    def __init__(
        self, in_dim: int, hidden_dim: int, out_dim: int, num_layers: int, dropout: float, in_map: bool
    ) -> None:
        super().__init__()
        if not in_map and in_dim != hidden_dim:
            raise ValueError(
                f"MSTCN without an input map needs in_dim == hidden_dim, got {in_dim}, {hidden_dim}"
            )
        self.in_map = nn.Conv1d(in_dim, hidden_dim, 1) if in_map else nn.Identity()
        self.layers = nn.Sequential(
            *[DilatedResidualLayer(2**i, hidden_dim, dropout) for i in range(num_layers)]
        )
        self.out_map = nn.Conv1d(hidden_dim, out_dim, 1)

    def forward(self, x: Tensor) -> Tensor:
        h = self.layers(self.in_map(x.t().unsqueeze(0)))
        return self.out_map(h)[0].t()


class FFN(nn.Module):
    def __init__(self, dim: int, ff_dim: int, dropout: float) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(dim, ff_dim), nn.ReLU(inplace=True), nn.Dropout(dropout), nn.Linear(ff_dim, dim)
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)


class SCALayer(nn.Module):
    """Input-block token layer (post-norm): self-attention over tokens (q = k = tokens + query_pos,
    v = tokens), cross-attention to frames (q = tokens + query_pos, k = frames + frame_pos, v = frames),
    FFN; dropout, residual and LayerNorm after each."""

    def __init__(self, a_dim: int, frame_dim: int, ff_dim: int, nhead: int, dropout: float) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(a_dim, nhead, dropout=dropout, batch_first=True)
        self.cross_attn = nn.MultiheadAttention(
            a_dim, nhead, dropout=dropout, kdim=frame_dim, vdim=frame_dim, batch_first=True
        )
        self.ffn = FFN(a_dim, ff_dim, dropout)
        self.norms = nn.ModuleList([nn.LayerNorm(a_dim) for _ in range(3)])
        self.drops = nn.ModuleList([nn.Dropout(dropout) for _ in range(3)])

    def forward(self, tgt: Tensor, memory: Tensor, query_pos: Tensor) -> Tensor:
        t, mem = tgt.unsqueeze(0), memory.unsqueeze(0)
        q = t + query_pos
        t = self.norms[0](t + self.drops[0](self.self_attn(q, q, t, need_weights=False)[0]))
        t = self.norms[1](t + self.drops[1](self.cross_attn(t + query_pos, mem, mem, need_weights=False)[0]))
        t = self.norms[2](t + self.drops[2](self.ffn(t)))
        return t[0]


class SALayer(nn.Module):
    """Update-block token layer (post-norm): self-attention (pos added to q and k only) and an FFN."""

    def __init__(self, a_dim: int, ff_dim: int, nhead: int, dropout: float) -> None:
        super().__init__()
        self.self_attn = nn.MultiheadAttention(a_dim, nhead, dropout=dropout, batch_first=True)
        self.ffn = FFN(a_dim, ff_dim, dropout)
        self.norms = nn.ModuleList([nn.LayerNorm(a_dim) for _ in range(2)])
        self.drops = nn.ModuleList([nn.Dropout(dropout) for _ in range(2)])

    def forward(self, tgt: Tensor, query_pos: Tensor) -> Tensor:
        t = tgt.unsqueeze(0)
        q = t + query_pos
        t = self.norms[0](t + self.drops[0](self.self_attn(q, q, t, need_weights=False)[0]))
        t = self.norms[1](t + self.drops[1](self.ffn(t)))
        return t[0]


class SCADecoder(nn.Module):
    """``num_layers`` x :class:`SCALayer`, a final LayerNorm, then ``Linear(a_dim -> out_dim)``."""

    def __init__(
        self,
        a_dim: int,
        frame_dim: int,
        out_dim: int,
        ff_dim: int,
        nhead: int,
        num_layers: int,
        dropout: float,
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList(
            [SCALayer(a_dim, frame_dim, ff_dim, nhead, dropout) for _ in range(num_layers)]
        )
        self.norm = nn.LayerNorm(a_dim)
        self.out = nn.Linear(a_dim, out_dim)

    def forward(self, tgt: Tensor, memory: Tensor, query_pos: Tensor) -> Tensor:
        for layer in self.layers:
            tgt = layer(tgt, memory, query_pos)
        return self.out(self.norm(tgt))


class SADecoder(nn.Module):
    """``num_layers`` x :class:`SALayer`, then ``Linear(a_dim -> out_dim)``."""

    def __init__(
        self, a_dim: int, out_dim: int, ff_dim: int, nhead: int, num_layers: int, dropout: float
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList([SALayer(a_dim, ff_dim, nhead, dropout) for _ in range(num_layers)])
        self.out = nn.Linear(a_dim, out_dim)

    def forward(self, tgt: Tensor, query_pos: Tensor) -> Tensor:
        for layer in self.layers:
            tgt = layer(tgt, query_pos)
        return self.out(tgt)


class X2YMap(nn.Module):
    """FACT's single-head cross-branch attention ``X2Y_map``: X gives keys and values, Y the queries.

    ``K = W_k(X + X_pos)``, ``V = W_v(X)``, ``Q = W_q(Y + Y_pos)`` (head dim = ``dim``), logits
    ``Q K^T / sqrt(dim)`` of shape ``(|Y|, |X|)``, attention = softmax over X, output
    ``Linear(dropout([Y ; attn V])) -> out_dim``. Returns ``(out, logits, attn)``.
    """

    def __init__(self, dim: int, out_dim: int, dropout: float) -> None:
        super().__init__()
        self.q, self.k, self.v = nn.Linear(dim, dim), nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.dropout = nn.Dropout(dropout)
        self.out = nn.Linear(2 * dim, out_dim)
        self.scale = dim**-0.5

    def forward(
        self, x: Tensor, y: Tensor, x_pos: Tensor | None, y_pos: Tensor | None
    ) -> tuple[Tensor, Tensor, Tensor]:
        logits = self.q(add_pos(y, y_pos)) @ self.k(add_pos(x, x_pos)).t() * self.scale
        attn = logits.softmax(-1)
        out = self.out(self.dropout(torch.cat([y, attn @ self.v(x)], dim=-1)))
        return out, logits, attn
