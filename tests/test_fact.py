"""FACT on skeletons and the segmentation task: matching, losses, masking, SASI output API, checkpoints."""

from __future__ import annotations

import json
import math

import lightning.pytorch as pl
import pytest
import torch
from torch.utils.data import DataLoader

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX
from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.segmenters.fact import FACT, fact_width
from sasi_zoo.models.segmenters.fact_blocks import BlockOut, frame_segments
from sasi_zoo.models.segmenters.fact_losses import (
    SegTargets,
    a2f_loss,
    auto_null_weight,
    f2a_loss,
    smooth_loss,
)
from sasi_zoo.models.segmenters.framewise import FrameWise
from sasi_zoo.models.segmenters.matching import hungarian, matching_cost, soft_iou
from sasi_zoo.models.segmenters.skeleton_encoder import SkeletonFrameEncoder
from sasi_zoo.tasks.segmentation import SegmentationTask, load_segmenter

C, L = 5, 4  # tiny configs: 5 sub-actions ("none" + 4), 4 sub-action slots


def test_hungarian_on_a_hand_made_cost():
    # 3 tokens x 2 segments. Assignments: (t0,s1)+(t1,s0) = 3, (t0,s0)+(t1,s1) = 4,
    # (t1,s1)+(t2,s0) = 1 (best), (t0,s1)+(t2,s0) = 2, (t1,s0)+(t2,s1) = 7, (t0,s0)+(t2,s1) = 9.
    rows, cols = hungarian(torch.tensor([[4.0, 1.0], [2.0, 0.0], [1.0, 5.0]]))
    assert rows.tolist() == [1, 2] and cols.tolist() == [1, 0]


def test_soft_iou_and_cost():
    attn = torch.tensor([[0.5], [0.5], [0.0], [0.0]])  # (T=4, A=1)
    segs = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])  # frames 0-1 | 2-3
    # segment 0: inter 0.5 + 0.5 = 1, union min(1.5,1) * 2 = 2 -> 0.5; segment 1: inter 0, union 3 -> 0.
    assert soft_iou(attn, segs).tolist() == [[0.5, 0.0]]
    prob = torch.tensor([[0.1, 0.6, 0.3]])  # token class probabilities over C + 1 = 3
    # transcript [1, 2]: cost = -0.2 * P[0, [1, 2]] - 1.0 * IoU = [-0.12 - 0.5, -0.06 - 0].
    cost = matching_cost(prob, attn, torch.tensor([1, 2]), segs, pc=0.2, a2fc=1.0)
    assert cost[0].tolist() == pytest.approx([-0.62, -0.06])


def test_loss_terms_on_hand_cases():
    # GTEA's automatic null weight: 60 / ((60 - 32.9) * 11).
    assert auto_null_weight(60, 32.9, 11) == pytest.approx(0.20127, abs=1e-5)
    segs = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    one = torch.tensor([0])
    # f2a: uniform over 4 frames, token 0 <-> segment 0 (2 frames): -(2 * log 1/4) / 4 = log(4) / 2.
    assert f2a_loss(torch.zeros(2, 4), one, one, segs).item() == pytest.approx(math.log(4) / 2)
    # a2f: each frame uniform over the 2 matched tokens: -(4 * log 1/2) / 4 = log 2.
    both = torch.tensor([0, 1])
    assert a2f_loss(torch.zeros(4, 2), both, both, segs).item() == pytest.approx(math.log(2))
    # smoothing: log-softmax rows [ln .5, ln .5] -> [ln .25, ln .75]: (ln 2^2 + ln 1.5^2) / 2.
    expected = (math.log(2) ** 2 + math.log(1.5) ** 2) / 2
    assert smooth_loss(torch.tensor([[0.0, 0.0], [0.0, math.log(3)]])).item() == pytest.approx(expected)
    assert frame_segments(torch.tensor([3, 3, 0, 3]))[0].tolist() == [0, 0, 1, 2]


