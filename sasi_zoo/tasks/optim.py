"""Optimisers and per-epoch LR schedules of the official skeleton recipes.

The CTR-GCN-family repos set the learning rate once per epoch (``shared/research/baselines_b.md`` section 0):
during warm-up (epoch ``e < warmup``) ``lr = base * (e + 1) / warmup``; after it ``lr = base * gamma ** k``
with ``k`` the number of milestones ``<= e`` (SGD, momentum 0.9, Nesterov, weight decay on every
parameter). ``cosine`` replaces the steps by a half-cosine from ``base`` to 0 over the epochs left after
the warm-up (needs ``max_epochs``). ``cosine_step`` is DeGCN's hybrid: after the warm-up a half-cosine over
``cosine_epochs`` epochs while it stays above ``cosine_floor``, then the multi-step rule.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Literal

import torch

OptimizerName = Literal["sgd", "adamw"]
ScheduleName = Literal["multistep", "cosine", "cosine_step"]


def build_optimizer(
    params: Iterable[Any],
    name: OptimizerName = "sgd",
    lr: float = 0.1,
    momentum: float = 0.9,
    nesterov: bool = True,
    weight_decay: float = 4e-4,
) -> torch.optim.Optimizer:
    """SGD (with momentum / Nesterov) or AdamW; ``params`` may be tensors or parameter-group dicts."""
    if name == "sgd":
        return torch.optim.SGD(
            params, lr=lr, momentum=momentum, nesterov=nesterov and momentum > 0, weight_decay=weight_decay
        )
    if name == "adamw":
        return torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
    raise ValueError(f"unknown optimizer {name!r}; use 'sgd' or 'adamw'")


def lr_factor(
    schedule: ScheduleName = "multistep",
    warmup_epochs: int = 5,
    milestones: Sequence[int] = (35, 55),
    gamma: float = 0.1,
    max_epochs: int | None = None,
    cosine_epochs: int | None = None,
    cosine_floor: float = 0.1,
) -> Callable[[int], float]:
    """The multiplier of the base LR at epoch ``e`` (0-based), for ``torch.optim.lr_scheduler.LambdaLR``."""
    steps = sorted(milestones)
    if schedule == "cosine" and (max_epochs is None or max_epochs < 1):
        raise ValueError(f"the cosine schedule needs a positive trainer.max_epochs, got {max_epochs}")
    if schedule == "cosine_step" and not cosine_epochs:
        raise ValueError("the cosine_step schedule needs cosine_epochs > 0")
    if schedule not in ("multistep", "cosine", "cosine_step"):
        raise ValueError(f"unknown lr schedule {schedule!r}; use 'multistep', 'cosine' or 'cosine_step'")

    def factor(epoch: int) -> float:
        if epoch < warmup_epochs:
            return (epoch + 1) / warmup_epochs
        if schedule == "cosine_step":
            cos = 0.5 * (1.0 + math.cos(math.pi * (epoch - warmup_epochs) / cosine_epochs))
            if epoch < warmup_epochs + cosine_epochs and cos > cosine_floor:
                return cos
        if schedule != "cosine":
            return gamma ** bisect.bisect_right(steps, epoch)
        progress = (epoch - warmup_epochs) / max(1, max_epochs - warmup_epochs)
        return 0.5 * (1.0 + math.cos(math.pi * progress))

    return factor
