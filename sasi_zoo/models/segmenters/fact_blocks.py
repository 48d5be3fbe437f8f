"""FACT's three block types (``models/blocks.py`` of ``ZijiaLewisLu/CVPR2024-FACT``; spec ``fact_babel.md``
B.4): ``i`` :class:`InputBlock`, ``u`` :class:`UpdateBlock`, ``U`` :class:`UpdateBlockTDU`.

Each block keeps a frame branch ``(T, H)`` and an action-token branch ``(A, H)`` whose last ``C``
(frames) or ``C + 1`` (tokens, the extra class is "null") channels are class logits. The frame
positional encoding is the all-zero one of the GTEA/Breakfast configs (``fpos=False``), so it is omitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from sasi_zoo.models.segmenters.fact_layers import MSTCN, SADecoder, SCADecoder, X2YMap, process_feature


@dataclass
class BlockOut:
    """One block's outputs for one sequence (``Q`` = frames for ``u``, predicted segments for ``U``)."""

    frame_feat: Tensor  # (T, H), logit channels replaced by probabilities
    frame_clogit: Tensor  # (T, C)
    action_feat: Tensor  # (A, H)
    action_clogit: Tensor  # (A, C + 1)
    a2f_logit: Tensor | None = None  # (Q, A): frames (or segments) attend to tokens
    f2a_logit: Tensor | None = None  # (A, Q): tokens attend to frames (or segments)
    a2f_attn: Tensor | None = None  # (T, A) at frame resolution: matching and inference
    seg_id: Tensor | None = None  # (T,) predicted segment of each frame (U only)
    seg_clogit: Tensor | None = None  # (J, C) (U only)


@dataclass
class BlockConfig:
    num_classes: int
    hid_dim: int
    f_dim: int
    f_layers: int
    a_dim: int
    a_ffdim: int
    a_layers: int
    a_nhead: int
    dropout: float