def _labels(valid_len: torch.Tensor, t: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(0)
    blocks = torch.randint(0, C, (len(valid_len), t // 4), generator=g).repeat_interleave(4, dim=1)
    return blocks.masked_fill(torch.arange(t) >= valid_len[:, None], IGNORE_INDEX)


def test_every_fact_loss_term_is_finite_and_trains_every_parameter():
    torch.manual_seed(0)
    net = create_model("fact", **tiny_config("fact"))
    x, valid_len = net.example_inputs(batch_size=2, num_frames=16)
    probs, losses = net.forward_train(x, valid_len, _labels(valid_len, 16))
    assert set(losses) == {"frame_ce", "seg_ce", "token_ce", "f2a_attn", "a2f_attn", "smooth"}
    assert all(torch.isfinite(v) and v.item() >= 0 for v in losses.values())
    assert probs.shape == (2, 16, C)
    sum(losses.values()).backward()
    no_grad = [n for n, p in net.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert no_grad == []


def test_framewise_losses():
    net = create_model("framewise", **tiny_config("framewise"))
    x, valid_len = net.example_inputs(batch_size=2, num_frames=16)
    _, losses = net.forward_train(x, valid_len, _labels(valid_len, 16))
    assert set(losses) == {"frame_ce", "smooth"} and all(torch.isfinite(v) for v in losses.values())


@pytest.mark.parametrize("name", ["fact", "framewise"])
def test_padding_frames_cannot_change_the_observed_outputs(name):
    torch.manual_seed(0)
    net = create_model(name, **tiny_config(name)).eval()
    x, _ = net.example_inputs(batch_size=2, num_frames=16)
    valid_len = torch.tensor([16, 10])
    labels = _labels(valid_len, 16)
    noisy = x.clone()
    noisy[1, :, 10:] = 100 * torch.randn_like(noisy[1, :, 10:])
    with torch.no_grad():
        a, b = net(x, valid_len), net(noisy, valid_len)
        loss_a = sum(net.forward_train(x, valid_len, labels)[1].values())
        loss_b = sum(net.forward_train(noisy, valid_len, labels)[1].values())
    torch.testing.assert_close(a[:, :10], b[:, :10])
    torch.testing.assert_close(a[0], b[0])
    assert (b[1, 10:] == 0).all()
    torch.testing.assert_close(loss_a, loss_b)


def test_inference_mixes_the_attended_token_with_the_frame_branch():
    net = FACT(**tiny_config("fact"))
    c = 2
    net.num_sub_actions = c  # the hand case below has C = 2 classes + null
    tokens = torch.tensor([[math.log(3), 0.0, -10.0], [0.0, 0.0, 5.0], [0.0, math.log(4), -10.0]])
    # token 0 -> class 0, softmax over the C classes [0.75, 0.25]; token 1 -> null (dropped);
    # token 2 -> class 1, [0.2, 0.8]. Frame 0 attends most to token 1 (null), then token 0.
    attn = torch.tensor([[0.3, 0.6, 0.1], [0.1, 0.2, 0.7]])
    out = BlockOut(torch.zeros(2, 8), torch.zeros(2, c), torch.zeros(3, 8), tokens, a2f_attn=attn)
    # frame branch uniform [0.5, 0.5]: 0.9 * token + 0.1 * frame.
    expected = torch.tensor([[0.725, 0.275], [0.23, 0.77]])
    torch.testing.assert_close(net._probs([out]), expected)


class _Fixed(FrameWise):
    """A segmenter whose frame predictions are a fixed label sequence (to test the output API by hand)."""

    def __init__(self, labels: list[int]) -> None:
        super().__init__(**tiny_config("framewise"))
        self.fixed = torch.tensor(labels)

    def _run(self, f):
        return torch.nn.functional.one_hot(self.fixed[: f.size(0)], C).float() * 10


def test_predict_sub_actions_format():
    net = _Fixed([0, 2, 2, 0, 3, 3, 2, 1, 1, 4, 0, 1])
    x, _ = net.example_inputs(batch_size=2, num_frames=12)
    out = net.predict_sub_actions(x, torch.tensor([12, 5]))
    assert set(out) == {"sub_labels", "sub_mask", "frame_labels"}
    assert out["sub_labels"].dtype == torch.long and out["frame_labels"].dtype == torch.long
    # runs 0 | 2 | 0 | 3 | 2 | 1 | 4 | 0 | 1 -> without "none": 2 3 2 1 4 1 -> first L = 4 slots.
    assert out["sub_labels"].tolist() == [[2, 3, 2, 1], [2, 3, NONE_INDEX, NONE_INDEX]]
    assert out["sub_mask"].tolist() == [[True] * 4, [True, True, False, False]]
    assert out["frame_labels"][1].tolist() == [0, 2, 2, 0, 3] + [IGNORE_INDEX] * 7
    assert net.training  # the call ran in eval mode and restored the mode


def test_bad_inputs_are_clear_errors():
    net = create_model("fact", **tiny_config("fact"))
    x, _ = net.example_inputs(batch_size=2, num_frames=8)
    with pytest.raises(ValueError, match="valid_len"):
        net(x, torch.tensor([8, 9]))
    with pytest.raises(ValueError, match="a_dim=64 must not exceed hid_dim=48"):
        FACT(num_sub_actions=40, max_sub_actions=4, hid_dim=16, a_dim=64, min_free_channels=7)


def test_width_grows_to_fit_the_vocabulary():
    # C + 1 token logits + the free feature channels, rounded up to even; else the configured hid_dim.
    assert fact_width(512, 11) == 512  # GTEA
    assert fact_width(512, 383) == 512 and fact_width(512, 384) == 514
    assert fact_width(512, 1000) == 1130 and fact_width(512, 1001) == 1130
    assert fact_width(16, 14, min_free_channels=1) == 16 and fact_width(16, 15, min_free_channels=1) == 18
    net = FACT(num_sub_actions=40, max_sub_actions=4, hid_dim=16, a_dim=8, min_free_channels=7)
    assert net.hid_dim == 48 and net.blocks[0].frame_branch(torch.zeros(3, 256)).shape == (3, 48)


def test_fact_with_a_thousand_sub_actions_trains_one_step():
    torch.manual_seed(0)
    cfg = {**tiny_config("fact"), "num_sub_actions": 1000, "min_free_channels": 8}
    net = create_model("fact", **cfg)
    assert net.hid_dim == 1010
    x, valid_len = net.example_inputs(batch_size=2, num_frames=16)
    g = torch.Generator().manual_seed(1)
    labels = torch.randint(0, 1000, (2, 4), generator=g).repeat_interleave(4, dim=1)
    labels = labels.masked_fill(torch.arange(16) >= valid_len[:, None], IGNORE_INDEX)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    probs, losses = net.forward_train(x, valid_len, labels)
    loss = sum(losses.values())
    assert probs.shape == (2, 16, 1000) and torch.isfinite(loss)
    loss.backward()
    grads = [p.grad for p in net.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    before = [p.detach().clone() for p in net.parameters()]
    opt.step()
    assert any(not torch.equal(a, p) for a, p in zip(before, net.parameters()))


def _batches(n: int = 4, t: int = 16) -> list[dict[str, torch.Tensor]]:
    net = create_model("fact", **tiny_config("fact"))
    x, _ = net.example_inputs(batch_size=n, num_frames=t)
    valid_len = torch.tensor([t, t // 2] * (n // 2))
    frame_labels = _labels(valid_len, t)
    items = []
    for i in range(n):
        items.append(
            {
                "x": x[i],
                "valid_len": valid_len[i],
                "frame_labels": frame_labels[i],
                "ratio": torch.tensor(1.0),
                "sid": torch.tensor(i),
            }
        )
    return items


def _task(**kw) -> SegmentationTask:
    args = {k: v for k, v in tiny_config("fact").items() if k not in ("num_sub_actions", "max_sub_actions")}
    return SegmentationTask(
        model="fact", model_args=args, num_sub_actions=C, max_sub_actions=L, lr=1e-3, **kw
    )


def test_task_trains_tests_per_ratio_and_round_trips_through_load_segmenter(tmp_path):
    torch.manual_seed(0)
    loader = DataLoader(_batches(), batch_size=2)
    task = _task()
    trainer = pl.Trainer(
        max_epochs=1,
        default_root_dir=tmp_path,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    trainer.fit(task, loader, loader)
    assert "val/f1_50" in trainer.callback_metrics
    trainer.test(task, dataloaders=[loader, loader], verbose=False)
    assert (
        "test/edit@or100" in trainer.callback_metrics and "test/action_acc@or100" in trainer.callback_metrics
    )
    results = json.loads((tmp_path / "test_results.json").read_text())
    assert results["metrics"]["or100"]["num_samples"] == 8  # the same ratio twice: both loaders accumulate

    path = tmp_path / "seg.ckpt"
    trainer.save_checkpoint(path)
    net = load_segmenter(path)
    assert not net.training and not any(p.requires_grad for p in net.parameters())
    x, valid_len = net.example_inputs(batch_size=2, num_frames=16)
    task.net.eval()
    with torch.no_grad():
        torch.testing.assert_close(net(x, valid_len), task.net(x, valid_len))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_segmenter(tmp_path / "missing.ckpt")


def test_linked_arguments_cannot_be_overridden_in_model_args():
    with pytest.raises(ValueError, match="num_sub_actions"):
        SegmentationTask(
            model="fact", model_args={"num_sub_actions": 3}, num_sub_actions=C, max_sub_actions=L
        )


def test_skeleton_features_are_translation_invariant_and_carry_the_root_step():
    x = torch.randn(1, 4, 5, 25, 1)
    shifted = x.clone()
    shifted[:, :3] += torch.tensor([3.0, -2.0, 1.0])[None, :, None, None, None]
    torch.testing.assert_close(
        SkeletonFrameEncoder.frame_features(shifted), SkeletonFrameEncoder.frame_features(x)
    )
    walk = torch.zeros(1, 3, 4, 25, 1)
    walk[:, 0] = torch.arange(4.0)[None, :, None, None]  # every joint moves +1 in x per frame
    feats = SkeletonFrameEncoder.frame_features(walk)
    assert feats.shape == (1, 4, 3 * 25 + 3)
    assert feats[0, :, -3].tolist() == [0.0, 1.0, 1.0, 1.0] and (feats[0, :, :-3] == 0).all()


def test_none_runs_are_left_out_of_the_token_transcript():
    labels = torch.tensor([0, 0, 3, 3, 0, 2])
    gt = SegTargets.from_labels(labels, num_classes=5, background=0)
    assert gt.transcript.tolist() == [3, 2]
    assert gt.seg_onehot.t().tolist() == [[0, 0, 1, 1, 0, 0], [0, 0, 0, 0, 0, 1]]
    assert SegTargets.from_labels(labels, num_classes=5).transcript.tolist() == [0, 3, 0, 2]
    # a sequence with no sub-action at all: no segment to match, every token learns null, losses finite
    net = create_model("fact", **tiny_config("fact"))
    x, valid_len = net.example_inputs(batch_size=2, num_frames=8)
    _, losses = net.forward_train(
        x,
        valid_len,
        torch.zeros(2, 8, dtype=torch.long).masked_fill(torch.arange(8) >= valid_len[:, None], IGNORE_INDEX),
    )
    assert all(torch.isfinite(v) for v in losses.values())
