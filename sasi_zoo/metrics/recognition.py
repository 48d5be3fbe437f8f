"""The one metric set of every recognition task: top-1, top-5 and class-balanced top-1.

* ``top1``: micro accuracy (correct / samples), the paper's "Top-1".
* ``top5``: micro top-k accuracy with ``k = min(5, num_classes)``.
* ``top1_macro``: class-balanced top-1 (PYSKL's ``mean_class_accuracy``): the mean of per-class recall
  over the classes **present in the target**. torchmetrics' ``MulticlassAccuracy(average="macro")`` differs
  when a class is absent from the target but predicted: it counts that class as recall 0 (it drops only
  classes that are neither present nor predicted), so we implement it as ``ClassBalancedAccuracy``.

Samples whose target is ``IGNORE_INDEX`` are left out of every metric.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torchmetrics import Metric, MetricCollection
from torchmetrics.classification import MulticlassAccuracy

from sasi_zoo.core.batch import IGNORE_INDEX


class ClassBalancedAccuracy(Metric):
    """Mean over the classes present in the target of (correct predictions of that class / its samples).

    Accepts logits or probabilities ``(N, C)`` (argmax) or predicted labels ``(N,)``. Returns 0 when no
    sample has been seen (as torchmetrics' safe division does).
    """

    is_differentiable = False
    higher_is_better = True
    full_state_update = False

    def __init__(self, num_classes: int, ignore_index: int = IGNORE_INDEX) -> None:
        super().__init__()
        self.num_classes = num_classes
        self.ignore_index = ignore_index
        self.add_state("correct", torch.zeros(num_classes, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("support", torch.zeros(num_classes, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, preds: Tensor, target: Tensor) -> None:
        if preds.dim() == 2:
            preds = preds.argmax(dim=1)
        keep = target != self.ignore_index
        preds, target = preds[keep], target[keep]
        if target.numel() and (target.min() < 0 or target.max() >= self.num_classes):
            raise ValueError(f"targets must lie in [0, {self.num_classes}), got {target.unique().tolist()}")
        self.support += torch.bincount(target, minlength=self.num_classes)
        self.correct += torch.bincount(target[preds == target], minlength=self.num_classes)

    def compute(self) -> Tensor:
        present = self.support > 0
        if not present.any():
            return torch.tensor(0.0, device=self.support.device)
        return (self.correct[present].float() / self.support[present].float()).mean()


def recognition_metrics(
    num_classes: int, prefix: str | None = None, postfix: str | None = None
) -> MetricCollection:
    """``{top1, top5, top1_macro}`` for ``num_classes`` classes, ``compute_groups=False`` (see the
    torchmetrics state-sharing issues in ``shared/research/zoo_ecosystem.md`` section 4)."""
    if num_classes < 2:
        raise ValueError(f"recognition metrics need at least 2 classes, got num_classes={num_classes}")
    metrics = {
        "top1": MulticlassAccuracy(num_classes, top_k=1, average="micro", ignore_index=IGNORE_INDEX),
        "top5": MulticlassAccuracy(
            num_classes, top_k=min(5, num_classes), average="micro", ignore_index=IGNORE_INDEX
        ),
        "top1_macro": ClassBalancedAccuracy(num_classes),
    }
    return MetricCollection(metrics, prefix=prefix, postfix=postfix, compute_groups=False)