class InputBlock(nn.Module):
    """Frame branch ``MSTCN(in_dim -> f_dim -> hid_dim)``; tokens (zeros with learned query embeddings)
    decoded by an :class:`SCADecoder` attending to the frames."""

    def __init__(self, in_dim: int, cfg: BlockConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.frame_branch = MSTCN(in_dim, cfg.f_dim, cfg.hid_dim, cfg.f_layers, cfg.dropout, in_map=True)
        self.action_branch = SCADecoder(
            cfg.a_dim, cfg.hid_dim, cfg.hid_dim, cfg.a_ffdim, cfg.a_nhead, cfg.a_layers, cfg.dropout
        )

    def forward(self, frames: Tensor, query: Tensor) -> BlockOut:
        c = self.cfg.num_classes
        frame_feat, frame_clogit = process_feature(self.frame_branch(frames), c)
        tokens = torch.zeros_like(query)
        action_feat, action_clogit = process_feature(self.action_branch(tokens, frame_feat, query), c + 1)
        return BlockOut(frame_feat, frame_clogit, action_feat, action_clogit)


class UpdateBlock(nn.Module):
    """f2a cross-attention (tokens <- frames), token self-attention, a2f cross-attention (frames <- tokens),
    then the frame branch ``MSTCN(f_dim -> hid_dim)`` without input map."""

    def __init__(self, cfg: BlockConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.f2a = X2YMap(cfg.hid_dim, cfg.a_dim, cfg.dropout)
        self.action_branch = SADecoder(
            cfg.a_dim, cfg.hid_dim, cfg.a_ffdim, cfg.a_nhead, cfg.a_layers, cfg.dropout
        )
        self.a2f = X2YMap(cfg.hid_dim, cfg.f_dim, cfg.dropout)
        self.frame_branch = MSTCN(cfg.f_dim, cfg.f_dim, cfg.hid_dim, cfg.f_layers, cfg.dropout, in_map=False)

    def forward(self, prev: BlockOut, query: Tensor) -> BlockOut:
        c = self.cfg.num_classes
        a, f2a_logit, _ = self.f2a(prev.frame_feat, prev.action_feat, None, query)
        action_feat, action_clogit = process_feature(self.action_branch(a, query), c + 1)
        f, a2f_logit, a2f_attn = self.a2f(action_feat, prev.frame_feat, query, None)
        frame_feat, frame_clogit = process_feature(self.frame_branch(f), c)
        return BlockOut(frame_feat, frame_clogit, action_feat, action_clogit, a2f_logit, f2a_logit, a2f_attn)


def frame_segments(labels: Tensor) -> tuple[Tensor, int]:
    """Per-frame segment index of the runs of ``labels`` ``(T,)``, and the number of runs."""
    change = torch.ones_like(labels, dtype=torch.long)
    change[1:] = (labels[1:] != labels[:-1]).long()
    seg_id = change.cumsum(0) - 1
    return seg_id, int(seg_id[-1]) + 1


class UpdateBlockTDU(nn.Module):
    """Update block with temporal down/up-sampling: frames are pooled into the segments of the incoming
    prediction (BiGRU + ReLU + Linear on the segment means), the token cross-attentions run at segment
    resolution, and segments are up-sampled to frames and fused with the incoming frame features."""

    def __init__(self, cfg: BlockConfig) -> None:
        super().__init__()
        if cfg.hid_dim % 2:
            raise ValueError(f"the TDU block needs an even hid_dim for its BiGRU, got {cfg.hid_dim}")
        self.cfg = cfg
        self.seg_gru = nn.GRU(
            cfg.hid_dim, cfg.hid_dim // 2, num_layers=1, bidirectional=True, batch_first=True
        )
        self.seg_out = nn.Linear(cfg.hid_dim, cfg.hid_dim)
        self.f2a = X2YMap(cfg.hid_dim, cfg.a_dim, cfg.dropout)
        self.action_branch = SADecoder(
            cfg.a_dim, cfg.hid_dim, cfg.a_ffdim, cfg.a_nhead, cfg.a_layers, cfg.dropout
        )
        self.a2f = X2YMap(cfg.hid_dim, cfg.f_dim, cfg.dropout)
        self.fuse = nn.Sequential(nn.Linear(cfg.f_dim + cfg.hid_dim, cfg.f_dim), nn.ReLU(inplace=True))
        self.frame_branch = MSTCN(cfg.f_dim, cfg.f_dim, cfg.hid_dim, cfg.f_layers, cfg.dropout, in_map=False)

    def forward(self, prev: BlockOut, query: Tensor) -> BlockOut:
        c = self.cfg.num_classes
        seg_id, num_segs = frame_segments(prev.frame_feat[:, -c:].argmax(-1))
        sums = prev.frame_feat.new_zeros(num_segs, prev.frame_feat.size(1)).index_add_(
            0, seg_id, prev.frame_feat
        )
        counts = torch.bincount(seg_id, minlength=num_segs).clamp_min(1).unsqueeze(1)
        seg = self.seg_out(torch.relu(self.seg_gru((sums / counts).unsqueeze(0))[0][0]))
        seg_feat, seg_clogit = process_feature(seg, c)
        a, f2a_logit, _ = self.f2a(seg_feat, prev.action_feat, None, query)
        action_feat, action_clogit = process_feature(self.action_branch(a, query), c + 1)
        s, a2f_logit, a2f_attn = self.a2f(action_feat, seg_feat, query, None)
        f = self.fuse(torch.cat([s[seg_id], prev.frame_feat], dim=-1))
        frame_feat, frame_clogit = process_feature(self.frame_branch(f), c)
        return BlockOut(
            frame_feat,
            frame_clogit,
            action_feat,
            action_clogit,
            a2f_logit,
            f2a_logit,
            a2f_attn[seg_id],
            seg_id,
            seg_clogit,
        )
