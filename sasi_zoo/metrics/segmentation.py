"""Temporal action segmentation metrics (MS-TCN conventions) and the SASI per-action accuracy.

All functions take one sequence of integer frame labels (a 1-D ``numpy`` array, list or ``torch`` tensor)
for the prediction and one for the ground truth, of equal length.

* :func:`edit_score`: segmental edit score, ``(1 - levenshtein(P, G) / max(|P|, |G|)) * 100`` over the
  segment label sequences (background segments removed), computed per sequence; a dataset score is the
  mean over sequences.
* :func:`segment_f1`: ``(tp, fp, fn)`` at an IoU threshold; a predicted segment is a true positive when
  its best-IoU ground-truth segment of the same label reaches the threshold and was not hit before.
  Counts are summed over a dataset and turned into ``F1 * 100`` once by :func:`f1_from_counts`.
* :func:`frame_accuracy`: correct frames / scored frames (frames whose target is ``ignore_index`` are
  skipped), the "MoF" of MS-TCN (background frames included).
* :func:`action_accuracy`: the per-action accuracy of SASI Table II, "the proportion of sub-actions
  correctly recognized out of the total number of them". Definition used here: a ground-truth segment
  (a maximal run of one label, background excluded) is *recognised* when strictly more than half of its
  frames are predicted with its label. The score is recognised segments / ground-truth segments. (The
  paper gives no formula; this frame-grounded reading counts each ground-truth sub-action once, needs no
  boundary tolerance, and sums over a dataset.)

Edit and F1 follow MS-TCN ``eval.py`` as reproduced in the FACT repository (``utils/evaluate.py``,
``ZijiaLewisLu/CVPR2024-FACT``): segments are runs over the *full* label sequence, then the background
runs are dropped (two equal labels separated by background stay two segments); IoU uses exclusive ends.
Edge cases that the reference code leaves undefined (it divides by zero or takes an ``argmax`` of an
empty array) are defined here: Edit is 100 when both sequences have no segment, a prediction segment with
no same-label ground truth is a false positive.

The zoo's choice of background is the sub-action ``"none"`` (``NONE_INDEX = 0``: frames no BABEL label
covers): :class:`SegmentationMetrics` excludes it from Edit, F1 and the action accuracy by default, and
scores it like any class in the frame accuracy.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import torch
from torch import Tensor
from torchmetrics import Metric

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX

Labels = Sequence[int] | np.ndarray | Tensor
Segment = tuple[int, int, int]  # (label, start, end) with an exclusive end


def _as_array(labels: Labels, name: str) -> np.ndarray:
    if isinstance(labels, Tensor):
        labels = labels.detach().cpu().numpy()
    arr = np.asarray(labels)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D sequence of frame labels, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must hold integer labels, got dtype {arr.dtype}")
    return arr.astype(np.int64, copy=False)


def _pair(pred: Labels, target: Labels) -> tuple[np.ndarray, np.ndarray]:
    p, g = _as_array(pred, "pred"), _as_array(target, "target")
    if p.shape != g.shape:
        raise ValueError(f"pred and target must have the same length, got {p.size} and {g.size}")
    return p, g


def segments(labels: Labels, background: Iterable[int] = ()) -> list[Segment]:
    """Maximal runs of equal labels as ``(label, start, end)`` (exclusive end), background runs removed."""
    arr = _as_array(labels, "labels")
    if arr.size == 0:
        return []
    bounds = np.flatnonzero(np.diff(arr)) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [arr.size]])
    bg = set(int(b) for b in background)
    return [(int(arr[s]), int(s), int(e)) for s, e in zip(starts, ends) if int(arr[s]) not in bg]


def _levenshtein(a: list[int], b: list[int]) -> int:
    prev = list(range(len(b) + 1))
    for i, ai in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, bj in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ai != bj))
        prev = cur
    return prev[-1]


def edit_score(pred: Labels, target: Labels, background: Iterable[int] = ()) -> float:
    """Segmental edit score of one sequence, in [0, 100]."""
    bg = tuple(background)
    p, g = _pair(pred, target)
    ps = [s[0] for s in segments(p, bg)]
    gs = [s[0] for s in segments(g, bg)]
    longest = max(len(ps), len(gs))
    if longest == 0:
        return 100.0
    return (1.0 - _levenshtein(ps, gs) / longest) * 100.0


def segment_f1(
    pred: Labels, target: Labels, overlap: float, background: Iterable[int] = ()
) -> tuple[int, int, int]:
    """``(tp, fp, fn)`` of one sequence at IoU threshold ``overlap`` (e.g. 0.1, 0.25, 0.5)."""
    bg = tuple(background)
    p, g = _pair(pred, target)
    pseg, gseg = segments(p, bg), segments(g, bg)
    hit = [False] * len(gseg)
    tp = fp = 0
    for label, ps, pe in pseg:
        best, best_j = -1.0, -1
        for j, (gl, gs, ge) in enumerate(gseg):
            if gl != label:
                continue
            inter = min(pe, ge) - max(ps, gs)
            iou = max(inter, 0) / (max(pe, ge) - min(ps, gs))
            if iou > best:
                best, best_j = iou, j
        if best_j >= 0 and best >= overlap and not hit[best_j]:
            tp += 1
            hit[best_j] = True
        else:
            fp += 1
    return tp, fp, len(gseg) - sum(hit)


def f1_from_counts(tp: float, fp: float, fn: float) -> float:
    """F1 * 100 from (summed) counts; 0 when there is no true positive (MS-TCN's ``nan_to_num``)."""
    if tp == 0:
        return 0.0
    precision = tp / (tp + fp)
    recall = tp / (tp + fn)
    return 2.0 * precision * recall / (precision + recall) * 100.0


def _frame_counts(pred: np.ndarray, target: np.ndarray, ignore_index: int) -> tuple[int, int]:
    keep = target != ignore_index
    return int((pred[keep] == target[keep]).sum()), int(keep.sum())


def frame_accuracy(pred: Labels, target: Labels, ignore_index: int = IGNORE_INDEX) -> float:
    """Share of frames (target != ``ignore_index``) predicted with their label, in [0, 1]; NaN if none."""
    p, g = _pair(pred, target)
    correct, total = _frame_counts(p, g, ignore_index)
    return correct / total if total else float("nan")


def action_counts(pred: Labels, target: Labels, background: Iterable[int] = ()) -> tuple[int, int]:
    """``(recognised, total)`` ground-truth segments of one sequence (see the module docstring)."""
    p, g = _pair(pred, target)
    gseg = segments(g, background)
    recognised = sum(int(2 * int((p[s:e] == label).sum()) > e - s) for label, s, e in gseg)
    return recognised, len(gseg)


def action_accuracy(pred: Labels, target: Labels, background: Iterable[int] = ()) -> float:
    """Per-action accuracy of one sequence in [0, 1] (NaN when the target has no segment)."""
    recognised, total = action_counts(pred, target, background)
    return recognised / total if total else float("nan")


class SegmentationMetrics(Metric):
    """Edit, F1@{10,25,50}, frame accuracy and action accuracy accumulated over batches.

    ``update(pred, target)`` takes ``(N, T)`` integer frame labels; frames whose target is
    ``ignore_index`` (the padding and the unobserved frames of the batch format) are dropped from
    both sequences before scoring. Edit is the mean over sequences (MS-TCN); the F1 counts, frames and
    ground-truth segments are summed over the dataset. ``compute()`` returns ``edit``, ``f1_10``,
    ``f1_25``, ``f1_50`` (all in [0, 100]), ``frame_acc`` and ``action_acc`` (in [0, 1]).
    """

    full_state_update = False

    def __init__(
        self,
        overlaps: Sequence[float] = (0.1, 0.25, 0.5),
        background: Sequence[int] = (NONE_INDEX,),
        ignore_index: int = IGNORE_INDEX,
        **kwargs,
    ) -> None:
        super().__init__(**kwargs)
        self.overlaps = tuple(float(o) for o in overlaps)
        self.background = tuple(int(b) for b in background)
        self.ignore_index = ignore_index
        k = len(self.overlaps)
        self.add_state("tp", torch.zeros(k, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("fp", torch.zeros(k, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("fn", torch.zeros(k, dtype=torch.long), dist_reduce_fx="sum")
        self.add_state("edit_sum", torch.zeros((), dtype=torch.float64), dist_reduce_fx="sum")
        for name in ("num_seqs", "correct", "frames", "actions_hit", "actions"):
            self.add_state(name, torch.zeros((), dtype=torch.long), dist_reduce_fx="sum")

    def update(self, pred: Tensor, target: Tensor) -> None:
        if pred.shape != target.shape or pred.dim() != 2:
            raise ValueError(
                f"expected pred and target of the same shape (N, T), got {pred.shape} and {target.shape}"
            )
        p_all, g_all = pred.detach().cpu().numpy(), target.detach().cpu().numpy()
        for p, g in zip(p_all, g_all):
            keep = g != self.ignore_index
            p, g = p[keep], g[keep]
            if g.size == 0:
                continue
            self.num_seqs += 1
            self.edit_sum += edit_score(p, g, self.background)
            for i, o in enumerate(self.overlaps):
                tp, fp, fn = segment_f1(p, g, o, self.background)
                self.tp[i] += tp
                self.fp[i] += fp
                self.fn[i] += fn
            self.correct += int((p == g).sum())
            self.frames += int(g.size)
            hit, total = action_counts(p, g, self.background)
            self.actions_hit += hit
            self.actions += total

    def compute(self) -> dict[str, Tensor]:
        def ratio(a: Tensor, b: Tensor) -> Tensor:
            return a.double() / b if b > 0 else torch.tensor(float("nan"), dtype=torch.float64)

        out = {"edit": ratio(self.edit_sum, self.num_seqs)}
        for i, o in enumerate(self.overlaps):
            f1 = f1_from_counts(int(self.tp[i]), int(self.fp[i]), int(self.fn[i]))
            out[f"f1_{round(o * 100)}"] = torch.tensor(f1, dtype=torch.float64)
        out["frame_acc"] = ratio(self.correct, self.frames)
        out["action_acc"] = ratio(self.actions_hit, self.actions)
        return {k: v.float() for k, v in out.items()}
