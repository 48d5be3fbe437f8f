"""Golden tests of the segmentation metrics; every expected number is worked out by hand below."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from sasi_zoo.metrics.segmentation import (
    SegmentationMetrics,
    action_accuracy,
    edit_score,
    f1_from_counts,
    frame_accuracy,
    segment_f1,
    segments,
)

# Case A (no background): boundaries shifted by one frame.
#   target 1 1 1 1 2 2 2 2 3 3 -> segments (1,[0,4)) (2,[4,8)) (3,[8,10))
#   pred   1 1 1 2 2 2 2 2 2 3 -> segments (1,[0,3)) (2,[3,9)) (3,[9,10))
#   IoUs: 3/4 = 0.75, 4/6 = 0.667, 1/2 = 0.5
A_TGT = [1, 1, 1, 1, 2, 2, 2, 2, 3, 3]
A_PRED = [1, 1, 1, 2, 2, 2, 2, 2, 2, 3]

# Case B (background 0): over-segmentation and a background gap.
#   target 0 0 1 1 1 1 0 2 2 2 -> non-bg segments (1,[2,6)) (2,[7,10))
#   pred   0 1 1 0 1 1 2 2 2 2 -> runs 0[0,1) 1[1,3) 0[3,4) 1[4,6) 2[6,10);
#          non-bg segments (1,[1,3)) (1,[4,6)) (2,[6,10))
B_TGT = [0, 0, 1, 1, 1, 1, 0, 2, 2, 2]
B_PRED = [0, 1, 1, 0, 1, 1, 2, 2, 2, 2]


def test_segments_drop_background_but_keep_runs_apart():
    assert segments(B_PRED, background=(0,)) == [(1, 1, 3), (1, 4, 6), (2, 6, 10)]
    assert segments([], background=(0,)) == []


def test_edit_score():
    # A: label sequences [1,2,3] vs [1,2,3] -> distance 0 -> 100.
    assert edit_score(A_PRED, A_TGT) == pytest.approx(100.0)
    # B with background: P=[1,1,2], G=[1,2] -> one deletion, max length 3 -> (1 - 1/3) * 100.
    assert edit_score(B_PRED, B_TGT, background=(0,)) == pytest.approx(200.0 / 3.0)
    # B without background: P=[0,1,0,1,2], G=[0,1,0,2] -> one deletion, max length 5 -> 80.
    assert edit_score(B_PRED, B_TGT) == pytest.approx(80.0)
    # Prediction all background: P=[], G=[1] -> distance 1 / 1 -> 0; both empty -> 100 by definition.
    assert edit_score([0, 0, 0], [0, 1, 1], background=(0,)) == pytest.approx(0.0)
    assert edit_score([0, 0], [0, 0], background=(0,)) == pytest.approx(100.0)


def test_segment_f1_counts():
    # A at 0.5: IoUs 0.75, 0.667, 0.5 all reach 0.5 -> 3 TP.
    assert segment_f1(A_PRED, A_TGT, 0.5) == (3, 0, 0)
    # A at 0.7: only the first segment (0.75) -> tp 1, fp 2, fn 2.
    assert segment_f1(A_PRED, A_TGT, 0.7) == (1, 2, 2)
    # B at 0.5: (1,[1,3)) vs (1,[2,6)): 1/5 = 0.2 -> FP; (1,[4,6)): 2/4 = 0.5 -> TP;
    #   (2,[6,10)) vs (2,[7,10)): 3/4 -> TP.
    assert segment_f1(B_PRED, B_TGT, 0.5, background=(0,)) == (2, 1, 0)
    # B at 0.1: the first pred segment (0.2) hits GT 1 first; the second one finds it taken -> FP.
    assert segment_f1(B_PRED, B_TGT, 0.1, background=(0,)) == (2, 1, 0)
    # A label absent from the target is a false positive, an unpredicted GT segment a false negative.
    assert segment_f1([3, 3, 0], [0, 1, 1], 0.1, background=(0,)) == (0, 1, 1)


def test_f1_from_counts():
    assert f1_from_counts(1, 2, 2) == pytest.approx(100.0 / 3.0)  # P = R = 1/3
    assert f1_from_counts(2, 1, 0) == pytest.approx(80.0)  # P = 2/3, R = 1 -> 2*(2/3)/(5/3)
    assert f1_from_counts(0, 3, 4) == 0.0


def test_frame_accuracy():
    # A: frames 3 and 8 wrong -> 8/10.
    assert frame_accuracy(A_PRED, A_TGT) == pytest.approx(0.8)
    # B: frames 1, 3, 6 wrong -> 7/10 (background frames are scored).
    assert frame_accuracy(np.array(B_PRED), torch.tensor(B_TGT)) == pytest.approx(0.7)
    # ignored frames are skipped: 2 scored frames, 1 correct.
    assert frame_accuracy([1, 2, 5, 5], [1, 1, -100, -100]) == pytest.approx(0.5)
    assert math.isnan(frame_accuracy([1], [-100]))


def test_action_accuracy():
    # A: GT 1 [0,4) has 3/4 frames labelled 1 -> yes; GT 2 4/4 -> yes; GT 3 1/2 (not > half) -> no: 2/3.
    assert action_accuracy(A_PRED, A_TGT) == pytest.approx(2.0 / 3.0)
    # B: GT 1 [2,6) predicted 1,0,1,1 -> 3/4 yes; GT 2 [7,10) 3/3 yes -> 1.
    assert action_accuracy(B_PRED, B_TGT, background=(0,)) == pytest.approx(1.0)
    assert math.isnan(action_accuracy([1, 1], [0, 0], background=(0,)))


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="same length"):
        edit_score([1, 2], [1])
    with pytest.raises(ValueError, match="1-D"):
        frame_accuracy([[1]], [[1]])


def test_metric_accumulates_over_batches_and_skips_padding():
    metric = SegmentationMetrics(background=(0,))
    pad = [-100, -100]
    # Case A padded with two ignored frames (whatever is predicted there must not count), then case B.
    metric.update(torch.tensor([A_PRED + [5, 5]]), torch.tensor([A_TGT + pad]))
    metric.update(torch.tensor([B_PRED + [0, 0]]), torch.tensor([B_TGT + pad]))
    out = metric.compute()
    # Edit: mean of 100 and 66.67 = 83.33 (A has no background label, so its numbers are unchanged).
    assert out["edit"].item() == pytest.approx(250.0 / 3.0, rel=1e-5)
    # F1@50: counts (3,0,0) + (2,1,0) = (5,1,0): P = 5/6, R = 1 -> 2*(5/6)/(11/6) = 10/11.
    # F1@25: A all TP; B's (1,[1,3)) has IoU 0.2 < 0.25 -> same (2,1,0); F1@10 likewise.
    for key in ("f1_10", "f1_25", "f1_50"):
        assert out[key].item() == pytest.approx(1000.0 / 11.0, rel=1e-5)
    # frames: (8 + 7) / 20; actions: (2 + 2) / (3 + 2).
    assert out["frame_acc"].item() == pytest.approx(0.75)
    assert out["action_acc"].item() == pytest.approx(0.8)
