"""One-to-one matching of FACT's action tokens to ground-truth segments (``o2o`` of
``models/loss.py::MatchCriterion`` in ``ZijiaLewisLu/CVPR2024-FACT``; spec ``fact_babel.md`` B.5).

The cost of giving segment ``s`` (label ``transcript[s]``) to token ``a`` is
``-pc * P[a, transcript[s]] - a2fc * softIoU(a, s)`` with
``softIoU(a, s) = sum_t attn[t, a] 1[t in s] / sum_t min(attn[t, a] + 1[t in s], 1)``, ``P`` the
token's class probabilities (softmax over ``C + 1``) and ``attn`` the frames-to-tokens attention of the
last block. The Hungarian algorithm (``scipy.optimize.linear_sum_assignment``) gives each segment a
distinct token; tokens beyond the segment count stay unmatched (null), and when there are more segments
than tokens the extra segments stay unmatched.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import Tensor


def soft_iou(attn: Tensor, seg_onehot: Tensor) -> Tensor:
    """``(T, A)`` attention and ``(T, S)`` segment one-hots -> ``(A, S)`` soft IoU."""
    inter = attn.t() @ seg_onehot
    union = (attn.unsqueeze(2) + seg_onehot.unsqueeze(1)).clamp(max=1.0).sum(0)
    return inter / union.clamp_min(1e-8)


def matching_cost(
    token_prob: Tensor, attn: Tensor | None, transcript: Tensor, seg_onehot: Tensor, pc: float, a2fc: float
) -> Tensor:
    """``(A, S)`` cost matrix; without attention (a model of one input block) only the class term is used."""
    cost = -pc * token_prob[:, transcript]
    if attn is not None:
        cost = cost - a2fc * soft_iou(attn, seg_onehot)
    return cost


def hungarian(cost: Tensor | np.ndarray) -> tuple[Tensor, Tensor]:
    """Minimum-cost one-to-one assignment of rows (tokens) to columns (segments): ``(rows, cols)``."""
    c = cost.detach().cpu().numpy() if isinstance(cost, Tensor) else np.asarray(cost)
    rows, cols = linear_sum_assignment(c)
    return torch.as_tensor(rows, dtype=torch.long), torch.as_tensor(cols, dtype=torch.long)
