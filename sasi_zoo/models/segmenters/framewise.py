"""The per-frame classifier baseline of the segmenter: FACT without action tokens.

Same skeleton front end and the same frame branch as FACT's input block (one MS-TCN stage, GTEA sizes),
a per-frame softmax over the sub-actions, trained with frame cross-entropy plus MS-TCN's smoothing loss
(weight 5, as in FACT) and FACT's channel/temporal masking. It measures what the action tokens add.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor

from sasi_zoo.models.registry import register_model
from sasi_zoo.models.segmenters.fact_layers import MSTCN
from sasi_zoo.models.segmenters.fact_losses import smooth_loss
from sasi_zoo.models.segmenters.segmenter_base import FrameSegmenter


class FrameWise(FrameSegmenter):
    """``forward(x, valid_len) -> (N, T, C)`` per-frame probabilities from the frame branch alone."""

    def __init__(
        self,
        num_sub_actions: int,
        max_sub_actions: int,
        in_channels: int = 4,
        num_joints: int = 25,
        num_persons: int = 1,
        feat_dim: int = 256,
        enc_hidden: int = 256,
        f_dim: int = 128,
        f_layers: int = 10,
        dropout: float = 0.2,
        channel_mask: float = 0.5,
        tm_len: int = 60,
        tm_ratio: float = 0.1,
        tm_num: int = 5,
        smooth_weight: float = 5.0,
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
        self.frame_branch = MSTCN(feat_dim, f_dim, num_sub_actions, f_layers, dropout, in_map=True)
        self.smooth_weight = smooth_weight

    def _run(self, f: Tensor) -> Tensor:
        return self.frame_branch(f)

    def _probs(self, logits: Tensor) -> Tensor:
        return logits.softmax(-1)

    def forward_train(
        self, x: Tensor, valid_len: Tensor, frame_labels: Tensor
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """``(probs (N, T, C), {"frame_ce", "smooth"})``, each averaged over sequences."""
        feats = self._sequences(x, valid_len)
        labels = self._labels(frame_labels, valid_len)
        logits = [self._run(f) for f in feats]
        n = len(logits)
        ce = sum(F.cross_entropy(lg, lb) for lg, lb in zip(logits, labels)) / n
        smooth = sum(smooth_loss(lg) for lg in logits) / n
        probs = self._pad([self._probs(lg) for lg in logits], x.size(2))
        return probs, {"frame_ce": ce, "smooth": self.smooth_weight * smooth}


@register_model(
    tiny=dict(num_sub_actions=5, max_sub_actions=4, feat_dim=8, enc_hidden=16, f_dim=8, f_layers=3)
)
def framewise(
    num_sub_actions: int, max_sub_actions: int, in_channels: int = 4, num_joints: int = 25, **kwargs
) -> FrameWise:
    """Per-frame classifier baseline (FACT's encoder and frame branch, no action tokens)."""
    return FrameWise(
        num_sub_actions, max_sub_actions, in_channels=in_channels, num_joints=num_joints, **kwargs
    )
