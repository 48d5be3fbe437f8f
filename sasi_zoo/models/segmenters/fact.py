"""FACT on skeletons: the sub-action segmenter of SASI.

FACT: Lu & Elhamifar, "FACT: Frame-Action Cross-Attention Temporal Modeling for Efficient Action
Segmentation", CVPR 2024; official code ``ZijiaLewisLu/CVPR2024-FACT`` (re-implemented here from the
specification in ``fact_babel.md`` section B, not copied). SASI (Implementation section) replaces the
video features with skeleton features and sets the number of action tokens to the padded sub-action
length of the dataset; the other hyper-parameters are FACT's.

Defaults are the released GTEA configuration (``configs/gtea.yaml``): blocks ``iuU``; input block
``hid_dim=512``, MS-TCN frame branch ``f_dim=128`` x 10 layers, token decoder ``a_dim=128``,
``a_ffdim=512``, 6 layers, 8 heads, dropout 0.2; update blocks 1 token layer and 10 frame layers;
channel masking 0.5; temporal masking t=60, p=0.1, m=5; matching ``o2o`` with ``pc=0.2``,
``a2fc=1.0``; automatic null weight; smoothing weight 5; inference mix ``mwt=0.1`` (0.9 action branch,
0.1 frame branch). Optimiser (in the task): Adam, lr 1e-4, no weight decay, gradient clip 10.

Deviations, all documented:

* Input features come from :class:`SkeletonFrameEncoder` (MLP over each frame's joints, 256-d),
  trained jointly, instead of fixed I3D features.
* ``num_tokens`` defaults to ``max_sub_actions`` (SASI) instead of 60: one token per sub-action slot.
  Accordingly the runs of ``"none"`` (``token_background=0``: frames no label covers, BABEL's gaps and
  transitions) are not in the transcript that tokens are matched to; they stay a class of the frame
  branch. (FACT on GTEA keeps its background in the transcript; ``token_background=None`` does that. With
  "none" in the transcript the short gaps between all sub-actions make it the most frequent token class,
  and the quick models' tokens collapsed to it.) When a sequence has more segments than tokens, the extra
  segments stay unmatched.
* The automatic null weight uses the mean segment count of the current batch unless ``avg_segments``
  (the dataset mean, hard-coded per dataset in the official code) is given.
* A batch of ``N`` sequences is a Python loop over cropped sequences (the official batch is a loop of
  single videos too); losses are averaged over blocks, then over sequences.
* **Width for large vocabularies**: FACT's block outputs are ``hid_dim`` wide and their last ``C`` (frames)
  or ``C + 1`` (tokens) channels are the class logits, the rest being features (``process_feature``); the
  official configurations keep ``hid_dim = 512`` for at most 97 classes (EPIC verbs), i.e. >= 400 feature
  channels. BABEL has many hundreds of sub-actions, so the width used is
  ``fact_width(hid_dim, C, min_free_channels) = max(hid_dim, C + 1 + min_free_channels)``, rounded up to even
  (the TDU block's BiGRU halves it): the configured ``hid_dim`` whenever it leaves ``min_free_channels``
  (default 128, the branch width ``f_dim = a_dim`` of GTEA) feature channels besides the token logits,
  else just wide enough to. With ``hid_dim = 512`` that is the official width up to ``C = 383``.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from sasi_zoo.models.registry import register_model
from sasi_zoo.models.segmenters.fact_blocks import (
    BlockConfig,
    BlockOut,
    InputBlock,
    UpdateBlock,
    UpdateBlockTDU,
)
from sasi_zoo.models.segmenters.fact_losses import SegTargets, auto_null_weight, block_losses
from sasi_zoo.models.segmenters.matching import hungarian, matching_cost
from sasi_zoo.models.segmenters.segmenter_base import FrameSegmenter


def fact_width(hid_dim: int, num_sub_actions: int, min_free_channels: int = 128) -> int:
    """Block width: ``hid_dim``, or ``C + 1 + min_free_channels`` (rounded up to even) when that is wider."""
    if min_free_channels < 1:
        raise ValueError(f"min_free_channels must be >= 1, got {min_free_channels}")
    need = num_sub_actions + 1 + min_free_channels
    return hid_dim if hid_dim >= need else need + need % 2


class FACT(FrameSegmenter):
    """FACT network. ``forward(x, valid_len) -> (N, T, C)`` per-frame class probabilities (the 0.9/0.1
    action/frame mix of the last block); ``forward_train(x, valid_len, frame_labels)`` adds every loss
    term; ``predict_sub_actions`` is the output API for SASI."""

    def __init__(
        self,
        num_sub_actions: int,
        max_sub_actions: int,
        in_channels: int = 4,
        num_joints: int = 25,
        num_persons: int = 1,
        blocks: str = "iuU",
        num_tokens: int | None = None,
        token_background: int | None = 0,
        feat_dim: int = 256,
        enc_hidden: int = 256,
        hid_dim: int = 512,
        f_dim: int = 128,
        f_layers: int = 10,
        a_dim: int = 128,
        a_ffdim: int = 512,
        a_layers: int = 6,
        a_nhead: int = 8,
        update_a_layers: int = 1,
        update_f_layers: int = 10,
        dropout: float = 0.2,
        channel_mask: float = 0.5,
        tm_len: int = 60,
        tm_ratio: float = 0.1,
        tm_num: int = 5,
        frame_weight: float = 0.1,
        match_pc: float = 0.2,
        match_a2fc: float = 1.0,
        null_weight: float = -1.0,
        avg_segments: float | None = None,
        smooth_weight: float = 5.0,
        min_free_channels: int = 128,
    ) -> None:
        super().__init__(
            num_sub_actions,
            max_sub_actions,
            in_channels,
            num_joints,
            num_persons,
            feat_dim,
            enc_hidden,
            dropout,
            channel_mask,
            tm_len,
            tm_ratio,
            tm_num,
        )
        c = num_sub_actions
        if not blocks or blocks[0] != "i" or set(blocks[1:]) - {"u", "U"}:
            raise ValueError(f"blocks must be 'i' followed by 'u'/'U' (e.g. 'iuU'), got {blocks!r}")
        hid_dim = fact_width(hid_dim, c, min_free_channels)
        if a_dim > hid_dim:
            raise ValueError(f"a_dim={a_dim} must not exceed hid_dim={hid_dim}; raise hid_dim or lower a_dim")
        self.hid_dim = hid_dim
        self.blocks_kind = blocks
        self.num_tokens = num_tokens or max_sub_actions
        self.token_background = token_background
        self.frame_weight, self.match_pc, self.match_a2fc = frame_weight, match_pc, match_a2fc
        self.null_weight, self.avg_segments, self.smooth_weight = null_weight, avg_segments, smooth_weight
        first = BlockConfig(c, hid_dim, f_dim, f_layers, a_dim, a_ffdim, a_layers, a_nhead, dropout)
        update = BlockConfig(
            c, hid_dim, f_dim, update_f_layers, a_dim, a_ffdim, update_a_layers, a_nhead, dropout
        )
        layers: list[nn.Module] = [InputBlock(feat_dim, first)]
        layers += [UpdateBlock(update) if k == "u" else UpdateBlockTDU(update) for k in blocks[1:]]
        self.blocks = nn.ModuleList(layers)
        self.action_query = nn.Parameter(torch.randn(self.num_tokens, a_dim))

    def _run(self, f: Tensor) -> list[BlockOut]:
        outs = [self.blocks[0](f, self.action_query)]
        for block in self.blocks[1:]:
            outs.append(block(outs[-1], self.action_query))
        return outs

    def _probs(self, outs: list[BlockOut]) -> Tensor:
        """FACT inference on the last block: each frame takes the class distribution (over the C
        non-null classes) of the non-null token it attends to most, mixed with the frame branch."""
        last = outs[-1]
        c = self.num_sub_actions
        frame_p = last.frame_clogit.softmax(-1)
        keep = last.action_clogit.argmax(-1) != c
        if last.a2f_attn is None or not bool(keep.any()):
            return frame_p
        token_p = last.action_clogit[keep, :c].softmax(-1)
        action_p = token_p[last.a2f_attn[:, keep].argmax(-1)]
        return (1.0 - self.frame_weight) * action_p + self.frame_weight * frame_p

    def forward_train(
        self, x: Tensor, valid_len: Tensor, frame_labels: Tensor
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """``(probs (N, T, C), {term: weighted loss})``; the terms sum to FACT's training loss."""
        c = self.num_sub_actions
        feats = self._sequences(x, valid_len)
        gts = [
            SegTargets.from_labels(labels, c, self.token_background)
            for labels in self._labels(frame_labels, valid_len)
        ]
        avg = self.avg_segments or sum(g.transcript.numel() for g in gts) / len(gts)
        null_w = self.null_weight if self.null_weight >= 0 else auto_null_weight(self.num_tokens, avg, c)
        totals: dict[str, Tensor] = {}
        probs = []
        for f, gt in zip(feats, gts):
            outs = self._run(f)
            last = outs[-1]
            attn = last.a2f_attn.detach() if last.a2f_attn is not None else None
            cost = matching_cost(
                last.action_clogit.detach().softmax(-1),
                attn,
                gt.transcript,
                gt.seg_onehot,
                self.match_pc,
                self.match_a2fc,
            )
            rows, cols = (t.to(f.device) for t in hungarian(cost))
            for kind, out in zip(self.blocks_kind, outs):
                for name, value in block_losses(
                    kind, out, gt, rows, cols, null_w, self.smooth_weight
                ).items():
                    totals[name] = totals.get(name, 0.0) + value / (len(outs) * len(gts))
            probs.append(self._probs(outs))
        return self._pad(probs, x.size(2)), totals


_TINY = dict(
    num_sub_actions=5,
    max_sub_actions=4,
    feat_dim=8,
    enc_hidden=16,
    hid_dim=16,
    f_dim=8,
    f_layers=3,
    a_dim=8,
    a_ffdim=16,
    a_layers=1,
    a_nhead=2,
    update_f_layers=2,
    min_free_channels=1,  # hid_dim 16 for up to 14 classes, as before the width rule
)


@register_model(tiny=_TINY)
def fact(
    num_sub_actions: int, max_sub_actions: int, in_channels: int = 4, num_joints: int = 25, **kwargs
) -> FACT:
    """FACT (GTEA configuration, skeleton front end); ``max_sub_actions`` sets the number of action tokens."""
    return FACT(num_sub_actions, max_sub_actions, in_channels=in_channels, num_joints=num_joints, **kwargs)
