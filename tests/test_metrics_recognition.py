"""The recognition metric set against a hand-worked example.

Six classes, six labelled samples and one unlabelled (IGNORE_INDEX) sample:

=======  ======  ======  =========================================
sample   target  argmax  notes
=======  ======  ======  =========================================
s0       0       0       correct
s1       0       3       wrong; class 3 never occurs in the target
s2       1       1       correct
s3       1       1       correct
s4       1       0       wrong; its target has the lowest logit (rank 6, outside the top 5)
s5       2       2       correct
s6       -100    5       ignored everywhere
=======  ======  ======  =========================================

top1 = 4/6. top5 = 5/6 (only s4 misses). Class-balanced top-1 over the classes present in the target
{0, 1, 2}: recalls 1/2, 2/3, 1/1 -> (1/2 + 2/3 + 1) / 3 = 13/18. (torchmetrics' macro accuracy would also
count class 3, predicted but absent, as recall 0: 13/24.)
"""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.metrics import ClassBalancedAccuracy, recognition_metrics

LOGITS = torch.tensor(
    [
        [9.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        [5.0, 1.0, 2.0, 9.0, 4.0, 3.0],
        [1.0, 9.0, 2.0, 3.0, 4.0, 5.0],
        [1.0, 9.0, 2.0, 3.0, 4.0, 5.0],
        [9.0, 0.0, 2.0, 3.0, 4.0, 5.0],
        [1.0, 2.0, 9.0, 3.0, 4.0, 5.0],
        [1.0, 2.0, 3.0, 4.0, 5.0, 9.0],
    ]
)
TARGET = torch.tensor([0, 0, 1, 1, 1, 2, IGNORE_INDEX])
EXPECTED = {"top1": 4 / 6, "top5": 5 / 6, "top1_macro": 13 / 18}


def _check(values: dict[str, torch.Tensor], prefix: str = "") -> None:
    assert set(values) == {prefix + k for k in EXPECTED}
    for name, expected in EXPECTED.items():
        assert float(values[prefix + name]) == pytest.approx(expected, abs=1e-6), name


def test_hand_worked_example() -> None:
    metrics = recognition_metrics(6)
    metrics.update(LOGITS, TARGET)
    _check(metrics.compute())


def test_accumulates_over_batches_and_prefixes() -> None:
    metrics = recognition_metrics(6, prefix="val/")
    for idx in ([4, 0, 6], [1, 2], [3, 5]):
        metrics.update(LOGITS[idx], TARGET[idx])
    _check(metrics.compute(), "val/")
    metrics.reset()
    metrics.update(LOGITS[:1], TARGET[:1])
    assert float(metrics.compute()["val/top1"]) == 1.0


def test_class_balanced_accepts_labels_and_rejects_bad_targets() -> None:
    metric = ClassBalancedAccuracy(6)
    assert float(metric.compute()) == 0.0  # nothing seen yet
    metric.update(LOGITS.argmax(1), TARGET)
    assert float(metric.compute()) == pytest.approx(13 / 18)
    with pytest.raises(ValueError, match="targets must lie in"):
        metric.update(LOGITS[:1], torch.tensor([6]))


def test_top5_is_capped_by_the_class_count() -> None:
    metrics = recognition_metrics(3)
    metrics.update(LOGITS[:, :3], torch.tensor([2, 2, 2, 2, 2, 2, 2]))
    values = metrics.compute()
    assert float(values["top5"]) == 1.0  # k = 3 = C: every target is in the "top 5"
    assert float(values["top1"]) == pytest.approx(2 / 7)  # among the first 3 logits only s5, s6 pick 2
