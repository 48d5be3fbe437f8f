"""FACT's loss terms (``models/loss.py`` of ``ZijiaLewisLu/CVPR2024-FACT``; spec ``fact_babel.md`` B.6),
for one sequence and one block, given the token/segment match of the last block.

Class weights: every class weighs 1 (``bgw = 1.0`` in all released configs) except the token null
class, whose weight is ``null_weight`` (see :func:`auto_null_weight`); the per-segment weight
``sweight`` is therefore 1 and omitted.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

from sasi_zoo.models.segmenters.fact_blocks import BlockOut, frame_segments


@dataclass
class SegTargets:
    """Ground truth of one sequence: frame labels ``(T,)``, transcript ``(S,)`` (labels of the segments the
    tokens must represent), their frame one-hots ``(T, S)``, and class one-hots ``(T, C)``."""

    labels: Tensor
    transcript: Tensor
    seg_onehot: Tensor
    class_onehot: Tensor

    @classmethod
    def from_labels(cls, labels: Tensor, num_classes: int, background: int | None = None) -> SegTargets:
        """Segments are runs of ``labels``; runs of ``background`` are left out of the transcript (their
        frames still count for the frame and segment losses)."""
        seg_id, num_segs = frame_segments(labels)
        starts = torch.ones_like(labels, dtype=torch.bool)
        starts[1:] = labels[1:] != labels[:-1]
        seg_labels = labels[starts]
        keep = (
            seg_labels != background
            if background is not None
            else torch.ones_like(seg_labels, dtype=torch.bool)
        )
        return cls(
            labels,
            seg_labels[keep],
            F.one_hot(seg_id, num_segs).float()[:, keep],
            F.one_hot(labels, num_classes).float(),
        )


def auto_null_weight(num_tokens: int, avg_segments: float, num_classes: int) -> float:
    """FACT's automatic null-class weight ``ntoken / ((ntoken - avg_transcript_len) * C)``
    (``utils/train_tools.py::compute_null_weight``); the denominator's token surplus is floored at 1
    so that a dataset with about as many segments as tokens keeps a finite weight."""
    return num_tokens / (max(num_tokens - avg_segments, 1.0) * num_classes)


def smooth_loss(logits: Tensor) -> Tensor:
    """MS-TCN's truncated temporal MSE without detach: mean of ``clamp((logp_t - logp_{t-1})^2, 0, 16)``
    over consecutive rows of ``(Q, K)`` logits (log-softmax over K)."""
    if logits.size(0) < 2:
        return logits.sum() * 0.0
    logp = logits.log_softmax(-1)
    return (logp[1:] - logp[:-1]).pow(2).clamp(0, 16).mean()


def token_ce(
    action_clogit: Tensor, rows: Tensor, cols: Tensor, transcript: Tensor, null_weight: float
) -> Tensor:
    """Matched token ``rows[k]`` learns the class of segment ``cols[k]``; unmatched tokens learn null (C)."""
    c = action_clogit.size(1) - 1
    target = torch.full((action_clogit.size(0),), c, dtype=torch.long, device=action_clogit.device)
    target[rows] = transcript[cols]
    weight = torch.ones(c + 1, device=action_clogit.device)
    weight[c] = null_weight
    return F.cross_entropy(action_clogit, target, weight=weight)


def f2a_loss(f2a_logit: Tensor, rows: Tensor, cols: Tensor, cover: Tensor) -> Tensor:
    """Tokens -> frames attention: each matched token's distribution over the ``Q`` queries (frames or
    predicted segments; log-softmax of ``(A, Q)`` logits) against ``cover[:, s]``, the share of each query
    inside its segment; summed over matched pairs, divided by ``Q``."""
    logp = f2a_logit[rows].log_softmax(-1)
    return -(cover[:, cols].t() * logp).sum() / cover.size(0)


def a2f_loss(a2f_logit: Tensor, rows: Tensor, cols: Tensor, cover: Tensor) -> Tensor:
    """Frames -> tokens attention: each query's log-softmax over the *matched* tokens only, against the
    token of its segment (weighted by ``cover``); summed over queries, divided by ``Q``."""
    logp = a2f_logit[:, rows].log_softmax(-1)
    return -(cover[:, cols] * logp).sum() / cover.size(0)


def block_losses(
    kind: str, out: BlockOut, gt: SegTargets, rows: Tensor, cols: Tensor, null_weight: float, sw: float
) -> dict[str, Tensor]:
    """Weighted loss terms of one block (``kind`` in ``i``, ``u``, ``U``), per FACT's Block losses."""
    frame = F.cross_entropy(out.frame_clogit, gt.labels)
    losses = {"token_ce": token_ce(out.action_clogit, rows, cols, gt.transcript, null_weight)}
    if kind == "i":
        losses.update(frame_ce=frame, smooth=sw * smooth_loss(out.frame_clogit))
    elif kind == "u":
        losses.update(
            frame_ce=frame,
            f2a_attn=f2a_loss(out.f2a_logit, rows, cols, gt.seg_onehot),
            a2f_attn=a2f_loss(out.a2f_logit, rows, cols, gt.seg_onehot),
            smooth=sw
            * (smooth_loss(out.a2f_logit) + smooth_loss(out.f2a_logit.t()) + smooth_loss(out.frame_clogit)),
        )
    elif kind == "U":
        pred_onehot = F.one_hot(out.seg_id, out.seg_clogit.size(0)).float()  # (T, J)
        size = pred_onehot.sum(0).clamp_min(1).unsqueeze(1)
        seg_cover = pred_onehot.t() @ gt.seg_onehot / size  # (J, S): share of segment j inside GT segment s
        seg_class = pred_onehot.t() @ gt.class_onehot / size  # (J, C): "zoomed" fractional class labels
        seg_ce = -(seg_class * out.seg_clogit.log_softmax(-1)).sum(-1).mean()
        losses.update(
            frame_ce=0.5 * frame,
            seg_ce=0.5 * seg_ce,
            f2a_attn=f2a_loss(out.f2a_logit, rows, cols, seg_cover),
            a2f_attn=a2f_loss(out.a2f_logit, rows, cols, seg_cover),
            smooth=sw * smooth_loss(out.frame_clogit),
        )
    else:
        raise ValueError(f"unknown FACT block kind {kind!r} (expected 'i', 'u' or 'U')")
    return losses
